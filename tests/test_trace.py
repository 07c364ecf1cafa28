"""Traces (.parquet, .csv) and .npz exports: their columns, and load_run round trips."""

import json

import networkx as nx
import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest

import ctograph
from ctograph.config import Scenario
from ctograph.export import save_npz
from ctograph.trace import StoredController, TraceError, load_run, write_trace

ARRAYS = ("counts", "observers", "targets", "destinations", "observed", "target_edges")


@pytest.fixture(scope="module")
def recorded():
    s = Scenario(n_steps=40, n_observers=3, n_targets=5, update="lossy", update_rate=0.5)
    return ctograph.simulate(s, "kmeans", seed=7, record=True)


def _same_run(a, b):
    for f in ARRAYS:
        x, y = getattr(a, f), getattr(b, f)
        assert x.dtype == y.dtype and np.array_equal(x, y), f
    assert a.scenario == b.scenario and a.seed == b.seed
    assert a.controller == b.controller and a.rho == b.rho and a.anot == b.anot
    assert a.n_plans == b.n_plans and a.backend == b.backend and a.version == b.version
    for f in ("xy", "indptr", "indices", "lengths", "edges"):
        assert np.array_equal(getattr(a.graph, f), getattr(b.graph, f)), f


@pytest.mark.parametrize("suffix", [".parquet", ".csv", ".npz"])
def test_load_run_gives_back_the_run(recorded, tmp_path, suffix):
    path = tmp_path / f"run{suffix}"
    (save_npz if suffix == ".npz" else write_trace)(recorded, path)
    _same_run(load_run(path), recorded)
    assert ctograph.load_run is load_run


def test_trace_rows_and_columns(recorded, tmp_path):
    path = write_trace(recorded, tmp_path / "run.parquet")
    df = pd.read_parquet(path)
    s = recorded.scenario
    n, m, T = s.n_observers, s.n_targets, s.n_steps
    assert len(df) == (T + 1) * (n + m)
    assert list(df.columns) == ["step", "kind", "id", "x", "y", "dest_x", "dest_y", "edge",
                                "from_vertex", "to_vertex", "observed"]  # fmt: skip
    obs = df[df.kind == "observer"]
    tgt = df[df.kind == "target"]
    assert obs[["edge", "observed"]].isna().all().all() and tgt.dest_x.isna().all()
    last = tgt[tgt.step == T].sort_values("id")
    assert (last.observed > 0).sum() == recorded.counts[-1]
    # the counts of every step are the trace's observed targets of that step
    per_step = (tgt.observed > 0).groupby(tgt.step).sum().to_numpy()
    assert np.array_equal(per_step[1:], recorded.counts)
    # the edge column names the undirected road edge of (from_vertex, to_vertex)
    ends = np.sort(recorded.graph.edges[tgt.edge.astype(int)], axis=1)
    pair = np.sort(tgt[["from_vertex", "to_vertex"]].to_numpy(dtype=int), axis=1)
    assert np.array_equal(ends, pair)
    meta = json.loads(pq.read_schema(path).metadata[b"ctograph"])
    assert meta["seed"] == 7 and meta["algorithm"] == "kmeans" and meta["steps"] == T
    assert meta["scenario"] == s.to_dict() and len(meta["counts"]) == T


def test_a_shuffled_trace_reads_the_same(recorded, tmp_path):
    import pyarrow as pa

    table = pq.read_table(write_trace(recorded, tmp_path / "run.parquet"))
    order = np.random.default_rng(0).permutation(table.num_rows)
    shuffled = tmp_path / "shuffled.parquet"
    pq.write_table(table.take(pa.array(order)), shuffled)
    _same_run(load_run(shuffled), recorded)


def test_old_npz_without_the_new_arrays_still_loads(recorded, tmp_path):
    path = save_npz(recorded, tmp_path / "run.npz")
    with np.load(path) as z:
        old = {k: z[k] for k in ("vertices", "edges", "observers", "targets", "counts", "meta")}
    np.savez(tmp_path / "old.npz", **old)
    r = load_run(tmp_path / "old.npz")
    assert np.array_equal(r.observers, recorded.observers) and r.destinations is None
    assert r.observed is None and r.rho == recorded.rho


def test_a_run_on_a_graphml_file_loads_without_the_file(tmp_path):
    g = nx.Graph()
    for i, (x, y) in enumerate([(10, 10), (90, 10), (90, 90), (10, 90)]):
        g.add_node(i, x=float(x), y=float(y))
    g.add_edges_from([(0, 1), (1, 2), (2, 3), (3, 0)])
    gml = tmp_path / "roads.graphml"
    nx.write_graphml(g, gml)
    s = Scenario(n_steps=15, graph=str(gml), width=100, height=100, fit_field=True)
    r = ctograph.simulate(s, "random", seed=1, record=True)
    path = write_trace(r, tmp_path / "run.csv")
    gml.unlink()
    back = load_run(path)
    assert back.scenario.graph == str(gml) and np.array_equal(back.graph.xy, r.graph.xy)


def test_a_plugin_controller_not_installed_is_kept_by_name(recorded, tmp_path):
    path = save_npz(recorded, tmp_path / "run.npz")
    with np.load(path) as z:
        data = {k: z[k] for k in z.files}
    meta = json.loads(str(data["meta"]))
    meta["algorithm"] = "someone.elses:Planner"
    data["meta"] = np.array(json.dumps(meta))
    np.savez(tmp_path / "plugin.npz", **data)
    r = load_run(tmp_path / "plugin.npz")
    assert r.controller == StoredController("someone.elses:Planner", dict(meta["params"]))
    assert r.algorithm == "someone.elses:Planner"


def test_unrecorded_runs_have_no_trace(tmp_path):
    r = ctograph.simulate(Scenario(n_steps=10), "hold")
    with pytest.raises(ValueError, match="not recorded"):
        write_trace(r, tmp_path / "run.parquet")
    assert not (tmp_path / "run.parquet").exists()


@pytest.mark.parametrize(
    "name, content, message",
    [
        ("run.txt", b"", "ends in"),
        ("missing.npz", None, "no such file"),
        ("bad.npz", b"not a zip", "not a readable .npz"),
        ("bad.parquet", b"PAR1 nope", "not a readable Parquet"),
        ("bad.csv", b"step,kind\n0,observer\n", "starts with a line"),
    ],
)
def test_bad_files_are_one_clear_error(tmp_path, name, content, message):
    path = tmp_path / name
    if content is not None:
        path.write_bytes(content)
    with pytest.raises(TraceError, match=message):
        load_run(path)


def test_a_parquet_file_of_something_else_is_refused(tmp_path):
    path = tmp_path / "other.parquet"
    pd.DataFrame({"a": [1, 2]}).to_parquet(path)
    with pytest.raises(TraceError, match="without ctograph trace metadata"):
        load_run(path)
