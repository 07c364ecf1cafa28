"""``target_motion = "sumo"`` (docs/traffic.md, "SUMO"): the mapping of SUMO lanes onto the
road graph (sumolib only, always run), the scenario's checks, and runs of SUMO through
libsumo (extra ``[traffic]``, skipped without it)."""

import importlib.util
from pathlib import Path

import numpy as np
import pytest
import sumolib
from hypothesis import given, settings
from hypothesis import strategies as st

from ctograph import Scenario
from ctograph.config import ConfigError
from ctograph.roads import load
from ctograph.sumo import LaneMap

DATA = Path(__file__).parent / "data"
GRID = DATA / "grid3.net.xml"  # netgenerate --grid --grid.number 3 --grid.length 100 --tls.guess
HAS_LIBSUMO = importlib.util.find_spec("libsumo") is not None
needs_libsumo = pytest.mark.skipif(
    not HAS_LIBSUMO, reason="needs libsumo: pip install 'ctograph[traffic]'"
)

#: A SUMO net written by hand: a curved two-way road A-B whose two directions are drawn
#: apart (different shapes and lengths), a straight road B-C, and an internal lane.
CURVED = """<?xml version="1.0" encoding="UTF-8"?>
<net version="1.20" junctionCornerDetail="5" limitTurnSpeed="5.50">
    <location netOffset="0.00,0.00" convBoundary="0.00,0.00,200.00,40.00"
              origBoundary="0.00,0.00,200.00,40.00" projParameter="!"/>
    <edge id=":B_0" function="internal">
        <lane id=":B_0_0" index="0" speed="13.89" length="2.00" shape="100.00,0.00 100.00,0.00"/>
    </edge>
    <edge id="ab" from="A" to="B" priority="1" shape="0.00,0.00 50.00,40.00 100.00,0.00">
        <lane id="ab_0" index="0" speed="13.89" length="127.06"
              shape="0.00,0.00 50.00,40.00 100.00,0.00"/>
    </edge>
    <edge id="ba" from="B" to="A" priority="1" shape="100.00,0.00 50.00,35.00 0.00,0.00">
        <lane id="ba_0" index="0" speed="13.89" length="120.00"
              shape="100.00,0.00 50.00,35.00 0.00,0.00"/>
    </edge>
    <edge id="bc" from="B" to="C" priority="1">
        <lane id="bc_0" index="0" speed="13.89" length="96.00" shape="100.00,0.00 200.00,0.00"/>
    </edge>
    <edge id="cb" from="C" to="B" priority="1">
        <lane id="cb_0" index="0" speed="13.89" length="96.00" shape="200.00,0.00 100.00,0.00"/>
    </edge>
    <junction id="A" type="dead_end" x="0.00" y="0.00" incLanes="ba_0" intLanes=""
              shape="0.00,0.00"/>
    <junction id="B" type="priority" x="100.00" y="0.00" incLanes="ab_0 cb_0"
              intLanes=":B_0_0" shape="100.00,0.00"/>
    <junction id="C" type="dead_end" x="200.00" y="0.00" incLanes="bc_0" intLanes=""
              shape="200.00,0.00"/>
</net>
"""


@pytest.fixture(scope="module")
def curved(tmp_path_factory):
    path = tmp_path_factory.mktemp("sumo") / "curved.net.xml"
    path.write_text(CURVED)
    return path


def _along(graph, lanes, k, prev, nxt, offset):
    """Reference: distance along chain k to (prev -> nxt, offset), walking its pieces."""
    csr = graph.csr
    done = 0.0
    for p in range(lanes._ptr[k], lanes._ptr[k + 1]):
        s = lanes._slot[p]
        u = lanes._from[p]
        if u == prev and csr.indices[s] == nxt:
            return done + offset
        done += csr.lengths[s]
    raise AssertionError("not on the chain")


def _node_vertex(graph, net_path, node_id):
    node = sumolib.net.readNet(str(net_path)).getNode(node_id)
    at = np.array(node.getCoord()[:2]) - np.asarray(graph.origin)
    return int(np.argmin(np.hypot(*(graph.xy - at).T)))


@pytest.mark.parametrize("net", ["grid", "curved"])
def test_every_edge_of_the_net_is_on_the_graph(net, curved):
    path = GRID if net == "grid" else curved
    graph = load(str(path))
    lanes = LaneMap(path, graph)
    normal = [
        e.getID()
        for e in sumolib.net.readNet(str(path)).getEdges(withInternal=False)
        if e.allows("passenger")
    ]
    assert sorted(lanes.edge_ids) == sorted(normal)
    # the ends of each chain are the edge's junctions
    net_ = sumolib.net.readNet(str(path))
    csr = graph.csr
    for k, eid in enumerate(lanes.edge_ids):
        edge = net_.getEdge(eid)
        first, last = lanes._ptr[k], lanes._ptr[k + 1] - 1
        assert lanes._from[first] == _node_vertex(graph, path, edge.getFromNode().getID())
        end = int(csr.indices[lanes._slot[last]])
        assert end == _node_vertex(graph, path, edge.getToNode().getID())


def test_both_directions_of_a_curved_road_map_onto_the_one_road_kept(curved):
    graph = load(str(curved))
    lanes = LaneMap(curved, graph)
    ab, ba = lanes.index["ab"], lanes.index["ba"]
    # the graph keeps one road A-B (read_sumo: the shapes of one direction)
    assert lanes.chain_length[ab] == pytest.approx(lanes.chain_length[ba])
    a, b = _node_vertex(graph, curved, "A"), _node_vertex(graph, curved, "B")
    # the middle of "ab" and the middle of "ba" are the same point of the road
    p1 = lanes.locate(np.array([ab]), np.array([lanes.lane_length[ab] / 2]))
    p2 = lanes.locate(np.array([ba]), np.array([lanes.lane_length[ba] / 2]))
    xy = graph.xy
    at1 = xy[p1[0]] + (xy[p1[1]] - xy[p1[0]]) * (p1[2] / p1[3])[:, None]
    at2 = xy[p2[0]] + (xy[p2[1]] - xy[p2[0]]) * (p2[2] / p2[3])[:, None]
    np.testing.assert_allclose(at1, at2, atol=1e-9)
    # the start of "ab" is A, of "ba" is B
    start = lanes.locate(np.array([ab, ba]), np.zeros(2))
    assert list(start[0]) == [a, b] and list(start[2]) == [0.0, 0.0]


@settings(max_examples=60, deadline=None)
@given(
    net=st.sampled_from(["grid", "curved"]),
    picks=st.lists(st.tuples(st.integers(0, 10**6), st.floats(-0.1, 1.1)), min_size=1, max_size=20),
)
def test_locate_keeps_vehicles_on_the_graph_at_their_fraction_of_the_road(net, picks, curved):
    path = GRID if net == "grid" else curved
    graph, lanes = _cached(path)
    k = np.array([i % len(lanes.edge_ids) for i, _ in picks])
    pos = np.array([f for _, f in picks]) * lanes.lane_length[k]
    prev, nxt, offset, length = lanes.locate(k, pos)
    csr = graph.csr
    for j in range(k.size):
        row = slice(csr.indptr[prev[j]], csr.indptr[prev[j] + 1])
        assert nxt[j] in csr.indices[row]  # an edge of the graph
        slot = csr.indptr[prev[j]] + int(np.flatnonzero(csr.indices[row] == nxt[j])[0])
        assert length[j] == csr.lengths[slot]
        assert 0.0 <= offset[j] < length[j]
        frac = min(max(pos[j] / lanes.lane_length[k[j]], 0.0), 1.0)
        want = frac * lanes.chain_length[k[j]]
        got = _along(graph, lanes, k[j], prev[j], nxt[j], offset[j])
        assert got == pytest.approx(want, abs=1e-6)
    at = graph.xy[prev] + (graph.xy[nxt] - graph.xy[prev]) * (offset / length)[:, None]
    assert (at >= 0).all() and (at[:, 0] <= graph.extent[0]).all()
    assert (at[:, 1] <= graph.extent[1]).all()


_CACHE: dict = {}


def _cached(path):
    if path not in _CACHE:
        graph = load(str(path))
        _CACHE[path] = (graph, LaneMap(path, graph))
    return _CACHE[path]


# ----------------------------------------------------------- scenario checks


def _sumo_scenario(**kw):
    base = dict(graph=str(GRID), target_motion="sumo", seconds_per_step=1.0,
                target_speed_mps=11.0, n_targets=8, n_observers=2, sensor_range=30.0,
                n_steps=200)  # fmt: skip
    return Scenario(**{**base, **kw})


@pytest.mark.parametrize(
    ("change", "field"),
    [
        ({"graph": "delaunay"}, "graph="),
        ({"graph": "helsinki"}, "graph="),
        ({"fit_field": True}, "fit_field="),
        ({"seconds_per_step": 0.0, "target_speed_mps": 0.0, "target_speed": 11.0},
         "seconds_per_step"),
    ],
)  # fmt: skip
def test_sumo_needs_its_own_net_in_metres_and_seconds(change, field):
    with pytest.raises(ConfigError, match=field):
        _sumo_scenario(**change)


def test_cli_refuses_sumo_on_another_graph_in_one_line(tmp_path, monkeypatch, capsys):
    from ctograph.cli import main

    monkeypatch.chdir(tmp_path)
    code = main(["run", "--motion", "sumo", "--steps", "10"])
    err = capsys.readouterr().err
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("ctograph: error: graph=")
    assert "sumo" in lines[0] and list(tmp_path.iterdir()) == []


def test_without_libsumo_a_run_names_the_extra(monkeypatch):
    import sys

    from ctograph import Simulation

    monkeypatch.setitem(sys.modules, "libsumo", None)  # as if the extra were not installed
    with pytest.raises(ConfigError, match=r"ctograph\[traffic\]"):
        Simulation(_sumo_scenario(), "kmeans", 0)


# ------------------------------------------------------------- SUMO runs


@needs_libsumo
def test_sumo_run_keeps_every_vehicle_on_the_graph_within_its_speed():
    from ctograph import Simulation

    s = _sumo_scenario(n_steps=400)
    sim = Simulation(s, "kmeans", 3, record=True)
    r = sim.run()
    graph, lanes = _cached(GRID)
    csr = graph.csr
    edges = r.target_edges  # (T+1, M, 2)
    for u, v in edges.reshape(-1, 2):
        assert v in csr.indices[csr.indptr[u] : csr.indptr[u + 1]]
    xy = r.targets
    assert (xy >= 0).all() and (xy[..., 0] <= s.width).all() and (xy[..., 1] <= s.height).all()
    # a vehicle drives at most RV metres of lane a step; a lane position is mapped at the same
    # fraction of its road, so it moves at most RV x (road length / lane length) on the graph
    step = np.hypot(*np.diff(xy, axis=0).transpose(2, 0, 1))
    ratio = float(np.max(lanes.chain_length / lanes.lane_length))
    assert step.max() <= s.target_speed * ratio + 1e-9
    assert (step > 0).mean() > 0.5  # they drive (lights and queues stop some of them)
    assert sim.sumo_fleet.reroutes > 0  # destinations reached and new ones drawn
    # the fleet stays M strong: every vehicle is seen moving in the last quarter
    assert (step[-100:].sum(axis=0) > 0).all()


@needs_libsumo
def test_sumo_run_is_fixed_by_the_seed_on_every_backend():
    from ctograph import simulate

    s = _sumo_scenario()
    a = simulate(s, "kmeans", 5, record=True)
    b = simulate(s, "kmeans", 5, backend="numpy", record=True)
    c = simulate(s, "hchp", 5, backend="numba", record=True)
    other = simulate(s, "kmeans", 6, record=True)
    assert np.array_equal(a.counts, b.counts)
    assert np.array_equal(a.targets, b.targets)
    assert np.array_equal(a.targets, c.targets)  # the vehicles do not depend on the planner
    assert not np.array_equal(a.targets, other.targets)


@needs_libsumo
def test_one_sumo_per_process_and_no_snapshot():
    from ctograph import Simulation

    first = Simulation(_sumo_scenario(), "kmeans", 0)
    first.step(5)
    with pytest.raises(RuntimeError, match="cannot be branched"):
        first.snapshot()
    second = Simulation(_sumo_scenario(), "kmeans", 1)
    with pytest.raises(RuntimeError, match="one SUMO per process"):
        first.step(1)
    second.step(3)
    assert second.t == 3


@needs_libsumo
def test_sweep_with_two_workers_gives_the_runs_of_one(tmp_path, capsys):
    import pandas as pd

    from ctograph.cli import main

    (tmp_path / "grid3.net.xml").write_bytes(GRID.read_bytes())
    (tmp_path / "sweep.toml").write_text(
        'name = "sumo-grid"\ndescription = "SUMO vehicles on a grid"\n'
        "seeds = { start = 0, count = 2 }\n[base]\n"
        'graph = "grid3.net.xml"\ntarget_motion = "sumo"\nseconds_per_step = 1.0\n'
        "n_steps = 100\nn_targets = 6\ntarget_speed_mps = 11.0\nsensor_range = 30.0\n"
        '[vary]\nn_observers = [2, 3]\n[[controllers]]\nname = "kmeans"\n'
    )
    rho = {}
    for jobs in (1, 2):
        out = tmp_path / f"jobs{jobs}"
        args = ["sweep", str(tmp_path / "sweep.toml"), "--out", str(out), "--jobs", str(jobs)]
        assert main([*args, "-q", "--no-figures"]) == 0
        parts = sorted(out.rglob("*.parquet"))
        runs = pd.concat([pd.read_parquet(p) for p in parts])
        rho[jobs] = runs.set_index("run_key")["rho"].sort_index()
    capsys.readouterr()
    assert len(rho[1]) == 4 and rho[1].equals(rho[2])


#: Two-way roads A-B-C (turning round at the dead ends) and a one-way street B -> D with no
#: way back: a trap that a vehicle sent there could never leave.
ONE_WAY = """<?xml version="1.0" encoding="UTF-8"?>
<net version="1.20">
    <location netOffset="0.00,0.00" convBoundary="0.00,0.00,200.00,100.00"
              origBoundary="0.00,0.00,200.00,100.00" projParameter="!"/>
    <edge id="ab" from="A" to="B" priority="1">
        <lane id="ab_0" index="0" speed="13.89" length="100.00" shape="0.00,0.00 100.00,0.00"/>
    </edge>
    <edge id="ba" from="B" to="A" priority="1">
        <lane id="ba_0" index="0" speed="13.89" length="100.00" shape="100.00,0.00 0.00,0.00"/>
    </edge>
    <edge id="bc" from="B" to="C" priority="1">
        <lane id="bc_0" index="0" speed="13.89" length="100.00" shape="100.00,0.00 200.00,0.00"/>
    </edge>
    <edge id="bd" from="B" to="D" priority="1">
        <lane id="bd_0" index="0" speed="13.89" length="100.00" shape="100.00,0.00 100.00,100.00"/>
    </edge>
    <edge id="cb" from="C" to="B" priority="1">
        <lane id="cb_0" index="0" speed="13.89" length="100.00" shape="200.00,0.00 100.00,0.00"/>
    </edge>
    <junction id="A" type="dead_end" x="0.00" y="0.00" incLanes="ba_0" intLanes=""
              shape="0.00,0.00"/>
    <junction id="B" type="priority" x="100.00" y="0.00" incLanes="ab_0 cb_0" intLanes=""
              shape="100.00,0.00"/>
    <junction id="C" type="dead_end" x="200.00" y="0.00" incLanes="bc_0" intLanes=""
              shape="200.00,0.00"/>
    <junction id="D" type="dead_end" x="100.00" y="100.00" incLanes="bd_0" intLanes=""
              shape="100.00,100.00"/>
    <connection from="ab" to="bc" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="ab" to="bd" fromLane="0" toLane="0" dir="l" state="M"/>
    <connection from="cb" to="ba" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="cb" to="bd" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from="ba" to="ab" fromLane="0" toLane="0" dir="t" state="M"/>
    <connection from="bc" to="cb" fromLane="0" toLane="0" dir="t" state="M"/>
</net>
"""


def test_vehicles_depart_and_are_sent_only_where_they_can_come_back_from(tmp_path):
    path = tmp_path / "one-way.net.xml"
    path.write_text(ONE_WAY)
    lanes = LaneMap(path, load(path))
    assert set(lanes.edge_ids) == {"ab", "ba", "bc", "bd", "cb"}
    routable = {lanes.edge_ids[k] for k in lanes.routable}
    assert routable == {"ab", "ba", "bc", "cb"}
    assert list(lanes.routable) == sorted(lanes.routable)


@needs_libsumo
def test_a_fleet_on_a_net_with_a_one_way_trap_never_drives_into_it(tmp_path):
    import subprocess

    import sumo

    from ctograph import Simulation

    (tmp_path / "n.nod.xml").write_text(
        '<nodes><node id="A" x="0" y="0"/><node id="B" x="100" y="0"/>'
        '<node id="C" x="200" y="0"/><node id="D" x="100" y="100"/></nodes>'
    )
    two_way = "".join(
        f'<edge id="{a}{b}" from="{a.upper()}" to="{b.upper()}" numLanes="1" speed="13.89"/>'
        for a, b in ("ab", "ba", "bc", "cb", "bd")  # bd: one way, no road back from D
    )
    (tmp_path / "n.edg.xml").write_text(f"<edges>{two_way}</edges>")
    path = tmp_path / "one-way.net.xml"
    netconvert = str(Path(sumo.SUMO_HOME) / "bin" / "netconvert")
    subprocess.run([netconvert, "-n", str(tmp_path / "n.nod.xml"), "-e",
                    str(tmp_path / "n.edg.xml"), "-o", str(path), "--no-warnings"],
                   check=True, capture_output=True)  # fmt: skip
    s = _sumo_scenario(graph=str(path), n_targets=6, n_steps=300)
    sim = Simulation(s, "hold", 0, record=True)
    r = sim.run()
    assert {sim.sumo_fleet.lanes.edge_ids[k] for k in sim.sumo_fleet.lanes.routable} == {
        "ab", "ba", "bc", "cb",
    }  # fmt: skip
    trap = _node_vertex(sim.world.graph, path, "D")
    assert not (r.target_edges == trap).any()
    assert sim.sumo_fleet.reroutes > 0


def test_a_sumo_run_key_holds_the_sumo_version(monkeypatch):
    import importlib.metadata

    from ctograph import ControllerSpec
    from ctograph.experiments.sweep import run_key

    real = importlib.metadata.version

    def fake(name, release):
        return release if name == "libsumo" else real(name)

    spec, s = ControllerSpec("kmeans"), _sumo_scenario()
    monkeypatch.setattr(importlib.metadata, "version", lambda n: fake(n, "1.20.0"))
    older = run_key(s, spec, 0)
    monkeypatch.setattr(importlib.metadata, "version", lambda n: fake(n, "1.28.0"))
    assert run_key(s, spec, 0) != older
    # other motions do not depend on it
    walk = _sumo_scenario(target_motion="random-walk")
    newer = run_key(walk, spec, 0)
    monkeypatch.setattr(importlib.metadata, "version", lambda n: fake(n, "1.20.0"))
    assert run_key(walk, spec, 0) == newer


def test_a_sumo_run_key_without_libsumo_names_the_extra(monkeypatch):
    import importlib.metadata

    from ctograph import ControllerSpec
    from ctograph.experiments.sweep import run_key

    def missing(name):
        raise importlib.metadata.PackageNotFoundError(name)

    monkeypatch.setattr(importlib.metadata, "version", missing)
    with pytest.raises(ConfigError, match=r"ctograph\[traffic\]"):
        run_key(_sumo_scenario(), ControllerSpec("kmeans"), 0)


def test_osm_net_refuses_what_is_not_a_file_in_one_line(tmp_path):
    from ctograph.sumo import osm_net

    for bad in (tmp_path / "missing.osm", tmp_path):
        with pytest.raises(ConfigError, match=r"^osm_net: .* is not a file$"):
            osm_net(bad, tmp_path / "out.net.xml")
    assert not (tmp_path / "out.net.xml").exists()


@pytest.mark.skipif(
    importlib.util.find_spec("sumo") is None,
    reason="needs netconvert: pip install 'ctograph[traffic]'",
)
def test_osm_net_of_a_broken_map_is_one_line_naming_netconvert(tmp_path):
    from ctograph.sumo import osm_net

    broken = tmp_path / "broken.osm"
    broken.write_text("<osm><way id='1'><nd ref=")
    with pytest.raises(ConfigError, match=r"^netconvert could not write ") as err:
        osm_net(broken, tmp_path / "out.net.xml")
    assert "\n" not in str(err.value)
