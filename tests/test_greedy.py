"""``greedy-predictive``: kernel against its NumPy twin, degenerate inputs, and small behaviours."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import ctograph
from ctograph import targets
from ctograph._kernels import greedy as kernels
from ctograph._kernels.state import State, new_work, no_traffic
from ctograph.config import ConfigError, Scenario
from ctograph.controllers import StateView, available, greedy, make
from ctograph.controllers.compiled import rules_of
from ctograph.controllers.greedy import GreedyPredictive, schedule
from ctograph.graph import from_edges
from ctograph.simulation import BACKENDS
from ctograph.world import World

NAME = "greedy-predictive"

#: Parameter sets that switch the parts of the planner on and off.
VARIANTS = [
    {},
    {"track": False},
    {"pairs": False},
    {"travel": False, "local_sweeps": 0},
    {"idle": "stay", "commit": 0.0, "swap_sweeps": 0},
    {"idle": "keep", "commit": 3.0},
    {"max_paths": 1, "n_samples": 1, "horizon": 1},
    {"discount": 0.9, "horizon_scale": 1.0, "n_samples": 10},
    {"max_moves": 0, "local_sweeps": 4},
    {"track": False, "pairs": False, "max_moves": 1},
]

#: Former parameters, now constants of ``_kernels.greedy`` (docs/planner.md, "Fixed settings").
FIXED = {
    "tail_weight": ("TAIL_WEIGHT", 1.0),
    "spacing": ("SPACING", "uniform"),
    "anchor": ("ANCHOR", "centroid"),
    "max_partners": ("MAX_PARTNERS", 0),
    "n_top": ("N_TOP", 1),
    "candidate_times": ("CANDIDATE_TIMES", 1),
    "reach": ("REACH", 0.0),
    "keep_radius": ("KEEP_RADIUS", 0.5),
    "lookahead": ("LOOKAHEAD", 0),
    "aim": ("AIM", 1.0),
    "stay": ("STAY_MOVE", True),
    "static": ("STATIC", True),
}


def _state(prev, nxt, offset, graph):
    prev = np.asarray(prev, np.int64)
    nxt = np.asarray(nxt, np.int64)
    length = np.array([graph.lengths[_slot(graph, u, v)] for u, v in zip(prev, nxt, strict=True)])
    offset = np.asarray(offset, np.float64)
    return targets.TargetState(prev, nxt, offset, length, np.zeros(prev.shape[0], np.int64))


def _slot(graph, u, v):
    row = graph.indices[graph.indptr[u] : graph.indptr[u + 1]]
    return graph.indptr[u] + int(np.flatnonzero(row == v)[0])


def plan_both(graph, state, observers, destinations, scenario, **params):
    """Destinations from the kernel and from the NumPy twin."""
    ctrl = GreedyPredictive(**params)
    p = ctrl.params_record(scenario)
    observers = np.ascontiguousarray(observers, dtype=np.float64)
    destinations = np.ascontiguousarray(destinations, dtype=np.float64)
    sim_state = State(
        observers, destinations, state, targets.positions(graph, state), np.zeros(2, np.int64)
    )
    work = new_work(*ctrl.workspace(scenario))
    rules = rules_of(scenario)
    outs = []
    for fn in (GreedyPredictive.kernel, GreedyPredictive.twin):
        out = np.full((observers.shape[0], 2), np.nan)
        fn(p, work, 0, np.uint64(0), sim_state, graph.csr, rules, out)
        outs.append(out)
    return outs


def _inside(out, width, height):
    return (
        np.isfinite(out).all()
        and (out[:, 0] >= 0).all()
        and (out[:, 0] <= width).all()
        and (out[:, 1] >= 0).all()
        and (out[:, 1] <= height).all()
    )


# ----------------------------------------------------------------------------- interface
def test_registered_with_documented_parameters():
    assert NAME in available()
    ctrl = make(NAME)
    assert set(ctrl.params) == set(GreedyPredictive.PARAMS)
    for name, param in GreedyPredictive.PARAMS.items():
        assert param.doc, name
        assert f"{name} :" in GreedyPredictive.__doc__, name
    with pytest.raises(ConfigError, match="local_sweeps"):
        make(NAME, local_sweeps=-1)
    with pytest.raises(ConfigError, match="idle"):
        make(NAME, idle="wander")


@pytest.mark.parametrize("name", sorted(FIXED))
def test_fixed_settings_are_constants_not_parameters(name):
    constant, value = FIXED[name]
    assert getattr(kernels, constant) == value
    assert constant in GreedyPredictive.__doc__
    with pytest.raises(ConfigError, match=name):
        make(NAME, **{name: value})


def test_horizon_and_parameter_vector():
    ctrl = make(NAME)
    base = Scenario()
    scale = ctrl.params["horizon_scale"]
    assert ctrl.horizon(base) == math.ceil(scale * 15.0)
    assert make(NAME, horizon_scale=1.0).horizon(base.replace(update_rate=0.05)) == 20  # P
    assert make(NAME, horizon=7).horizon(base) == 7
    v = ctrl.params_record(base)
    steps, weights = v.steps, v.weights
    assert steps.shape == weights.shape and v.window_blocks.shape[0] >= 1
    assert np.all(np.diff(steps) > 0) and steps[0] >= 1 and steps[-1] <= ctrl.horizon(base)
    assert np.all(weights >= 0)


def test_schedule_of_the_base_configuration():
    # docs/model.md §6.9: H = 30, P = 4, 6 samples, discount 0.95
    steps, weights, windows = schedule(30, 6, 4, 0.95)
    assert steps.tolist() == [3, 8, 13, 18, 23, 28]
    assert weights.tolist() == [290, 224, 173, 134, 104, 80]
    assert windows.tolist() == [0, 1, 2, 3, 3, 4, 5]


@pytest.mark.parametrize(("horizon", "n_samples", "period"), [(24, 6, 4), (5, 8, 1), (40, 7, 20)])
def test_schedule_blocks_cover_the_horizon(horizon, n_samples, period):
    steps, weights, windows = schedule(horizon, n_samples, period)
    n = min(n_samples, horizon)
    assert steps.shape == weights.shape == (n,)
    # undiscounted: the weights add up to one unit per step of the horizon
    assert weights.sum() == kernels.WEIGHT_QUANT * horizon
    assert np.all(np.diff(steps) > 0) and 1 <= steps[0] and steps[-1] <= horizon
    assert windows.shape == (-(-int(steps[-1]) // period),)
    assert np.all((0 <= windows) & (windows < n))


def test_schedule_discount():
    _, w, _ = schedule(8, 8, 4, discount=0.5)
    q = kernels.WEIGHT_QUANT
    assert w.tolist() == [q, q // 2, q // 4, q // 8, q // 16, q // 32, q // 64, 0]  # 0.5: to even


# ------------------------------------------------------------------------ kernel vs twin
@pytest.mark.parametrize("params", VARIANTS)
def test_kernel_matches_twin_on_random_states(params):
    scenario = Scenario(n_observers=5, n_targets=7, n_vertices=14, update_rate=0.5)
    for seed in (0, 1):
        world = World.build(scenario, seed)
        g = world.graph
        state = world.targets.copy()
        rng = np.random.default_rng(seed)
        for _ in range(int(rng.integers(0, 60))):
            targets.advance(g, state, scenario.target_speed, True, world.streams.branches_key)
        observers = rng.uniform(0, 150, (5, 2))
        destinations = np.where(rng.random((5, 1)) < 0.5, observers, rng.uniform(0, 150, (5, 2)))
        a, b = plan_both(g, state, observers, destinations, scenario, **params)
        assert np.array_equal(a, b)
        assert _inside(a, 150.0, 150.0)


@pytest.mark.parametrize(
    "pair",
    [
        ("collect_points_nb", "collect_points_np"),
        ("head_nb", "head_np"),
        ("fixed_points_nb", "fixed_points_np"),
        ("anchors_nb", "anchors_np"),
        ("plan_points_nb", "plan_points_np"),
        ("plan_greedy_nb", "plan_greedy_np"),
    ],
)
def test_twins_have_their_kernels_signatures(pair):
    kernel = getattr(kernels, pair[0]).py_func.__code__
    twin = getattr(greedy, pair[1]).__code__
    n = kernel.co_argcount
    assert twin.co_argcount == n and twin.co_varnames[:n] == kernel.co_varnames[:n]


def _points_of_a_world(seed, scenario=None, **params):
    scenario = scenario or Scenario(n_observers=5, n_targets=7, n_vertices=14, update_rate=0.5)
    world = World.build(scenario, seed)
    p = GreedyPredictive(**params).params_record(scenario)
    m = scenario.n_targets
    cap = p.steps.shape[0] * m * p.max_paths
    outs = []
    for collect in (kernels.collect_points_nb, greedy.collect_points_np):
        pts = kernels.Points(np.full(cap, 7.0), np.full(cap, 7.0),
                             *(np.full(cap, 7, np.int64) for _ in range(4)))  # fmt: skip
        ax, ay = np.full(p.steps.shape[0] * m, 7.0), np.full(p.steps.shape[0] * m, 7.0)
        n = collect(
            p, world.targets, world.graph.csr, rules_of(scenario), pts, ax, ay, no_traffic()
        )
        outs.append((n, pts, ax, ay))
    return scenario, p, outs


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_collected_points_and_fixed_goals_match_the_twin(seed):
    scenario, p, ((n, pts, ax, ay), (n2, pts2, ax2, ay2)) = _points_of_a_world(seed)
    assert n == n2 > 0
    for a, b in zip(pts, pts2, strict=True):
        assert np.array_equal(a, b)
    assert np.array_equal(ax, ax2) and np.array_equal(ay, ay2)
    head = kernels.head_nb(pts, n)
    r2 = scenario.sensor_range**2
    m, n_blocks = scenario.n_targets, p.steps.shape[0]
    fixed = [fn(head, n_blocks, m, True, r2)
             for fn in (kernels.fixed_points_nb, greedy.fixed_points_np)]  # fmt: skip
    assert fixed[0][0].shape[0] > 0
    assert np.array_equal(fixed[0][0], fixed[1][0]) and np.array_equal(fixed[0][1], fixed[1][1])
    anchors = [fn(ax, ay, m, p.window_blocks[0], True, r2)
               for fn in (kernels.anchors_nb, greedy.anchors_np)]  # fmt: skip
    assert anchors[0][0].shape[0] >= m
    assert np.array_equal(anchors[0][0], anchors[1][0])
    assert np.array_equal(anchors[0][1], anchors[1][1])


#: Dense enough that a target passes several vertices in the horizon: the budget binds.
DENSE = Scenario(n_observers=5, n_targets=7, n_vertices=1500, update_rate=0.5)


@pytest.mark.parametrize("budget", [0, 3, 40, -1])
def test_expansion_budget_matches_the_twin_and_binds_on_a_dense_graph(budget):
    _, p, ((n, pts, ax, ay), (n2, pts2, ax2, ay2)) = _points_of_a_world(
        1, DENSE, max_expansions=budget
    )
    assert p.max_expansions == budget and n == n2 > 0
    for a, b in zip(pts, pts2, strict=True):
        assert np.array_equal(a[:n], b[:n])
    assert np.array_equal(ax, ax2) and np.array_equal(ay, ay2)
    _, _, ((n_default, pts_default, _, _), _) = _points_of_a_world(1, DENSE)
    same = n == n_default and all(
        np.array_equal(a[:n], b[:n]) for a, b in zip(pts, pts_default, strict=True)
    )
    assert same == (budget == -1)  # a budget below the default's 512 changes the prediction


def test_the_default_expansion_budget_is_the_documented_one():
    runs = [ctograph.simulate(DENSE.replace(n_steps=40), make(NAME, **params), seed=2)
            for params in ({}, {"max_expansions": 512})]  # fmt: skip
    assert np.array_equal(runs[0].counts, runs[1].counts)
    with pytest.raises(ConfigError, match="max_expansions"):
        make(NAME, max_expansions=-2)


# ------------------------------------------------------------- close pairs on a grid
def _close_pairs_brute(x, y, present, reach2):
    pairs = [(a, b) for a in range(len(x)) for b in range(a + 1, len(x))
             if present[a] and present[b]
             and (x[b] - x[a]) ** 2 + (y[b] - y[a]) ** 2 <= reach2]  # fmt: skip
    return pairs


@settings(max_examples=60, deadline=None)
@given(
    st.integers(0, 200),
    st.floats(0.0, 40.0),
    st.sampled_from([1.0, 50.0, 1e4]),
    st.integers(0, 2**32 - 1),
)
def test_close_pairs_are_every_close_pair_in_order(n, reach, extent, seed):
    rng = np.random.default_rng(seed)
    x = rng.uniform(0, extent, n).round(1)  # rounded: ties and exact reach distances occur
    y = rng.uniform(0, extent, n).round(1)
    if n > 3:
        x[1], y[1] = x[0], y[0]
        x[2], y[2] = x[0] + reach, y[0]
    present = rng.random(n) < 0.8
    a, b = kernels.close_pairs_nb(x, y, present, reach * reach)
    assert list(zip(a.tolist(), b.tolist(), strict=True)) == _close_pairs_brute(
        x.tolist(), y.tolist(), present, reach * reach
    )


def test_close_pairs_of_many_items_agree_with_brute_force_on_a_subset():
    """20,000 items: the pairs among the first 300 are those brute force finds."""
    m = 20_000
    rng = np.random.default_rng(3)
    x = rng.uniform(0, 150, m)
    y = rng.uniform(0, 150, m)
    a, b = kernels.close_pairs_nb(x, y, np.ones(m, bool), 0.05**2)
    keep = (a < 300) & (b < 300)
    brute = _close_pairs_brute(x[:300].tolist(), y[:300].tolist(), [True] * 300, 0.05**2)
    assert list(zip(a[keep].tolist(), b[keep].tolist(), strict=True)) == brute
    assert a.shape[0] < 10 * m


# ------------------------------------------------------------------ seeking, exactly
@settings(max_examples=60, deadline=None)
@given(
    st.integers(0, 400),
    st.integers(0, 300),
    st.integers(1, 8),
    st.sampled_from([1.0, 10.0, 30.0]),
    st.integers(0, 2**32 - 1),
    st.sampled_from([0.0, 20.0]),
)
def test_lazy_seek_matches_the_dense_twin(n_points, n_cand, n_obs, sensor_range, seed, out):
    """``seek_nb`` (bounds in a heap, uncovered points only, on a finer grid) sends every idle
    observer where the twin's full recount of every candidate does, ties to the lower index
    included; also with points and candidates up to ``out`` outside the 150 x 150 field
    (clipped into the border cells)."""
    rng = np.random.default_rng(seed)
    n_blocks = 3
    pb = np.sort(rng.integers(0, n_blocks, n_points))
    pts = kernels.Points(rng.uniform(-out, 150 + out, n_points).round(0),
                         rng.uniform(-out, 150 + out, n_points).round(0),
                         rng.choice([0, 1, 2, 64], n_points).astype(np.int64), pb,
                         np.zeros(n_points, np.int64), np.zeros(n_points, np.int64))  # fmt: skip
    cand = rng.uniform(-out, 150 + out, (n_cand, 2)).round(0)
    if n_cand > 4 and n_points > 0:
        cand[1] = cand[0]  # equal candidates: the lower index wins
        cand[2] = pts.px[0], pts.py[0]
    goals = kernels.Goals(np.zeros(0), np.zeros(0), 0, np.zeros(0, np.int64),
                          np.zeros(0, np.int64), cand[:, 0].copy(), cand[:, 1].copy())  # fmt: skip
    observers = rng.uniform(0, 150, (n_obs, 2)).round(0)
    idle = rng.random(n_obs) < 0.7
    count = rng.choice([0, 0, 1, 2], n_points).astype(np.int64)
    dest = rng.uniform(0, 150, (n_obs, 2))
    r2 = sensor_range * sensor_range
    grid = kernels.grid_nb(pts, n_blocks, 150.0, 150.0, sensor_range)
    out_nb, count_nb = dest.copy(), count.copy()
    kernels.seek_nb(observers, idle, goals, n_blocks, 30.0, pts, count_nb, r2, grid, out_nb)
    out_np, count_np = dest.copy(), count.copy()
    greedy.seek_np(observers, idle, cand, 30.0, pts, count_np, r2, out_np)
    assert np.array_equal(out_nb, out_np)
    weighted = pts.pw > 0  # points of no weight count for no seeker either way
    assert np.array_equal(count_nb[weighted], count_np[weighted])


def _seek_world(points, candidates, weights=None):
    px, py = (np.array(v, dtype=np.float64) for v in zip(*points, strict=True))
    n = px.shape[0]
    pw = np.full(n, 64, np.int64) if weights is None else np.array(weights, np.int64)
    zeros = np.zeros(n, np.int64)
    pts = kernels.Points(px, py, pw, zeros, zeros, zeros)
    cand = np.array(candidates, dtype=np.float64)
    goals = kernels.Goals(np.zeros(0), np.zeros(0), 0, np.zeros(0, np.int64),
                          np.zeros(0, np.int64), cand[:, 0].copy(), cand[:, 1].copy())  # fmt: skip
    return pts, goals, kernels.grid_nb(pts, 1, 150.0, 150.0, 10.0)


def test_seek_ties_to_the_lower_index_behind_a_loose_bound():
    """Candidate 1's cells hold a point beyond SR, so its bound ranks first, but its exact
    score only equals candidate 0's, whose bound is exact: candidate 0 (the lower index)
    must still be computed and win. Fails if the candidates whose bound merely equals the
    first exact score are left out of the heap."""
    # SR 10, cells of 2.5: the point at x = 110.5 lies in a cell the lookup at x = 100 scans
    pts, goals, grid = _seek_world([(50, 50), (100, 50), (110.5, 50)], [(50, 50), (100, 50)])
    observers = np.array([[75.0, 50.0]])  # as far from both
    dest = np.full((1, 2), -1.0)
    count = np.zeros(3, np.int64)
    kernels.seek_nb(observers, np.ones(1, np.bool_), goals, 1, 30.0, pts, count, 100.0, grid, dest)
    assert dest.tolist() == [[50.0, 50.0]]
    assert count.tolist() == [1, 0, 0]


def test_seekers_after_the_first_see_what_it_covered():
    """Three seekers: the first takes the cluster of two points, the second the single
    point beside it, whose candidate's cells also hold one of the cluster's points (beyond
    SR): its bound is renewed from the cells' new weight once the cluster is covered, and
    must stay an upper bound of its value (fails if a cell loses more than the covered
    weight); the third finds nothing left and keeps its destination."""
    pts, goals, grid = _seek_world([(40, 40), (41, 40), (52, 40)], [(40.5, 40.0), (52.0, 40.0)])
    observers = np.full((3, 2), 75.0)
    dest = np.full((3, 2), -1.0)
    count = np.zeros(3, np.int64)
    kernels.seek_nb(observers, np.ones(3, np.bool_), goals, 1, 30.0, pts, count, 100.0, grid, dest)
    assert dest.tolist() == [[40.5, 40.0], [52.0, 40.0], [-1.0, -1.0]]
    assert count.tolist() == [1, 1, 1]


# ------------------------------------------------------------------ cover lists, exactly
@settings(max_examples=80, deadline=None)
@given(
    st.integers(0, 300),
    st.integers(1, 6),
    st.sampled_from([1.0, 10.0, 15.0, 40.0]),
    st.integers(0, 2**32 - 1),
    st.sampled_from([0.0, 20.0]),
)
def test_cover_lists_hold_exactly_the_points_within_range(n_points, n_obs, sensor_range, seed, out):
    """``covers_nb``'s grid lookups find, for the stay and keep moves, exactly the points of
    each block within SR of where the observer is, each once, block after block; also for
    observers on cell boundaries (multiples of the cell side: the lookup then spans four
    rows of cells, the general loop) and with points up to ``out`` outside the field."""
    rng = np.random.default_rng(seed)
    scenario = Scenario(sensor_range=sensor_range)
    p = GreedyPredictive().params_record(scenario)
    n_blocks = p.steps.shape[0]
    cell = kernels.grid_shape_nb(150.0, 150.0, sensor_range)[0]
    observers = rng.uniform(0, 150, (n_obs, 2))
    on_boundary = rng.random(n_obs) < 0.5
    cells = rng.integers(1, max(2, int(150 / cell)), (n_obs, 2))
    observers[on_boundary] = cells[on_boundary] * cell
    # points exactly SR above and below each observer: in the outer rows of a four-row lookup
    edge = np.concatenate([observers + [0.0, sensor_range], observers - [0.0, sensor_range]])
    xy = np.concatenate([rng.uniform(-out, 150 + out, (n_points, 2)), edge])
    n_points = xy.shape[0]
    pb = rng.integers(0, n_blocks, n_points)
    by_block = np.argsort(pb, kind="stable")
    xy, pb = xy[by_block], pb[by_block]
    pts = kernels.Points(xy[:, 0].copy(), xy[:, 1].copy(), np.ones(n_points, np.int64), pb,
                         np.zeros(n_points, np.int64), np.zeros(n_points, np.int64))  # fmt: skip
    grid = kernels.grid_nb(pts, n_blocks, 150.0, 150.0, sensor_range)
    destinations = observers.copy()  # keep = stay: both moves sit still
    none = np.zeros(0, np.int64)
    goals = kernels.Goals(np.zeros(0), np.zeros(0), 0, none, none, np.zeros(0), np.zeros(0))
    mstart, mpts, _, ostart, considered = kernels.covers_nb(
        observers, destinations, goals, p, pts, grid, sensor_range
    )
    assert ostart.tolist() == list(range(0, 2 * n_obs + 1, 2))
    r2 = sensor_range * sensor_range
    for i, move in enumerate(considered):
        k = move // 2
        d2 = (pts.px - observers[k, 0]) ** 2 + (pts.py - observers[k, 1]) ** 2
        found = mpts[mstart[i] : mstart[i + 1]]
        assert np.all(np.diff(pb[found]) >= 0)  # block after block
        assert sorted(found.tolist()) == np.flatnonzero(d2 <= r2).tolist()


# ------------------------------------------------------------------ the greedy pass, exactly
@settings(max_examples=120, deadline=None)
@given(
    st.integers(1, 10),
    st.integers(1, 8),
    st.integers(0, 120),
    st.sampled_from([0.1, 0.4, 0.9]),
    st.integers(0, 2**32 - 1),
)
def test_lazy_and_eager_greedy_choose_as_the_dense_twin(n_obs, width, n_points, density, seed):
    """``greedy_lazy_nb`` (stale values in a heap) and ``greedy_eager_nb`` (every gain kept up
    to date) choose the moves of the twin's full recount each round, ties to the lower
    (observer, move) included; ``greedy_nb`` uses one or the other by size."""
    rng = np.random.default_rng(seed)
    ostart = [0]
    considered = []
    for k in range(n_obs):
        cols = np.flatnonzero(rng.random(width) < 0.7)
        considered.extend(k * width + cols)
        ostart.append(len(considered))
    considered = np.array(considered, dtype=np.int64)
    ostart = np.array(ostart, dtype=np.int64)
    cover = rng.random((considered.shape[0], n_points)) < density
    if considered.shape[0] > 1:
        cover[1] = cover[0]  # equal moves: the lower position wins
    mstart = np.concatenate([[0], np.cumsum(cover.sum(axis=1))]).astype(np.int64)
    mpts = np.flatnonzero(cover.ravel()) % max(n_points, 1)
    pw = rng.choice([0, 1, 2, 64], n_points).astype(np.int64)
    bonus = rng.choice([0, 0, 64], considered.shape[0]).astype(np.int64)
    dense = np.zeros((n_obs * width, n_points), bool)
    dense[considered] = cover
    valid = np.zeros(n_obs * width, bool)
    valid[considered] = True
    dense_bonus = np.zeros(n_obs * width, np.int64)
    dense_bonus[considered] = bonus
    expected = greedy.greedy_np(dense, valid, dense_bonus, pw, n_obs, width)
    for kernel in (kernels.greedy_lazy_nb, kernels.greedy_eager_nb, kernels.greedy_nb):
        chosen = np.full(n_obs, 7, dtype=np.int64)
        if kernel is kernels.greedy_lazy_nb:
            kernel(mstart, mpts.astype(np.int64), bonus, pw, width, considered, chosen)
        else:
            kernel(mstart, mpts.astype(np.int64), bonus, pw, width, ostart, considered, chosen)
        assert chosen.tolist() == expected.tolist(), kernel


def test_kernel_matches_twin_with_many_goals():
    """Hundreds of goals: the nearest moves are found on a grid, the lists are compact."""
    scenario = Scenario(n_observers=6, n_targets=80, n_vertices=60, update_rate=0.5)
    for seed in (0, 1):
        world = World.build(scenario, seed)
        state = world.targets.copy()
        rng = np.random.default_rng(seed)
        observers = rng.uniform(0, 150, (6, 2))
        for params in ({"max_paths": 2}, {"max_paths": 2, "max_moves": 40, "idle": "seek"}):
            a, b = plan_both(world.graph, state, observers, observers, scenario, **params)
            assert np.array_equal(a, b)


@pytest.mark.parametrize(
    "changes",
    [
        {},
        {"update_rate": 1.0},
        {"update_rate": 0.05, "sensor_range": 5.0},
        {"update": "lossy", "update_rate": 0.5},
        {"u_turns": False, "target_speed": 0.9},
    ],
)
def test_backends_give_the_same_counts(changes):
    scenario = Scenario(n_steps=40, n_observers=6, n_targets=10, n_vertices=16, **changes)
    runs = [ctograph.simulate(scenario, NAME, seed=3, backend=b) for b in BACKENDS]
    assert all(np.array_equal(runs[0].counts, r.counts) for r in runs[1:])
    assert runs[0].n_plans > 0


# ------------------------------------------------------------------------- degenerate inputs
def _tiny(sensor_range=2.0, target_speed=0.5, width=20.0, height=20.0, update_rate=0.25):
    return Scenario(
        width=width,
        height=height,
        sensor_range=sensor_range,
        target_speed=target_speed,
        update_rate=update_rate,
        n_vertices=3,
    )


@pytest.mark.parametrize("params", VARIANTS)
@pytest.mark.parametrize(
    ("case", "scenario"),
    [
        ("still targets", _tiny(target_speed=0.0)),
        ("fast targets", _tiny(target_speed=3.0)),
        ("huge sensor", _tiny(sensor_range=500.0)),
        ("tiny sensor", _tiny(sensor_range=1e-6)),
        ("every step", _tiny(update_rate=1.0)),
        ("rare updates", _tiny(update_rate=0.05)),
    ],
)
def test_degenerate_inputs_give_finite_destinations_in_the_field(star, params, case, scenario):
    # every target on the same spot, observers on top of each other and outside the graph
    state = _state([0, 0, 0], [1, 1, 1], [0.5, 0.5, 0.5], star)
    corners = np.array([[0.0, 0.0], [20.0, 20.0]])
    for observers in (np.full((4, 2), 10.0), corners, np.zeros((1, 2))):
        a, b = plan_both(star, state, observers, observers[::-1], scenario, **params)
        assert np.array_equal(a, b), case
        assert _inside(a, scenario.width, scenario.height), case


def test_single_target_many_observers(path3):
    scenario = _tiny()
    state = _state([0], [1], [1.0], path3)
    obs = np.array([[1.0, 0.5], [6.0, 0.0], [9.0, 9.0]])
    a, b = plan_both(path3, state, obs, obs, scenario)
    assert np.array_equal(a, b) and _inside(a, 20.0, 20.0)


# ----------------------------------------------------------------------------- behaviour
def test_an_observer_on_a_still_target_stays(triangle):
    scenario = _tiny(target_speed=0.0)
    state = _state([0], [1], [1.5], triangle)  # the target sits at (1.5, 0)
    obs = np.array([[1.5, 0.0]])
    a, _ = plan_both(triangle, state, obs, np.array([[9.0, 9.0]]), scenario)
    assert np.allclose(a, [[1.5, 0.0]])


def test_each_observer_takes_the_target_it_can_reach():
    line = from_edges([[0.0, 0.0], [100.0, 0.0]], [[0, 1]])
    scenario = _tiny(sensor_range=5.0, target_speed=0.0, width=100.0, height=20.0)
    state = _state([0, 0], [1, 1], [5.0, 95.0], line)
    obs = np.array([[10.0, 5.0], [90.0, 5.0]])
    a, b = plan_both(line, state, obs, obs, scenario)
    assert np.array_equal(a, b)
    assert np.hypot(*(a[0] - [5.0, 0.0])) <= 5.0
    assert np.hypot(*(a[1] - [95.0, 0.0])) <= 5.0


def test_a_far_idle_observer_heads_for_the_uncovered_target():
    line = from_edges([[0.0, 0.0], [100.0, 0.0]], [[0, 1]])
    scenario = _tiny(sensor_range=5.0, target_speed=0.0, width=100.0, height=100.0)
    state = _state([0], [1], [5.0], line)
    obs = np.array([[90.0, 90.0]])
    for idle, expect_move in (("seek", True), ("keep", False)):
        a, _ = plan_both(line, state, obs, obs, scenario, idle=idle)
        moved = np.hypot(*(a[0] - [5.0, 0.0])) <= 5.0
        assert moved == expect_move


def test_beats_kmeans_on_short_runs():
    scenario = Scenario(n_steps=300)
    for seed in (0, 1):
        ours = ctograph.simulate(scenario, NAME, seed=seed).rho
        theirs = ctograph.simulate(scenario, "kmeans", seed=seed).rho
        assert ours > theirs


@pytest.mark.parametrize("kind", ["one-spot", "more-observers", "one-target"])
def test_plan_through_the_controller_on_degenerate_worlds(kind):
    n, m = {"one-spot": (6, 10), "more-observers": (9, 3), "one-target": (4, 1)}[kind]
    for seed in range(3):
        world = World.build(Scenario(n_observers=n, n_targets=m, n_vertices=8), seed)
        ts = world.targets.copy()
        if kind == "one-spot":  # every target at the same point
            for a in (ts.prev, ts.next, ts.offset, ts.length):
                a[:] = a[0]
        rng = np.random.default_rng(seed)
        obs = rng.uniform(0, 150, (n, 2))
        obs[: n // 2] = rng.choice([0.0, 150.0], (n // 2, 2))  # corners and edges
        scenario = world.scenario
        outs = []
        for backend in ("numba", "numpy"):
            ctrl = make(NAME)
            ctrl.backend = backend
            view = StateView(
                0, seed, obs, obs.copy(), targets.positions(world.graph, ts), ts.prev, ts.next,
                ts.offset, ts.length, np.zeros(0, np.int64), world.graph, scenario,
                np.random.default_rng(0),
                world.streams.controller_key,
            )  # fmt: skip
            ctrl.reset(view)
            out = ctrl.plan(view)
            assert out.shape == (n, 2) and _inside(out, 150.0, 150.0)
            outs.append(out)
        assert np.array_equal(*outs)
