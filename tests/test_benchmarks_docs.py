"""The measured tables of docs/ come from benchmarks/results/ and name no machine's paths.

Also that ``benchmarks/run_all.py`` runs every benchmark script and says why it skips one.

``benchmarks/docs.py`` fills every ``<!-- begin:NAME -->`` .. ``<!-- end:NAME -->``
of the documents it knows from the stored results; these tests check that
every marker has its renderer (and every renderer its marker), that every
renderer renders the stored results, that the committed documents are what
the renderers give, and that neither the results nor the documents hold an
absolute path of the machine they were made on.
"""

from __future__ import annotations

import importlib.util
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BENCH = ROOT / "benchmarks"
DOCS = ROOT / "docs"
#: The start of an absolute path on a machine (a home, a checkout, a temporary folder).
MACHINE_PATH = re.compile(r"(?<![\w.~-])/(work|home|root|tmp)/")


def _load(monkeypatch, script: str):
    monkeypatch.delenv("CTOGRAPH_BENCH_RESULTS", raising=False)
    monkeypatch.syspath_prepend(str(BENCH))  # the scripts import _common by name
    spec = importlib.util.spec_from_file_location(f"benchmarks_{script}", BENCH / f"{script}.py")
    module = importlib.util.module_from_spec(spec)
    monkeypatch.setitem(sys.modules, spec.name, module)  # dataclasses look their module up
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def bench_docs(monkeypatch_module):
    yield _load(monkeypatch_module, "docs")
    sys.modules.pop("_common", None)


@pytest.fixture(scope="module")
def run_all(monkeypatch_module):
    yield _load(monkeypatch_module, "run_all")
    sys.modules.pop("_common", None)


@pytest.fixture(scope="module")
def monkeypatch_module():
    with pytest.MonkeyPatch.context() as mp:
        yield mp


def _markers(text: str) -> tuple[list[str], list[str]]:
    return re.findall(r"<!-- begin:([\w-]+) -->", text), re.findall(r"<!-- end:([\w-]+) -->", text)


def test_every_marker_has_a_renderer_and_every_renderer_a_marker(bench_docs):
    for path in sorted(DOCS.rglob("*.md")):
        begins, ends = _markers(path.read_text())
        assert begins == ends, f"{path.name}: begin and end markers do not pair up"
        assert len(set(begins)) == len(begins), f"{path.name}: a marker appears twice"
        known = set(bench_docs.DOCUMENTS.get(path.name, {}))
        assert set(begins) <= known, f"{path.name}: no renderer for {set(begins) - known}"
    for name, sections in bench_docs.DOCUMENTS.items():
        begins, _ = _markers((DOCS / name).read_text())
        assert set(sections) == set(begins), f"{name}: renderers without markers"


def test_every_renderer_renders_the_stored_results(bench_docs):
    for name, sections in bench_docs.DOCUMENTS.items():
        for section, render in sections.items():
            text = render()
            assert text.strip(), (name, section)
            assert "no results yet" not in text and "(run `" not in text, (name, section)
            assert not MACHINE_PATH.search(text), (name, section, text)


def test_the_documents_hold_what_the_renderers_give(bench_docs):
    for name, sections in bench_docs.DOCUMENTS.items():
        text = (DOCS / name).read_text()
        assert bench_docs.fill(text, sections, name) == text, (
            f"docs/{name} is not what benchmarks/docs.py renders from benchmarks/results/: "
            "run `python benchmarks/docs.py`"
        )


@pytest.mark.parametrize(
    "path",
    sorted((BENCH / "results").glob("*.json")) + sorted(DOCS.rglob("*.md")),
    ids=lambda p: str(p.relative_to(ROOT)),
)
def test_no_absolute_path_of_a_machine(path):
    for number, line in enumerate(path.read_text().splitlines(), 1):
        assert not MACHINE_PATH.search(line), f"{path.name}:{number}: {line.strip()[:120]}"


def test_the_path_pattern_finds_paths():
    assert MACHINE_PATH.search('"command": "python /work/x/benchmarks/a.py"')
    assert MACHINE_PATH.search("cd /tmp/g-dl && ls")
    assert not MACHINE_PATH.search("benchmarks/results/work/x.json and docs/tmp/")
    assert not MACHINE_PATH.search("10 runs/home/s")


def test_run_all_runs_every_benchmark_script(run_all):
    scripts = {s.script for s in run_all.STEPS}
    benchmarks = {
        p.name
        for p in BENCH.glob("*.py")
        if p.name.startswith(("bench_", "profile_", "compare_", "traffic_"))
    }
    assert benchmarks <= scripts, f"not run by run_all.py: {sorted(benchmarks - scripts)}"
    assert all((BENCH / s).is_file() for s in scripts)
    names = [s.name for s in run_all.STEPS]
    assert len(set(names)) == len(names)
    for step in run_all.STEPS:
        assert step.quick, f"{step.name}: no --quick arguments"


def test_run_all_names_the_extra_it_misses(run_all, monkeypatch):
    monkeypatch.setattr(run_all.importlib.util, "find_spec", lambda name: None)
    steps = {s.name: s for s in run_all.STEPS}
    assert "[traffic]" in steps["sumo"].skip()
    assert "[traffic]" in steps["traffic-compare-sumo"].skip()
    assert "[traffic]" in steps["traffic-compare-osm"].skip()
    assert "[dask]" in steps["cluster"].skip()
    assert "[dask]" in steps["cluster-chunks"].skip()
    assert "[rl]" in steps["envs"].skip()
    monkeypatch.setattr(run_all.shutil, "which", lambda name: None)
    assert "chromium" in steps["viewer"].skip()
    assert steps["table1"].skip() is None


def test_run_all_refuses_an_unknown_step(run_all):
    with pytest.raises(SystemExit, match="unknown step.*nope"):
        run_all.main(["--only", "steps,nope"])
    with pytest.raises(SystemExit, match="unknown step.*nope"):
        run_all.main(["--skip", "nope"])


def test_quick_runs_write_nothing_the_documents_quote(run_all):
    for step in run_all.STEPS:
        for arg in step.command(quick=True):
            assert "docs" not in Path(arg).parts, (step.name, arg)


def test_every_result_run_all_writes_is_rendered(bench_docs, run_all, monkeypatch):
    """What ``run_all.py`` measures reaches the documents: each result file a step writes is
    read by some renderer (the tables left by hand are history, of named runs)."""
    common = sys.modules["_common"]
    read = common.read
    seen = set()

    def recording(name):
        seen.add(name)
        return read(name)

    monkeypatch.setattr(common, "read", recording)
    for sections in bench_docs.DOCUMENTS.values():
        for render in sections.values():
            render()
    written = {name for step in run_all.STEPS for name in step.results}
    assert written <= seen, f"written by run_all.py, in no document: {sorted(written - seen)}"


@pytest.mark.parametrize(
    ("args", "field"),
    [(["--max-paths", "-1"], "--max-paths"), (["--max-paths", "5000"], "--max-paths"),
     (["--seeds", "0"], "--seeds"), (["--repeats", "0"], "--repeats")],
)  # fmt: skip
def test_prediction_pair_refuses_bad_arguments_in_one_line(monkeypatch, capsys, args, field):
    bench = _load(monkeypatch, "bench_prediction_pair")
    with pytest.raises(SystemExit) as stop:
        bench.main(args)
    assert stop.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert field in err[-1] and "Traceback" not in "\n".join(err)
    sys.modules.pop("_common", None)


@pytest.mark.parametrize(
    ("args", "field"),
    [(["--runs", "0"], "--runs"), (["--controller", "nope"], "algorithm='nope'"),
     (["--set", "n_observers=-1"], "n_observers=-1"), (["--set", "bogus=1"], "bogus")],
)  # fmt: skip
def test_count_refs_refuses_bad_arguments_in_one_line(args, field):
    """In a child process: the script redefines numba's runtime functions once it starts."""
    p = subprocess.run([sys.executable, str(BENCH / "count_refs.py"), *args],
                       capture_output=True, text=True, timeout=120)  # fmt: skip
    err = p.stderr.strip().splitlines()
    assert p.returncode == 2, p.stderr
    assert field in err[-1] and "Traceback" not in p.stderr
    assert not p.stdout
