"""Every input ends as promised: a valid run, or one error line, exit 2, nothing written.

The corpus is tests/hostile.py (``python tests/hostile.py`` prints its tally).
"""

import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

import hostile
from ctograph.config import Scenario
from ctograph.constraints import ConfigError
from ctograph.runconfig import read_run_file

SRC = Path(__file__).resolve().parents[1] / "src"
INPUTS = hostile.run_inputs()


def _default_sigint() -> None:
    """As a terminal's Ctrl-C: the child gets SIGINT's default disposition even when this
    process was started with SIGINT ignored (a shell's background job)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


@pytest.fixture
def folder(tmp_path):
    hostile._files(tmp_path)
    yield tmp_path
    (tmp_path / "read_only").chmod(0o700)


@pytest.mark.parametrize(("label", "argv"), INPUTS, ids=[label for label, _ in INPUTS])
def test_every_input_is_a_valid_run_or_one_clean_error(label, argv, folder):
    before = hostile.listing(folder)
    status, out, err = hostile.run_one(argv, folder)
    assert hostile.verdict(status, out, err, before, hostile.listing(folder)) is None


def test_the_corpus_covers_each_family():
    labels = " ".join(label for label, _ in INPUTS)
    for family in ("--sr=", "--param", "--config", "--graph", "--save", "--snapshot", "valid:",
                   "--targets 1000000000", "bomb", "zero"):  # fmt: skip
        assert family in labels
    assert len(INPUTS) > 300


def test_the_verdict_catches_what_it_must():
    assert hostile.verdict(1, "", "Traceback (most recent call last):", {}, {}) == "traceback"
    assert hostile.verdict(2, "", "ctograph: error: a\nmore\n", {}, {}).startswith("stderr")
    assert hostile.verdict(2, "", "ctograph: error: x\n", {"a": 1}, {"a": 2}).startswith("a failed")
    assert hostile.verdict(2, "", "ctograph: error: x\n", {}, {}) is None


def test_ctrl_c_stops_a_long_compiled_run_instead_of_finishing_it(tmp_path):
    # about a minute of work (10^10 target-steps): exiting well within it means the compiled
    # loop was stopped, not waited for (its latency is measured in docs/performance.md)
    cmd = [sys.executable, "-m", "ctograph", "run", "-a", "hold", "--targets", "100000",
           "--steps", "100000"]  # fmt: skip
    env = {"PYTHONPATH": str(SRC), "PATH": "/usr/bin:/bin"}
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
                         cwd=tmp_path, preexec_fn=_default_sigint)  # fmt: skip
    # wait until the run itself has started (compilation may take a while on a cold cache)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and p.poll() is None:
        time.sleep(0.5)
        if _cpu_seconds(p.pid) > 3.0:
            break
    sent = time.monotonic()
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=30)
    assert p.returncode == 130 and "interrupted" in err
    assert time.monotonic() - sent < 15.0
    assert list(tmp_path.iterdir()) == []  # nothing written


def test_ctrl_c_while_compiling_exits_130_without_a_traceback(tmp_path):
    # numba turns a KeyboardInterrupt inside its compiler into an unrelated RuntimeError
    cache, work = tmp_path / "cache", tmp_path / "work"
    work.mkdir()
    cmd = [sys.executable, "-m", "ctograph", "run", "-a", "hold", "--steps", "10"]
    env = {"PYTHONPATH": str(SRC), "PATH": "/usr/bin:/bin", "NUMBA_CACHE_DIR": str(cache)}
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
                         cwd=work, preexec_fn=_default_sigint)  # fmt: skip
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and p.poll() is None and _cpu_seconds(p.pid) < 3.0:
        time.sleep(0.05)  # imports take about a second of CPU; compiling takes several more
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 130, err
    assert "Traceback" not in err and err.splitlines()[-1].startswith("ctograph: interrupted")
    assert list(work.iterdir()) == []


def _cpu_seconds(pid: int) -> float:
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return 0.0
    import os

    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


VALUES = st.one_of(
    st.none(), st.booleans(), st.integers(), st.floats(allow_nan=True), st.text(max_size=30),
    st.lists(st.integers(), max_size=3), st.dictionaries(st.text(max_size=5), st.integers(),
                                                         max_size=2),
)  # fmt: skip
FIELDS = st.sampled_from([*Scenario.field_names(), "speed", "algorithm", ""])


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.dictionaries(FIELDS, VALUES, max_size=6))
def test_the_scenario_loader_gives_a_scenario_or_a_clean_error(data):
    data.pop("graph", None)  # a path: tried by the corpus
    try:
        s = Scenario.from_dict(data)
    except ConfigError as exc:
        assert "\n" not in str(exc)
    else:
        assert isinstance(s.n_observers, int) and s.update_rate > 0


TOML_CHARS = st.text(alphabet=st.sampled_from(list("abn_=[]{}\"'#., 0123456789\n-+e")), max_size=80)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(TOML_CHARS)
def test_the_run_file_loader_gives_tables_or_a_clean_error(tmp_path_factory, text):
    path = tmp_path_factory.mktemp("toml") / "run.toml"
    path.write_text(text)
    try:
        world, controller = read_run_file(path)
    except ConfigError as exc:
        assert "\n" not in str(exc)
    else:
        assert isinstance(world, dict) and isinstance(controller, dict)


COORDINATES = st.one_of(
    st.integers(0, 100),
    st.integers(0, 100),  # mostly sane, so that some files are valid maps
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from(["", "x", "1e308", "-0"]),
)
GRAPHML_NODES = st.one_of(
    st.lists(st.tuples(st.integers(0, 6), COORDINATES, COORDINATES), max_size=7),  # ids repeat
    st.lists(st.tuples(st.integers(0, 100), st.integers(0, 100)), min_size=2, max_size=8).map(
        lambda xy: [(i, x, y) for i, (x, y) in enumerate(xy)]  # well formed
    ),
)
GRAPHML_EDGES = st.lists(
    st.tuples(
        st.integers(0, 7),
        st.integers(0, 7),
        st.sampled_from([None, None, None, "", "0", "-3", "nan", "12"]),
    ),
    max_size=10,
)


def _graphml(nodes, edges, crs: str) -> str:
    keys = ('<key id="x" for="node" attr.name="x" attr.type="string"/>'
            '<key id="y" for="node" attr.name="y" attr.type="string"/>'
            '<key id="length" for="edge" attr.name="length" attr.type="string"/>'
            '<key id="crs" for="graph" attr.name="crs" attr.type="string"/>')  # fmt: skip
    body = "".join(f'<node id="n{i}"><data key="x">{x}</data><data key="y">{y}</data></node>'
                   for i, x, y in nodes)  # fmt: skip
    body += "".join(f'<edge source="n{a}" target="n{b}">'
                    + ("" if w is None else f'<data key="length">{w}</data>') + "</edge>"
                    for a, b, w in edges)  # fmt: skip
    graph_data = f'<data key="crs">{crs}</data>' if crs else ""
    return ('<?xml version="1.0" encoding="UTF-8"?><graphml '
            'xmlns="http://graphml.graphdrawing.org/xmlns">' + keys
            + f'<graph edgedefault="undirected">{graph_data}{body}</graph></graphml>')  # fmt: skip


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(GRAPHML_NODES, GRAPHML_EDGES, st.sampled_from(["", "epsg:4326", "EPSG:32635", "nonsense"]),
       st.booleans(), st.sampled_from([0, 0, 0, 5, 20, 39]))  # fmt: skip
def test_the_graphml_loader_gives_a_valid_run_or_a_clean_error(tmp_path_factory, nodes, edges,
                                                               crs, fit, cut):  # fmt: skip
    """Generated GraphML (odd coordinates, repeated ids, loops, bad lengths, cut short)."""
    import ctograph
    from ctograph.graph import GraphError

    text = _graphml(nodes, edges, crs)
    if cut:
        text = text[: len(text) * cut // 41]  # a torn file
    path = tmp_path_factory.mktemp("graphml") / "roads.graphml"
    path.write_text(text)
    try:
        scenario = Scenario(graph=str(path), fit_field=fit, n_steps=5, n_targets=3,
                            n_observers=2)  # fmt: skip
        result = ctograph.simulate(scenario, "kmeans", seed=0)
    except (ConfigError, GraphError) as exc:
        event("a clean error")
        assert "\n" not in str(exc).strip()
    else:
        event("a valid run")
        assert 0.0 <= result.rho <= 1.0 and result.counts.shape == (5,)
