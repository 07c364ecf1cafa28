"""Trips, turn learning and the predictors (docs/traffic.md): kernels against their twins,
the motion invariants, and the predictors' semantics."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.sparse.csgraph import dijkstra

from ctograph import ControllerSpec, Scenario, Simulation, simulate
from ctograph._kernels.prediction import (
    LEARNED,
    ORACLE,
    UNIFORM,
    Limits,
    default_limits,
    empty_predicted,
    predict_states_nb,
    predict_turns_nb,
)
from ctograph._kernels.state import NO_GOAL, TRIPS, TargetState
from ctograph._kernels.traffic import advance_trips_nb, observe_nb
from ctograph.config import ConfigError
from ctograph.experiments.sweep import run_key
from ctograph.graph import delaunay
from ctograph.prediction import predict_turns_np
from ctograph.targets import place, positions_np
from ctograph.traffic import (
    _adjacency,
    advance_trips_np,
    build_traffic,
    observe_np,
    route_table,
    route_table_np,
)
from ctograph.world import World


def _graph(seed, n=30):
    return delaunay(n, 150.0, 150.0, np.random.default_rng(seed))


def _targets(graph, m, seed):
    return place(graph, m, np.random.default_rng(seed + 1))


# ---------------------------------------------------------------- routes


@pytest.mark.parametrize("seed", [0, 1])
def test_route_table_is_a_shortest_path_table(seed):
    g = _graph(seed)
    hop = route_table(g)
    assert np.array_equal(hop, route_table_np(g))
    dist = dijkstra(_adjacency(g), directed=False)
    v = g.n_vertices
    for d in range(v):
        for u in range(v):
            slot = hop[d, u]
            if u == d:
                assert slot == -1
                continue
            assert g.indptr[u] <= slot < g.indptr[u + 1]  # an edge leaving u
            w = g.indices[slot]
            assert dist[u, d] == pytest.approx(g.lengths[slot] + dist[w, d])


def test_fresh_shares_are_a_distribution_per_vertex():
    g = _graph(3)
    tr = build_traffic("trips", g, 4, learn=False)
    sums = np.add.reduceat(tr.fresh, g.indptr[:-1])
    assert np.allclose(sums, 1.0)
    assert (tr.fresh >= 0).all()


# ---------------------------------------------------------------- trips motion


def _trip_world(seed, m, speed):
    g = _graph(seed)
    t = _targets(g, m, seed)
    tr = build_traffic("trips", g, m, learn=False)
    return g, t, tr


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), speed=st.floats(0.05, 40.0), steps=st.integers(1, 30))
def test_trips_kernel_matches_its_twin_and_keeps_the_invariants(seed, speed, steps):
    g, t_nb, tr_nb = _trip_world(seed % 7, 12, speed)
    t_np, tr_np = t_nb.copy(), tr_nb.copy()
    key = np.uint64(seed)
    out = np.empty((12, 2))
    csr = g.csr
    for _ in range(steps):
        before = out.copy() if _ else positions_np(g, t_nb)
        advance_trips_nb(csr, t_nb, tr_nb, speed, key, out)
        advance_trips_np(g, t_np, tr_np, speed, int(key))
        for a, b in zip(t_nb, t_np, strict=True):
            assert np.array_equal(a, b)
        assert np.array_equal(tr_nb.goal, tr_np.goal)
        assert np.array_equal(out, positions_np(g, t_np))
        # on an edge of the graph, at an offset in [0, length), with the edge's length
        for j in range(12):
            row = slice(g.indptr[t_nb.prev[j]], g.indptr[t_nb.prev[j] + 1])
            mine = g.indices[row] == t_nb.next[j]
            assert mine.any()
            assert t_nb.length[j] in g.lengths[row][mine]
        assert ((t_nb.offset >= 0) & (t_nb.offset < t_nb.length)).all()
        # within the field; no faster than RV (straight-line distance <= distance on the graph)
        assert ((out >= 0) & (out <= 150.0)).all()
        moved = np.hypot(*(out - before).T)
        assert (moved <= speed * (1 + 1e-12) + 1e-9).all()


def _route_length(g, hop, start, goal):
    total, v, visited = 0.0, start, 0
    while v != goal:
        slot = hop[goal, v]
        total += g.lengths[slot]
        v = g.indices[slot]
        visited += 1
        assert visited < g.n_vertices  # no cycles
    return total


def test_every_route_is_a_shortest_path():
    g = _graph(5)
    hop = route_table(g)
    dist = dijkstra(_adjacency(g), directed=False)
    for start in range(g.n_vertices):
        for goal in range(g.n_vertices):
            assert _route_length(g, hop, start, goal) == pytest.approx(dist[start, goal])


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_targets_follow_their_routes_and_draw_on_arrival(seed):
    g, t, tr = _trip_world(seed, 16, 0.0)
    speed = 0.5 * float(g.lengths.min())  # at most one vertex a step
    out = np.empty((16, 2))
    turns = draws = 0
    for _ in range(400):
        old = t.copy()
        old_goal = tr.goal.copy()
        advance_trips_nb(g.csr, t, tr, speed, np.uint64(seed), out)
        for j in np.flatnonzero(t.prev != old.prev):
            v = t.prev[j]
            assert v == old.next[j]
            drew = t.decisions[j] == old.decisions[j] + 1
            # a draw exactly when there was no destination or it was reached
            assert drew == (old_goal[j] == NO_GOAL or old_goal[j] == v)
            assert tr.goal[j] != v
            assert t.next[j] == g.indices[tr.hop[tr.goal[j], v]]
            turns += 1
            draws += drew
    assert turns > 100 and draws > 16


@pytest.mark.parametrize("motion", ["random-walk", "trips"])
@pytest.mark.parametrize("controller", ["kmeans", "hchp", "greedy-predictive"])
def test_every_backend_gives_the_same_run(motion, controller):
    s = Scenario(n_steps=40, n_targets=10, n_observers=4, target_motion=motion)
    spec = ControllerSpec(controller, {} if controller == "kmeans" else {"predictor": "learned"})
    runs = [simulate(s, spec, seed=2, backend=b).counts for b in ("compiled", "numba", "numpy")]
    assert all(np.array_equal(runs[0], r) for r in runs[1:])


def test_snapshot_carries_the_trips_and_the_counts():
    s = Scenario(n_steps=80, target_motion="trips")
    sim = Simulation(s, ControllerSpec("hchp", {"predictor": "learned"}), seed=4)
    sim.step(30)
    branch = sim.snapshot()
    first = sim.run()
    again = Simulation.restore(branch).run()
    assert np.array_equal(first.counts, again.counts)
    assert sim._state.traffic.counts.sum() > 0  # turns were seen


def test_random_walk_default_is_the_same_run_with_or_without_the_field():
    a = simulate(Scenario(n_steps=50), "hchp", seed=1)
    b = simulate(Scenario(n_steps=50, target_motion="random-walk"), "hchp", seed=1)
    assert np.array_equal(a.counts, b.counts)
    assert "target_motion" not in Scenario().to_dict()
    assert Scenario(target_motion="trips").to_dict()["target_motion"] == "trips"


def test_run_keys_of_the_uniform_predictor_stay_what_they_were():
    s = Scenario()
    spec = ControllerSpec("hchp")
    assert spec.params["predictor"] == "uniform"
    key = run_key(s, spec, 3)
    assert key != run_key(s, ControllerSpec("hchp", {"predictor": "learned"}), 3)
    params = {k: v for k, v in spec.params.items() if k != "predictor"}
    legacy = object.__new__(ControllerSpec)
    object.__setattr__(legacy, "name", "hchp")
    object.__setattr__(legacy, "params", params)
    assert run_key(s, legacy, 3) == key


def test_bad_motion_is_one_clear_error():
    with pytest.raises(ConfigError, match="target_motion='teleport'.*random-walk.*trips"):
        Scenario(target_motion="teleport")
    with pytest.raises(ConfigError, match="predictor"):
        ControllerSpec("hchp", {"predictor": "psychic"})


# ---------------------------------------------------------------- learning


@settings(max_examples=10, deadline=None)
@given(seed=st.integers(0, 1000), motion=st.sampled_from(["random-walk", "trips"]))
def test_observing_matches_its_twin_and_counts_only_real_turns(seed, motion):
    s = Scenario(n_steps=200, n_observers=6, n_targets=16, sensor_range=30.0,
                 target_motion=motion)  # fmt: skip
    w = World.build(s, seed)
    g = w.graph
    routes = w.routes if motion == "trips" else None
    tr = build_traffic(motion, g, s.n_targets, learn=True, routes=routes)
    tr_np = tr.copy()
    t = w.targets.copy()
    observers = np.array(w.observers)
    key = w.streams.branches_key
    from ctograph.targets import advance_np

    for step in range(1, 201):
        if motion == "trips":
            advance_trips_np(g, t, tr, s.target_speed, key)
        else:
            advance_np(g, t, s.target_speed, True, key)
        xy = positions_np(g, t)
        observe_nb(g.csr, t, observers, xy, s.sensor_range, step, tr, s.target_speed)
        observe_np(g, t, observers, xy, s.sensor_range, step, tr_np, s.target_speed)
    assert np.array_equal(tr.counts, tr_np.counts)
    assert np.array_equal(tr.seen_step, tr_np.seen_step)
    # every count sits at a (vertex, arriving, leaving) triple of real neighbours
    deg = np.diff(g.indptr)
    assert tr.counts.shape[0] == int((deg * deg).sum())


def test_learned_counts_a_turn_seen_on_both_sides():
    # path 0 - 1 - 2: a target on 0 -> 1 seen before and after passing vertex 1
    from ctograph.graph import from_edges

    g = from_edges([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]], [[0, 1], [1, 2]])
    tr = build_traffic("random-walk", g, 1, learn=True)
    t = TargetState(np.array([0]), np.array([1]), np.array([0.9]), np.array([1.0]),
                    np.array([0]))  # fmt: skip
    obs = np.array([[1.0, 0.0]])
    observe_nb(g.csr, t, obs, positions_np(g, t), 5.0, 1, tr, 1.0)
    assert tr.counts.sum() == 0
    t = TargetState(np.array([1]), np.array([2]), np.array([0.1]), np.array([1.0]),
                    np.array([1]))  # fmt: skip
    observe_nb(g.csr, t, obs, positions_np(g, t), 5.0, 2, tr, 1.0)
    # vertex 1's row: neighbours (0, 2); arrived from 0 (rank 0), left to 2 (rank 1)
    assert tr.counts[tr.pair_ptr[1] + 0 * 2 + 1] == 1.0 and tr.counts.sum() == 1.0
    # not seen at the step before: nothing counted
    t2 = TargetState(np.array([2]), np.array([1]), np.array([0.1]), np.array([1.0]),
                     np.array([2]))  # fmt: skip
    observe_nb(g.csr, t2, np.array([[100.0, 0.0]]), positions_np(g, t2), 5.0, 3, tr, 1.0)
    observe_nb(g.csr, t2, obs, positions_np(g, t2), 5.0, 5, tr, 1.0)
    assert tr.counts.sum() == 1.0


# ---------------------------------------------------------------- predictors


def _predict(kind, tr, g, t, distance, u_turns, backend, max_paths=16, limits=None):
    out = empty_predicted(t.n_targets, max_paths)
    limits = default_limits(max_paths) if limits is None else limits
    f = predict_turns_nb if backend == "numba" else predict_turns_np
    f(g.csr, t, distance, u_turns, limits, out, kind, tr, 0)
    return out


def _learned_world(seed):
    """A graph, 6 targets, and a trips traffic record with random turn counts and goals."""
    g = _graph(seed % 5)
    t = _targets(g, 6, seed)
    rng = np.random.default_rng(seed)
    learned = build_traffic("trips", g, 6, learn=True)
    learned.counts[:] = rng.integers(0, 5, learned.counts.shape[0])
    learned.goal[:] = rng.integers(-1, g.n_vertices, 6)
    return g, t, learned


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 1000), distance=st.floats(0.0, 80.0), u_turns=st.booleans(),
       max_paths=st.integers(1, 24))  # fmt: skip
def test_learned_and_oracle_predictions_match_their_twin(seed, distance, u_turns, max_paths):
    g, t, learned = _learned_world(seed)
    for kind in (LEARNED, ORACLE):
        a = _predict(kind, learned, g, t, distance, u_turns, "numba", max_paths)
        b = _predict(kind, learned, g, t, distance, u_turns, "numpy", max_paths)
        for x, y in zip(a, b, strict=True):
            assert np.array_equal(x, y, equal_nan=True)
        sums = a.prob.reshape(6, max_paths).sum(axis=1)
        assert np.allclose(sums, 1.0)


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 1000), distance=st.floats(0.0, 80.0), u_turns=st.booleans(),
       max_paths=st.integers(1, 12), frontier=st.integers(1, 24),
       budget=st.integers(0, 40))  # fmt: skip
def test_learned_and_oracle_predictions_match_their_twin_when_the_frontier_fills(
    seed, distance, u_turns, max_paths, frontier, budget
):
    """Small frontiers and budgets: paths discarded from a full sorted run, each child of
    its own probability, then walked past the budget along the most likely turns."""
    g, t, learned = _learned_world(seed)
    limits = Limits(max_paths, frontier, budget)
    for kind in (LEARNED, ORACLE):
        a = _predict(kind, learned, g, t, distance, u_turns, "numba", max_paths, limits)
        b = _predict(kind, learned, g, t, distance, u_turns, "numpy", max_paths, limits)
        for x, y in zip(a, b, strict=True):
            assert np.array_equal(x, y, equal_nan=True)


def test_uniform_through_the_turn_table_is_todays_prediction():
    g = _graph(2)
    t = _targets(g, 8, 2)
    tr = build_traffic("trips", g, 8, learn=True)
    a = _predict(UNIFORM, tr, g, t, 30.0, False, "numba")
    b = empty_predicted(8, 16)
    predict_states_nb(g.csr, t, 30.0, False, default_limits(16), b)
    for x, y in zip(a, b, strict=True):
        assert np.array_equal(x, y, equal_nan=True)


def test_learned_with_no_counts_is_uniform_in_value():
    g = _graph(4)
    t = _targets(g, 8, 4)
    tr = build_traffic("random-walk", g, 8, learn=True)
    a = _predict(LEARNED, tr, g, t, 30.0, True, "numba")
    b = _predict(UNIFORM, tr, g, t, 30.0, True, "numba")
    assert np.allclose(a.prob, b.prob) and np.array_equal(a.xy, b.xy, equal_nan=True)


def test_learned_follows_the_turns_seen():
    from ctograph.graph import from_edges

    # star: centre 1, leaves 0, 2, 3; always seen turning 0 -> 1 -> 3
    g = from_edges([[0, 0], [1, 0], [2, 0], [1, 1]], [[0, 1], [1, 2], [1, 3]])
    tr = build_traffic("random-walk", g, 1, learn=True)
    tr.counts[tr.pair_ptr[1] + 0 * 3 + 2] = 98.0  # row of 1: (0, 2, 3); from 0, to 3
    t = TargetState(np.array([0]), np.array([1]), np.array([0.5]), np.array([1.0]),
                    np.array([0]))  # fmt: skip
    p = _predict(LEARNED, tr, g, t, 1.0, False, "numba")
    # u-turns not allowed: choices 2 and 3 with (0 + 1) and (98 + 1) of 100
    assert p.count[0] == 2
    assert p.next[0] == 3 and p.prob[0] == pytest.approx(0.99)
    assert p.next[1] == 2 and p.prob[1] == pytest.approx(0.01)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_oracle_on_a_trip_is_the_future_itself(seed):
    g, t, tr = _trip_world(seed, 10, 1.0)
    out = np.empty((10, 2))
    advance_trips_nb(g.csr, t, tr, 60.0, np.uint64(seed), out)  # most targets now on a trip
    draws = t.decisions.copy()
    future_t, future_tr = t.copy(), tr.copy()
    distance = 20.0
    advance_trips_nb(g.csr, future_t, future_tr, distance, np.uint64(seed), out)
    p = _predict(ORACLE, tr, g, t, distance, True, "numba")
    checked = 0
    for j in range(10):
        if tr.goal[j] == NO_GOAL or future_t.decisions[j] != draws[j]:
            continue  # a new destination is drawn within the distance: not known
        assert p.count[j] == 1 and p.prob[j * 16] == 1.0
        assert np.array_equal(p.xy[j * 16], out[j])
        checked += 1
    assert checked >= 5


def test_helsinki_trips_run_on_the_map():
    s = Scenario(graph="helsinki", target_motion="trips", u_turns=False, n_steps=30,
                 sensor_range=60.0, target_speed=11.0, observer_speed=15.0)  # fmt: skip
    sim = Simulation(s, "kmeans", seed=0)
    sim.run()
    tr = sim._state.traffic
    assert tr.motion == TRIPS and tr.hop.shape == (1381, 1381)
    assert (tr.goal >= 0).any()


def test_batched_worlds_refuse_trips_in_one_line():
    from ctograph.envs.worlds import WorldBatch

    with pytest.raises(ConfigError, match="target_motion='trips': the batched worlds"):
        WorldBatch(Scenario(target_motion="trips"), 2)


@pytest.mark.parametrize("predictor", ["learned", "oracle"])
def test_a_controller_planning_from_a_view_sees_the_traffic(predictor):
    spec = ControllerSpec("hchp", {"predictor": predictor})
    sim = Simulation(Scenario(n_steps=100, target_motion="trips"), spec, seed=6)
    sim.step(40)
    view = sim.state
    assert view.traffic is not None
    from_view = spec.make().plan(view)
    assert np.array_equal(from_view, sim._plan())
