"""Road speeds (docs/traffic.md "Road speeds", model §2): reading them from maps, trips that
drive them, and predictions that know or learn them."""

import gzip
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.sparse.csgraph import dijkstra

from ctograph import ControllerSpec, Scenario, Simulation, roads, simulate
from ctograph._kernels.prediction import (
    LEARNED,
    ORACLE,
    default_limits,
    empty_predicted,
    predict_turns_nb,
)
from ctograph._kernels.state import NO_GOAL, TargetState
from ctograph._kernels.traffic import advance_trips_nb, observe_nb
from ctograph.config import ConfigError
from ctograph.experiments.sweep import run_key
from ctograph.graph import delaunay, from_edges
from ctograph.prediction import predict_turns_np
from ctograph.roads.speeds import DEFAULT_KPH, fill_speeds, parse_highway, parse_maxspeed
from ctograph.targets import place, positions_np
from ctograph.traffic import (
    _adjacency,
    advance_trips_np,
    build_traffic,
    observe_np,
    route_table,
    route_table_np,
    slot_pace,
    slots_np,
)

# ---------------------------------------------------------------- reading speeds


@pytest.mark.parametrize(
    ("value", "kph"),
    [
        ("50", 50.0), ("30 mph", 30 * 1.609344), ("20 knots", 20 * 1.852), ("30;50", 40.0),
        ("['30', '50']", 40.0), (["30", "60"], 45.0), ("FI:urban", 50.0), ("FI:rural", 80.0),
        ("DE:zone30", 30.0), ("DE:zone:20", 20.0), ("XX:rural", 90.0), ("RU:urban", 60.0),
        (40, 40.0), (12.5, 12.5), ("none", math.nan), ("signals", math.nan), ("", math.nan),
        (None, math.nan), ("walk", math.nan), ("-5", math.nan), (0, math.nan),
    ],
)  # fmt: skip
def test_maxspeed_values_are_read_as_osmnx_and_the_osm_wiki_say(value, kph):
    got = parse_maxspeed(value)
    assert (math.isnan(got) and math.isnan(kph)) or got == pytest.approx(kph)


def test_highway_of_a_list_is_its_first_class():
    assert parse_highway("['residential', 'primary']") == "residential"
    assert parse_highway(["tertiary", "primary"]) == "tertiary"
    assert parse_highway("primary") == "primary" and parse_highway(None) == ""


def test_missing_speeds_take_their_class_mean_then_the_class_default():
    kph = np.array([30.0, np.nan, 50.0, np.nan, 70.0, np.nan, np.nan])
    cls = ("residential", "residential", "residential", "primary", "primary", "motorway", "x")
    out = fill_speeds(kph, cls)
    assert out.tolist() == [30.0, 40.0, 50.0, 70.0, 70.0, DEFAULT_KPH["motorway"], 50.0]
    assert fill_speeds(np.full(3, np.nan), ("primary",) * 3) is None  # a map without speeds


def _graphml(tmp_path, edges: str):
    text = f"""<?xml version="1.0" encoding="utf-8"?>
<graphml xmlns="http://graphml.graphdrawing.org/xmlns">
<key id="x" for="node" attr.name="x" attr.type="double"/>
<key id="y" for="node" attr.name="y" attr.type="double"/>
<key id="s" for="edge" attr.name="speed_kph" attr.type="double"/>
<key id="m" for="edge" attr.name="maxspeed" attr.type="string"/>
<key id="h" for="edge" attr.name="highway" attr.type="string"/>
<graph edgedefault="undirected">
<node id="a"><data key="x">0</data><data key="y">0</data></node>
<node id="b"><data key="x">100</data><data key="y">0</data></node>
<node id="c"><data key="x">100</data><data key="y">100</data></node>
<node id="d"><data key="x">0</data><data key="y">100</data></node>
{edges}
</graph></graphml>"""
    path = tmp_path / "speeds.graphml"
    path.write_text(text)
    return path


def test_graphml_speeds_per_slot_in_metres_per_second(tmp_path):
    path = _graphml(
        tmp_path,
        '<edge source="a" target="b"><data key="s">36</data><data key="m">50</data></edge>'
        '<edge source="b" target="c"><data key="m">30 mph</data></edge>'
        '<edge source="c" target="d"><data key="h">residential</data></edge>'
        '<edge source="d" target="a"><data key="m">FI:urban</data>'
        '<data key="h">residential</data></edge>',
    )
    g = roads.build(roads.read_network(path))
    assert g.has_speeds and g.speeds.shape == g.lengths.shape
    a, b, c, d = (int(np.argmin(np.hypot(*(g.xy - g.xy.min(0) - p).T)))
                  for p in ((0, 0), (100, 0), (100, 100), (0, 100)))  # fmt: skip
    kph = {tuple(sorted(e)): g.speeds[g.slot(*e)] * 3.6 for e in ((a, b), (b, c), (c, d), (d, a))}
    assert kph[tuple(sorted((a, b)))] == pytest.approx(36.0)  # speed_kph wins over maxspeed
    assert kph[tuple(sorted((b, c)))] == pytest.approx(30 * 1.609344)
    assert kph[tuple(sorted((d, a)))] == pytest.approx(50.0)
    assert kph[tuple(sorted((c, d)))] == pytest.approx(50.0)  # its class's mean
    for u, v in g.edges:  # the same both ways
        assert g.speeds[g.slot(u, v)] == g.speeds[g.slot(v, u)]
    # written back by convert and read again: the same speeds
    out = roads.convert(path, tmp_path / "again.graphml.gz")
    assert b"speed_kph" in gzip.open(out).read()
    again = roads.build(roads.read_network(out))
    assert np.array_equal(again.speeds, g.speeds)


def test_an_osmnx_graph_in_memory_gives_its_speeds():
    import networkx as nx

    g = nx.MultiDiGraph(crs="EPSG:32635")
    for i, (x, y) in enumerate(((0, 0), (100, 0), (100, 80), (0, 80))):
        g.add_node(i, x=float(x), y=float(y))
    # both directions of a street, osmnx style; lists where osmnx merged ways
    g.add_edge(0, 1, highway="primary", maxspeed="50", speed_kph=50.0)
    g.add_edge(1, 0, highway="primary", maxspeed="50", speed_kph=50.0)
    g.add_edge(1, 2, highway=["residential", "primary"], maxspeed=["30", "40"])
    g.add_edge(2, 3, highway="residential")
    g.add_edge(3, 0, highway="residential", maxspeed="20 mph")
    r = roads.load(g)
    kph = {tuple(sorted((int(u), int(v)))): r.speeds[r.slot(u, v)] * 3.6 for u, v in r.edges}
    assert kph[(0, 1)] == pytest.approx(50.0) and kph[(1, 2)] == pytest.approx(35.0)
    assert kph[(0, 3)] == pytest.approx(20 * 1.609344)
    assert kph[(2, 3)] == pytest.approx((35.0 + 20 * 1.609344) / 2)  # residential's mean


def test_a_graph_without_speeds_keeps_its_digest_and_one_with_them_gets_another(tmp_path):
    xy = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]]
    edges = [[0, 1], [1, 2], [2, 0], [1, 0]]
    plain = from_edges(xy, edges)
    fast = from_edges(xy, edges, speeds=[5.0, 6.0, 7.0, 8.0])
    assert not plain.has_speeds and plain.digest != fast.digest
    assert fast.speeds[fast.slot(0, 1)] == 5.0 == fast.speeds[fast.slot(1, 0)]  # first counts
    assert fast.speeds[fast.slot(2, 0)] == 7.0 and not fast.speeds.flags.writeable
    with pytest.raises(ValueError, match="speeds"):
        from_edges(xy, edges, speeds=[5.0, 0.0, 7.0, 8.0])


def test_the_shipped_helsinki_map_has_its_osm_speeds():
    g = roads.load("helsinki")
    assert g.has_speeds and g.n_vertices == 1381 and g.n_edges == 1445
    kph = np.round(g.speeds * 3.6, 6)
    # maxspeed 30 or 40 on every way but one unclassified road: its class's mean
    odd = (kph != 30.0) & (kph != 40.0)
    assert 0 < odd.sum() <= 8 and ((kph[odd] > 30.0) & (kph[odd] < 40.0)).all()
    assert (kph == 30.0).mean() > 0.5


def test_a_fitted_map_scales_its_speeds_with_its_lengths():
    real = roads.load("helsinki")
    fitted = roads.load("helsinki", (150.0, 150.0))
    assert np.array_equal(real.indices, fitted.indices)
    scale = fitted.lengths / real.lengths
    assert np.allclose(fitted.speeds / real.speeds, scale, rtol=1e-9)
    assert np.allclose(scale, scale[0], rtol=1e-9)


def test_sumo_lane_speeds_are_the_road_speeds():
    pytest.importorskip("sumolib", reason="SUMO networks need the [roads] extra (sumolib)")
    g = roads.load("tests/data/grid3.net.xml")
    assert g.has_speeds
    assert np.allclose(g.speeds, 13.89)  # netgenerate's default lane speed, m/s


def test_osm_maxspeed_tags_become_speeds(tmp_path):
    pytest.importorskip("osmium", reason="OpenStreetMap files need the [roads] extra (osmium)")
    nodes = "".join(
        f'<node id="{i}" lat="{60 + 0.001 * (i % 3)}" lon="{24 + 0.001 * (i // 3)}"/>'
        for i in range(1, 7)
    )
    ways = (
        '<way id="1"><nd ref="1"/><nd ref="2"/><nd ref="3"/>'
        '<tag k="highway" v="primary"/><tag k="maxspeed" v="50"/></way>'
        '<way id="2"><nd ref="3"/><nd ref="6"/>'
        '<tag k="highway" v="residential"/><tag k="maxspeed" v="FI:urban"/></way>'
        '<way id="3"><nd ref="6"/><nd ref="5"/><nd ref="4"/><nd ref="1"/>'
        '<tag k="highway" v="primary"/></way>'
    )
    path = tmp_path / "tiny.osm"
    path.write_text(f'<?xml version="1.0"?><osm version="0.6">{nodes}{ways}</osm>')
    g = roads.load(path)
    assert g.has_speeds
    assert np.allclose(np.unique(np.round(g.speeds * 3.6, 9)), [50.0])  # class mean of primary


# ---------------------------------------------------------------- trips on roads with speeds


def _speedy(seed, n=25, asymmetric=False):
    """A Delaunay graph with a speed per slot (field units per second, 0.1 to 2)."""
    g = delaunay(n, 150.0, 150.0, np.random.default_rng(seed))
    rng = np.random.default_rng(seed + 100)
    per_edge = rng.uniform(0.1, 2.0, g.n_edges)
    g = from_edges(g.xy, g.edges, speeds=per_edge, extent=(150.0, 150.0))
    if asymmetric:
        g = type(g)(**{**g.__dict__, "speeds": rng.uniform(0.1, 2.0, g.lengths.shape[0])})
    return g


def _time_of(g, pace, slot):
    return g.lengths[slot] / pace[slot]


@pytest.mark.parametrize("asymmetric", [False, True])
def test_travel_time_routes_are_shortest_by_time(asymmetric):
    g = _speedy(1, asymmetric=asymmetric)
    pace = slot_pace(g, 1.0, 1.5)
    assert (pace > 0).all() and (pace <= 1).all() and (pace < 1).any() and (pace == 1).any()
    hop = route_table(g, pace)
    assert np.array_equal(hop, route_table_np(g, pace))
    dist = dijkstra(_adjacency(g, pace), directed=True)  # u -> v costs length / pace
    for start in range(g.n_vertices):
        for goal in range(g.n_vertices):
            total, v, visited = 0.0, start, 0
            while v != goal:
                slot = hop[goal, v]
                total += _time_of(g, pace, slot)
                v = g.indices[slot]
                visited += 1
                assert visited < g.n_vertices
            assert total == pytest.approx(dist[start, goal])
    assert not np.array_equal(hop, route_table(g))  # time is not length here


def _trips(g, m, seed, cap, pace):
    t = place(g, m, np.random.default_rng(seed + 1))
    tr = build_traffic("trips", g, m, learn=False, pace=pace)
    return t, tr


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), cap=st.floats(0.05, 40.0), steps=st.integers(1, 30),
       asymmetric=st.booleans())  # fmt: skip
def test_timed_trips_kernel_matches_its_twin_and_keeps_the_invariants(seed, cap, steps,
                                                                      asymmetric):  # fmt: skip
    g = _speedy(seed % 5, asymmetric=asymmetric)
    pace = slot_pace(g, 1.0, cap)
    t_nb, tr_nb = _trips(g, 12, seed, cap, pace)
    t_np, tr_np = t_nb.copy(), tr_nb.copy()
    key = np.uint64(seed)
    out = np.empty((12, 2))
    for k in range(steps):
        before_xy = out.copy() if k else positions_np(g, t_nb)
        before = t_nb.copy()
        advance_trips_nb(g.csr, t_nb, tr_nb, cap, key, out)
        advance_trips_np(g, t_np, tr_np, cap, int(key))
        for a, b in zip(t_nb, t_np, strict=True):
            assert np.array_equal(a, b)
        assert np.array_equal(tr_nb.goal, tr_np.goal)
        assert np.array_equal(out, positions_np(g, t_np))
        slots = slots_np(g, t_nb.prev, t_nb.next)
        assert np.array_equal(g.indices[slots], t_nb.next)
        assert np.array_equal(g.lengths[slots], t_nb.length)
        assert ((t_nb.offset >= 0) & (t_nb.offset < t_nb.length)).all()
        assert ((out >= 0) & (out <= 150.0)).all()
        moved = np.hypot(*(out - before_xy).T)
        assert (moved <= cap * (1 + 1e-12) + 1e-9).all()  # the cap still holds
        old = slots_np(g, before.prev, before.next)
        tol = 1e-9 * (1 + cap)
        stayed = (
            (before.prev == t_nb.prev) & (before.next == t_nb.next) & (t_nb.offset >= before.offset)
        )
        # staying on a road: exactly its pace * cap; crossing: the old road's rest and the new
        # road's part each within what a step at their own speed allows
        drove = t_nb.offset - before.offset
        assert np.allclose(drove[stayed], (pace[old] * cap)[stayed], rtol=1e-12, atol=tol)
        left = ~stayed
        assert (before.length - before.offset <= pace[old] * cap + tol)[left].all()
        assert (t_nb.offset <= pace[slots] * cap + tol)[left].all()


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 10_000), cap=st.floats(0.05, 30.0), steps=st.integers(1, 20))
def test_timed_trips_with_every_pace_one_are_todays_trips(seed, cap, steps):
    g = delaunay(25, 150.0, 150.0, np.random.default_rng(seed % 5))
    t_a = place(g, 10, np.random.default_rng(seed))
    plain = build_traffic("trips", g, 10, learn=False)
    timed = build_traffic("trips", g, 10, learn=False, routes=plain.hop,
                          pace=np.ones(g.lengths.shape[0]))  # fmt: skip
    t_b = t_a.copy()
    out_a, out_b = np.empty((10, 2)), np.empty((10, 2))
    for _ in range(steps):
        advance_trips_nb(g.csr, t_a, plain, cap, np.uint64(seed), out_a)
        advance_trips_nb(g.csr, t_b, timed, cap, np.uint64(seed), out_b)
        assert np.array_equal(out_a, out_b)
        for a, b in zip(t_a, t_b, strict=True):
            assert np.array_equal(a, b)


# ---------------------------------------------------------------- predictions with speeds


def _predict(kind, tr, g, t, distance, u_turns, backend, max_paths=16):
    out = empty_predicted(t.n_targets, max_paths)
    f = predict_turns_nb if backend == "numba" else predict_turns_np
    f(g.csr, t, distance, u_turns, default_limits(max_paths), out, kind, tr, 0)
    return out


def _learned_traffic(g, m, rng, pace=None):
    tr = build_traffic("trips", g, m, learn=True, pace=pace, learn_speeds=True)
    tr.counts[:] = rng.integers(0, 5, tr.counts.shape[0])
    tr.goal[:] = rng.integers(-1, g.n_vertices, m)
    tr.pace_n[:] = rng.integers(0, 6, tr.pace_n.shape[0])
    tr.pace_seen[:] = tr.pace_n * rng.uniform(0.05, 1.0, tr.pace_n.shape[0])
    return tr


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 1000), distance=st.floats(0.0, 60.0), u_turns=st.booleans(),
       max_paths=st.integers(1, 24))  # fmt: skip
def test_timed_predictions_match_their_twin(seed, distance, u_turns, max_paths):
    g = _speedy(seed % 4)
    t = place(g, 6, np.random.default_rng(seed))
    rng = np.random.default_rng(seed)
    tr = _learned_traffic(g, 6, rng, pace=slot_pace(g, 1.0, 1.5))
    for kind in (LEARNED, ORACLE):
        a = _predict(kind, tr, g, t, distance, u_turns, "numba", max_paths)
        b = _predict(kind, tr, g, t, distance, u_turns, "numpy", max_paths)
        for x, y in zip(a, b, strict=True):
            assert np.array_equal(x, y, equal_nan=True)
        assert np.allclose(a.prob.reshape(6, max_paths).sum(axis=1), 1.0)
        ok = a.prev >= 0
        assert ((a.offset[ok] >= 0) & (a.offset[ok] <= g.lengths.max())).all()


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 1000), distance=st.floats(0.0, 60.0), u_turns=st.booleans(),
       max_paths=st.integers(1, 24))  # fmt: skip
def test_timed_predictions_with_every_pace_one_are_the_distance_predictions(
    seed, distance, u_turns, max_paths
):
    g = delaunay(25, 150.0, 150.0, np.random.default_rng(seed % 4))
    t = place(g, 6, np.random.default_rng(seed))
    rng = np.random.default_rng(seed)
    plain = build_traffic("trips", g, 6, learn=True)
    plain.counts[:] = rng.integers(0, 5, plain.counts.shape[0])
    plain.goal[:] = rng.integers(-1, g.n_vertices, 6)
    ones = np.ones(g.lengths.shape[0])
    timed = build_traffic("trips", g, 6, learn=True, routes=plain.hop, pace=ones,
                          learn_speeds=True)  # fmt: skip
    timed.counts[:] = plain.counts
    timed.goal[:] = plain.goal
    timed.pace_n[:] = rng.integers(0, 4, ones.shape[0])
    timed.pace_seen[:] = timed.pace_n  # every pace seen is 1
    for kind in (LEARNED, ORACLE):
        a = _predict(kind, plain, g, t, distance, u_turns, "numba", max_paths)
        b = _predict(kind, timed, g, t, distance, u_turns, "numba", max_paths)
        for x, y in zip(a, b, strict=True):
            assert np.array_equal(x, y, equal_nan=True)


def _brute_force(g, kind, tr, u, v, length, offset, budget, goal, u_turns):
    """Every leaf (prev, next, offset, prob) of a time budget, by plain recursion."""
    from ctograph.prediction import pace_of_np, turn_weights_np

    leaves = []

    def walk(u, v, length, off, remaining, p, goal, slot):
        r = pace_of_np(kind, tr, slot)
        if off + remaining * r < length:
            leaves.append((u, v, off + remaining * r, p))
            return
        remaining = max(0.0, remaining - (length - off) / r)
        q, child_goal = turn_weights_np(kind, tr, g.indptr, g.indices, u, v, goal, u_turns)
        for k, x in enumerate(q):
            if x > 0.0:
                s = g.indptr[v] + k
                walk(v, g.indices[s], g.lengths[s], 0.0, remaining, p * x, child_goal, s)

    walk(u, v, length, offset, budget, 1.0, goal, g.slot(u, v))
    return leaves


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("kind", [LEARNED, ORACLE])
def test_timed_prediction_is_the_brute_force_enumeration(seed, kind):
    g = _speedy(seed, n=12)
    rng = np.random.default_rng(seed)
    t = place(g, 4, rng)
    tr = _learned_traffic(g, 4, rng, pace=slot_pace(g, 1.0, 1.0))
    distance = 2.0 * float(np.median(g.lengths))
    p = _predict(kind, tr, g, t, distance, False, "numba", max_paths=4000)
    for j in range(4):
        goal = int(tr.goal[j]) if kind == ORACLE else 0
        leaves = _brute_force(g, kind, tr, int(t.prev[j]), int(t.next[j]), t.length[j],
                              t.offset[j], distance, goal, False)  # fmt: skip
        rows = slice(j * 4000, j * 4000 + p.count[j])
        assert p.count[j] == len(leaves) and p.exact[j]
        got = sorted(zip(p.prev[rows], p.next[rows], p.offset[rows], p.prob[rows], strict=True))
        want = sorted(leaves)
        for a, b in zip(got, want, strict=True):
            assert a[:2] == b[:2] and a[2] == pytest.approx(b[2]) and a[3] == pytest.approx(b[3])


def test_oracle_with_speeds_predicts_the_timed_trip_itself():
    g = _speedy(3)
    pace = slot_pace(g, 1.0, 1.0)
    t, tr = _trips(g, 10, 3, 1.0, pace)
    out = np.empty((10, 2))
    advance_trips_nb(g.csr, t, tr, 60.0, np.uint64(3), out)
    draws = t.decisions.copy()
    future_t, future_tr = t.copy(), tr.copy()
    for _ in range(8):  # eight steps at RV 2.5
        advance_trips_nb(g.csr, future_t, future_tr, 2.5, np.uint64(3), out)
    checked = 0
    for h_steps in (8,):
        p = _predict(ORACLE, tr, g, t, 2.5 * h_steps, True, "numba")
        for j in range(10):
            if tr.goal[j] == NO_GOAL or future_t.decisions[j] != draws[j]:
                continue
            assert p.count[j] == 1 and p.next[j * 16] == future_t.next[j]
            assert p.offset[j * 16] == pytest.approx(future_t.offset[j], abs=1e-9)
            checked += 1
    assert checked >= 4


# ---------------------------------------------------------------- learning speeds


def test_a_target_seen_twice_on_a_road_gives_its_pace():
    g = from_edges([[0.0, 0.0], [10.0, 0.0], [20.0, 0.0]], [[0, 1], [1, 2]])
    tr = build_traffic("random-walk", g, 1, learn=True, learn_speeds=True)
    obs = np.array([[5.0, 0.0]])
    for step, off in ((1, 2.0), (2, 3.0), (3, 3.5)):
        t = TargetState(np.array([0]), np.array([1]), np.array([off]), np.array([10.0]),
                        np.array([0]))  # fmt: skip
        observe_nb(g.csr, t, obs, positions_np(g, t), 50.0, step, tr, 2.0)
    slot = g.slot(0, 1)
    assert tr.pace_n[slot] == 2.0 and tr.pace_seen[slot] == pytest.approx(0.5 + 0.25)
    assert tr.pace_n.sum() == 2.0
    # not seen at the step before: no sample
    t = TargetState(np.array([0]), np.array([1]), np.array([5.0]), np.array([10.0]),
                    np.array([0]))  # fmt: skip
    observe_nb(g.csr, t, obs, positions_np(g, t), 50.0, 5, tr, 2.0)
    assert tr.pace_n.sum() == 2.0


@settings(max_examples=8, deadline=None)
@given(seed=st.integers(0, 1000))
def test_speed_learning_matches_its_twin_and_finds_the_true_paces(seed):
    g = _speedy(seed % 4)
    cap = 1.5
    pace = slot_pace(g, 1.0, cap)
    t, tr = _trips(g, 16, seed, cap, pace)
    learn = build_traffic("trips", g, 16, learn=True, routes=tr.hop, pace=pace,
                          learn_speeds=True)  # fmt: skip
    learn_np = learn.copy()
    observers = np.random.default_rng(seed).uniform(0, 150, (8, 2))
    for step in range(1, 150):
        advance_trips_np(g, t, tr, cap, seed)
        xy = positions_np(g, t)
        observe_nb(g.csr, t, observers, xy, 40.0, step, learn, cap)
        observe_np(g, t, observers, xy, 40.0, step, learn_np, cap)
    for name in ("counts", "pace_seen", "pace_n", "seen_offset", "seen_step"):
        assert np.array_equal(getattr(learn, name), getattr(learn_np, name))
    seen = learn.pace_n > 0
    assert seen.any()
    assert np.allclose((learn.pace_seen / np.maximum(learn.pace_n, 1))[seen], pace[seen])


# ---------------------------------------------------------------- scenarios and runs


def _world_graph():
    return _speedy(7, n=30)


def test_road_speeds_default_keeps_every_scenario_and_key():
    s = Scenario()
    assert s.road_speeds == "ignore" and "road_speeds" not in s.to_dict()
    g = _world_graph()
    a = Scenario(graph=g, target_motion="trips", seconds_per_step=1.0, n_steps=60)
    key = run_key(a, ControllerSpec("kmeans"), 0)
    b = a.replace(road_speeds="map")
    assert b.to_dict()["road_speeds"] == "map" and run_key(b, ControllerSpec("kmeans"), 0) != key
    # a graph with speeds, speeds ignored: the run is that of the same graph without them
    plain = from_edges(g.xy, g.edges, extent=(150.0, 150.0))
    c = Scenario(graph=plain, target_motion="trips", seconds_per_step=1.0, n_steps=60)
    assert np.array_equal(
        simulate(a, "kmeans", seed=1).counts, simulate(c, "kmeans", seed=1).counts
    )


def test_bad_road_speeds_are_one_clear_line():
    g = _world_graph()
    with pytest.raises(ConfigError, match="road_speeds='fast'.*ignore.*map"):
        Scenario(road_speeds="fast")
    with pytest.raises(ConfigError, match="road_speeds='map': needs target_motion"):
        Scenario(graph=g, road_speeds="map", seconds_per_step=1.0)
    with pytest.raises(ConfigError, match="road_speeds='map': needs seconds_per_step"):
        Scenario(graph=g, road_speeds="map", target_motion="trips")
    with pytest.raises(ConfigError, match="states no road speeds"):
        Scenario(road_speeds="map", target_motion="trips", seconds_per_step=1.0)


@pytest.mark.parametrize("controller", ["kmeans", "hchp", "greedy-predictive"])
@pytest.mark.parametrize("predictor", ["learned", "oracle"])
def test_every_backend_gives_the_same_run_on_roads_with_speeds(controller, predictor):
    s = Scenario(graph=_world_graph(), target_motion="trips", road_speeds="map",
                 seconds_per_step=1.0, target_speed=1.5, n_steps=50, n_targets=10,
                 n_observers=4, sensor_range=25.0)  # fmt: skip
    spec = ControllerSpec(controller, {} if controller == "kmeans" else {"predictor": predictor})
    runs = [simulate(s, spec, seed=2, backend=b).counts for b in ("compiled", "numba", "numpy")]
    assert all(np.array_equal(runs[0], r) for r in runs[1:])


def test_snapshot_carries_the_learned_speeds():
    s = Scenario(graph=_world_graph(), target_motion="trips", road_speeds="map",
                 seconds_per_step=1.0, target_speed=1.5, n_steps=120,
                 sensor_range=30.0)  # fmt: skip
    sim = Simulation(s, ControllerSpec("hchp", {"predictor": "learned"}), seed=4)
    sim.step(50)
    branch = sim.snapshot()
    first = sim.run()
    again = Simulation.restore(branch).run()
    assert np.array_equal(first.counts, again.counts)
    tr = sim._state.traffic
    assert tr.pace_n.sum() > 0 and tr.pace.shape == tr.pace_n.shape


def test_the_cli_runs_helsinki_on_its_speeds_and_refuses_in_one_line(capsys):
    from ctograph.cli import main

    args = ["run", "--config", "docs/helsinki.toml", "--motion", "trips", "--duration-s", "30",
            "--road-speeds", "map", "-a", "kmeans"]  # fmt: skip
    code = main(args)
    out, err = capsys.readouterr()
    assert code == 0 and "rho" in out and "at most: each road at min" in out
    for bad, field in (
        (["run", "--road-speeds", "fast"], "road_speeds='fast'"),
        (["run", "--motion", "trips", "--road-speeds", "map"], "needs seconds_per_step"),
        (["run", "--config", "docs/helsinki.toml", "--road-speeds", "map"], "target_motion"),
    ):
        code = main(bad)
        out, err = capsys.readouterr()
        assert code == 2 and out == "" and field in err
        assert err.startswith("ctograph: error:") and err.count("\n") == 1
