"""The measured tables of docs/ come from benchmarks/results/ and name no machine's paths.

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
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BENCH = ROOT / "benchmarks"
DOCS = ROOT / "docs"
#: The start of an absolute path on a machine (a home, a checkout, a temporary folder).
MACHINE_PATH = re.compile(r"(?<![\w.~-])/(work|home|root|tmp)/")


@pytest.fixture(scope="module")
def bench_docs(monkeypatch_module):
    monkeypatch_module.delenv("CTOGRAPH_BENCH_RESULTS", raising=False)
    monkeypatch_module.syspath_prepend(str(BENCH))  # docs.py imports _common by name
    spec = importlib.util.spec_from_file_location("benchmarks_docs", BENCH / "docs.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    yield module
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
