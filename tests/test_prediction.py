"""h-step prediction on the graph (docs/model.md §6.8), against hand results,
an independent path enumerator, the real motion kernel and its own twin."""

import doctest
from collections import defaultdict

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy import stats

from ctograph import prediction, targets
from ctograph._kernels.prediction import (
    PACK_BLOCK,
    SORTED_FRONTIER,
    UNIFORM,
    Limits,
    empty_predicted,
    frontier_nb,
    predict_nb,
    predict_packed_nb,
    predict_states_nb,
    predict_turns_into_nb,
)
from ctograph._kernels.state import TargetState as KernelTargets
from ctograph._kernels.state import no_traffic
from ctograph.graph import delaunay, from_edges
from ctograph.prediction import Prediction, predict, predict_np, predict_states_np
from ctograph.targets import TargetState

# --------------------------------------------------------------------------------------
# Tiny graphs (answers by hand) and helpers


def star3():
    """Centre 0 at (0, 0); leaves 1 (-1.5, 0), 2 (3, 0), 3 (0, 3): degree 3 at the centre."""
    return from_edges([[0, 0], [-1.5, 0], [3, 0], [0, 3]], [[0, 1], [0, 2], [0, 3]])


def path3():
    """0 (0, 0) --1-- 1 (1, 0) --2-- 2 (3, 0): vertex 1 has degree 2, the ends degree 1."""
    return from_edges([[0, 0], [1, 0], [3, 0]], [[0, 1], [1, 2]])


def triangle():
    """0 (0, 0), 1 (3, 0), 2 (0, 4): sides 3, 4, 5, every vertex of degree 2."""
    return from_edges([[0, 0], [3, 0], [0, 4]], [[0, 1], [1, 2], [0, 2]])


def spider():
    """A star with a degree-2 arm: centre 0, arm 0 -1.3- 1 -2.9- 4, leaves 2 (2.2), 3 (2.5)."""
    xy = [[0, 0], [-1.3, 0], [2.2, 0], [0, 2.5], [-1.3, -2.9]]
    return from_edges(xy, [[0, 1], [1, 4], [0, 2], [0, 3]])


def delaunay40(seed=3):
    return delaunay(40, 150.0, 150.0, np.random.default_rng(seed))


def state(graph, prev, nxt, offset):
    """TargetState of targets on edges prev -> nxt at the given offsets."""
    prev = np.atleast_1d(np.asarray(prev, dtype=np.int64))
    nxt = np.atleast_1d(np.asarray(nxt, dtype=np.int64))
    length = np.array([graph.lengths[graph.slot(u, v)] for u, v in zip(prev, nxt, strict=True)])
    offset = np.broadcast_to(np.asarray(offset, dtype=float), prev.shape).copy()
    return TargetState(prev, nxt, offset, length, np.zeros(prev.shape, dtype=np.int64))


def repeat(s: TargetState, n: int) -> TargetState:
    """n copies of every target of ``s`` (copy i of target j at index j * n + i)."""
    return TargetState(*(np.repeat(a, n) for a in (s.prev, s.next, s.offset, s.length)),
                       np.zeros(s.n_targets * n, dtype=np.int64))  # fmt: skip


def random_tree(n, rng):
    """A random tree on n points in [0, 150]^2: many degree-1 vertices."""
    xy = rng.uniform(0, 150, size=(n, 2))
    parents = [int(rng.integers(0, i)) for i in range(1, n)]
    return from_edges(xy, [[i, p] for i, p in zip(range(1, n), parents, strict=True)])


def naive_paths(graph, u, v, s, length, distance, u_turns):
    """Every end point of travelling ``distance`` from (u, v, s), by plain recursion.

    Independent of the code under test: yields (vertex sequence, prev, next,
    offset, probability) per sequence of branch choices.
    """

    def neighbours(vertex):
        return graph.indices[graph.indptr[vertex] : graph.indptr[vertex + 1]]

    def arrive(seq, came_from, vertex, left, prob):
        nbrs = list(neighbours(vertex))
        if not u_turns and len(nbrs) > 1:
            nbrs.remove(came_from)
        for w in nbrs:
            edge = graph.lengths[graph.slot(vertex, w)]
            if left < edge:
                yield seq + [w], vertex, w, left, prob / len(nbrs)
            else:
                yield from arrive(seq + [w], vertex, w, left - edge, prob / len(nbrs))

    if s + distance < length:
        yield [u, v], u, v, s + distance, 1.0
    else:
        yield from arrive([u, v], u, v, distance - (length - s), 1.0)


def walked(graph, seq, s, end_offset):
    """Length of the walk along vertex sequence ``seq`` from offset s to end_offset."""
    total = -s
    for a, b in zip(seq[:-2], seq[1:-1], strict=True):
        total += graph.lengths[graph.slot(a, b)]
    return total + end_offset


def rows(p: Prediction, j: int):
    """Target j's points as a list of (prev, next, offset, prob) tuples."""
    r = p.rows(j)
    return list(zip(p.prev[r].tolist(), p.next[r].tolist(), p.offset[r].tolist(),
                    p.prob[r].tolist(), strict=True))  # fmt: skip


FIELDS = ("xy", "prob", "count", "prev", "next", "offset", "mass", "exact")


def assert_same(a: Prediction, b: Prediction):
    for name in FIELDS:
        x, y = getattr(a, name), getattr(b, name)
        assert x.dtype == y.dtype, name
        assert np.array_equal(x, y, equal_nan=x.dtype.kind == "f"), name


# --------------------------------------------------------------------------------------
# Worked out by hand


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_three_ways_at_a_degree_3_vertex(backend):
    # 1 unit before the centre (offset 0.5 of 1.5 on 1 -> 0), distance 2: 1 unit along
    # each of the three edges out of the centre, 1/3 each
    p = predict(star3(), state(star3(), 1, 0, 0.5), speed=0.5, horizon=4, backend=backend)
    assert p.count[0] == 3 and p.exact[0] and p.mass[0] == 1.0
    assert sorted(rows(p, 0)) == [(0, 1, 1.0, 1 / 3), (0, 2, 1.0, 1 / 3), (0, 3, 1.0, 1 / 3)]
    xy, prob = p.points(0)
    assert np.allclose(xy, [[-1.0, 0.0], [1.0, 0.0], [0.0, 1.0]])  # CSR order of the centre
    assert prob.sum() == 1.0


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_no_u_turn_leaves_two_ways(backend):
    p = predict(star3(), state(star3(), 1, 0, 0.5), 0.5, 4, u_turns=False, backend=backend)
    assert sorted(rows(p, 0)) == [(0, 2, 1.0, 0.5), (0, 3, 1.0, 0.5)]


@pytest.mark.parametrize("u_turns", [True, False])
def test_degree_one_vertex_forces_the_turn(u_turns):
    # on 1 -> 2 at 1.5 of 2 (0.5 before the end), distance 1: back 0.5 along 2 -> 1
    g = path3()
    p = predict(g, state(g, 1, 2, 1.5), 1.0, 1, u_turns=u_turns)
    assert rows(p, 0) == [(2, 1, 0.5, 1.0)]
    assert np.allclose(p.points(0)[0], [[2.5, 0.0]])


def test_carry_over_through_several_vertices():
    # 0.5 to vertex 2 (forced back), 2 along 2 -> 1, then 0.75 left at vertex 1 (degree 2)
    g = path3()
    s = state(g, 1, 2, 1.5)
    with_turns = predict(g, s, 3.25, 1, u_turns=True)
    assert sorted(rows(with_turns, 0)) == [(1, 0, 0.75, 0.5), (1, 2, 0.75, 0.5)]
    without = predict(g, s, 3.25, 1, u_turns=False)
    assert rows(without, 0) == [(1, 0, 0.75, 1.0)]


def test_triangle_without_u_turns_is_deterministic_and_with_them_binary():
    g = triangle()
    s = state(g, 0, 1, 1.0)  # 2 before vertex 1; sides 3 (0-1), 5 (1-2), 4 (2-0)
    assert rows(predict(g, s, 1.0, 9, u_turns=False), 0) == [(2, 0, 2.0, 1.0)]
    # with U-turns, 7 left at vertex 1: to 0 (3, then 4 left: to 1 (3, then 1 left) or
    # exactly to 2 (4)), or to 2 (5, then 2 left: to 0 or to 1)
    p = predict(g, s, 1.0, 9, u_turns=True)
    assert sorted(rows(p, 0)) == [
        (1, 0, 1.0, 1 / 8),
        (1, 2, 1.0, 1 / 8),
        (2, 0, 0.0, 1 / 8),
        (2, 0, 2.0, 1 / 4),
        (2, 1, 0.0, 1 / 8),
        (2, 1, 2.0, 1 / 4),
    ]


def test_reaching_a_vertex_exactly_passes_it():
    # exactly at vertex 0 after distance 2: it has picked its next edge, offset 0
    g = star3()
    p = predict(g, state(g, 1, 0, 0.5), 1.0, 1)
    assert sorted(rows(p, 0)) == [(0, 1, 0.0, 1 / 3), (0, 2, 0.0, 1 / 3), (0, 3, 0.0, 1 / 3)]


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_cap_keeps_the_first_generated_among_equals_and_renormalises(backend):
    g = star3()
    p = predict(g, state(g, 1, 0, 0.5), 0.5, 4, max_paths=2, backend=backend)
    assert rows(p, 0) == [(0, 1, 1.0, 0.5), (0, 2, 1.0, 0.5)]
    assert p.mass[0] == 2 / 3 and p.exact[0]
    one = predict(g, state(g, 1, 0, 0.5), 0.5, 4, max_paths=1, backend=backend)
    assert rows(one, 0) == [(0, 1, 1.0, 1.0)] and one.mass[0] == 1 / 3


def test_cap_keeps_the_most_likely_not_the_first_generated():
    # spider: from leaf 2, 0.3 before the centre, distance 2: 1.7 left at the centre.
    # The arm (first in CSR order) passes vertex 1 and splits in two (1/6 each); the
    # leaves 2 and 3 are reached directly (1/3 each) and are the two kept
    g = spider()
    s = state(g, 2, 0, 1.9)
    full = predict(g, s, 2.0, 1)
    assert [(a, b) for a, b, *_ in rows(full, 0)] == [(0, 2), (0, 3), (1, 0), (1, 4)]
    assert full.prob[:4] == pytest.approx([1 / 3, 1 / 3, 1 / 6, 1 / 6])
    top = predict(g, s, 2.0, 1, max_paths=2)
    assert [(a, b) for a, b, *_ in rows(top, 0)] == [(0, 2), (0, 3)]
    assert top.exact[0] and top.mass[0] == pytest.approx(2 / 3)


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_horizon_zero_is_the_current_position(backend):
    g = delaunay40()
    s = targets.place(g, 24, np.random.default_rng(0))
    for speed, horizon in [(0.5, 0), (0.0, 7)]:
        p = predict(g, s, speed, horizon, backend=backend)
        assert np.array_equal(p.count, np.ones(24, dtype=np.int64))
        first = np.arange(24) * p.max_paths
        assert np.array_equal(p.prob[first], np.ones(24))
        assert np.array_equal(p.prev[first], s.prev) and np.array_equal(p.next[first], s.next)
        assert np.array_equal(p.offset[first], s.offset)
        assert np.array_equal(p.xy[first], targets.positions(g, s))
        assert p.exact.all() and np.array_equal(p.mass, np.ones(24))


def test_padding_rows():
    g = star3()
    p = predict(g, state(g, [1, 2], [0, 0], [0.5, 1.0]), 0.5, 4, max_paths=5)
    assert p.xy.shape == (10, 2) and p.prob.shape == (10,) and p.count.tolist() == [3, 3]
    pad = np.r_[3:5, 8:10]
    assert np.isnan(p.xy[pad]).all() and np.isnan(p.offset[pad]).all()
    assert (p.prob[pad] == 0).all() and (p.prev[pad] == -1).all() and (p.next[pad] == -1).all()


def test_prediction_helpers():
    g = star3()
    p = predict(g, state(g, [1, 2], [0, 0], [0.5, 1.0]), 0.5, 4, max_paths=5)
    assert p.n_targets == 2 and p.rows(1) == slice(5, 8)
    xy, prob = p.points(1)
    assert xy.shape == (3, 2) and prob.shape == (3,)
    with pytest.raises(IndexError):
        p.points(2)
    assert "n_targets=2" in repr(p) and "max_paths=5" in repr(p)


def test_module_examples_run():
    assert doctest.testmod(prediction).failed == 0


# --------------------------------------------------------------------------------------
# Validation at the public entry point


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"horizon": -1}, "horizon"),
        ({"horizon": 1.5}, "horizon"),
        ({"horizon": True}, "horizon"),
        ({"speed": -0.1}, "speed"),
        ({"speed": float("nan")}, "speed"),
        ({"speed": float("inf")}, "speed"),
        ({"max_paths": 0}, "max_paths"),
        ({"u_turns": "yes"}, "u_turns"),
        ({"backend": "cuda"}, "backend"),
        ({"max_frontier": 0}, "max_frontier"),
        ({"max_expansions": -1}, "max_expansions"),
    ],
)
def test_bad_arguments_name_the_parameter(kwargs, name):
    g = star3()
    args = {"speed": 0.5, "horizon": 4} | kwargs
    with pytest.raises(ValueError, match=rf"^{name}=.*must be"):
        predict(g, state(g, 1, 0, 0.5), **args)


def test_bad_state_is_refused():
    g = star3()
    s = state(g, [1, 2], [0, 0], 0.5)
    s = s._replace(offset=s.offset[:1])
    with pytest.raises(ValueError, match="shape"):
        predict(g, s, 0.5, 4)
    with pytest.raises(ValueError, match="state"):
        predict(g, object(), 0.5, 4)


# --------------------------------------------------------------------------------------
# Invariants, against an independent enumeration


@st.composite
def worlds(draw, max_vertices=40, max_leaves=1000):
    """A random graph (Delaunay or tree), 1-4 targets on it, a distance and u_turns.

    The distance is up to 5 mean edge lengths, halved while some target has more
    than ``max_leaves`` end points, so that plain enumeration stays cheap.
    """
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    n = draw(st.integers(4, max_vertices))
    g = delaunay(n, 150.0, 150.0, rng) if draw(st.booleans()) else random_tree(n, rng)
    s = targets.place(g, draw(st.integers(1, 4)), rng)
    distance = draw(st.floats(0.0, 5.0)) * g.lengths.mean()
    u_turns = draw(st.booleans())
    while True:
        size = predict(g, s, distance, 1, u_turns, max_leaves + 1, max_frontier=10**5,
                       max_expansions=10**6)  # fmt: skip
        if (size.count <= max_leaves).all():
            return g, s, distance, u_turns
        distance /= 2


SLOW = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@SLOW
@given(worlds(), st.integers(1, 40))
def test_probabilities_sum_to_one(world, max_paths):
    g, s, distance, u_turns = world
    p = predict(g, s, distance, 1, u_turns, max_paths)
    assert ((1 <= p.count) & (p.count <= max_paths)).all()
    for j in range(s.n_targets):
        xy, prob = p.points(j)
        assert abs(prob.sum() - 1.0) < 1e-12
        assert (prob > 0).all() and (np.diff(prob) <= 0).all()  # most likely first
        assert np.isfinite(xy).all()


def _expected(g, s, j, distance, u_turns):
    u, v, off, length = int(s.prev[j]), int(s.next[j]), s.offset[j], s.length[j]
    return list(naive_paths(g, u, v, off, length, distance, u_turns))


def _key(prev, nxt, offset):
    return (prev, nxt, round(offset, 9))


@SLOW
@given(worlds(max_vertices=25), st.integers(1, 30))
def test_every_point_is_on_the_graph_at_exactly_distance(world, max_paths):
    g, s, distance, u_turns = world
    p = predict(g, s, distance, 1, u_turns, max_paths=max_paths)
    for j in range(s.n_targets):
        paths = _expected(g, s, j, distance, u_turns)
        for seq, _a, _b, offset, _ in paths:  # the reference walks exactly `distance`
            assert walked(g, seq, s.offset[j], offset) == pytest.approx(distance, abs=1e-9)
        raw = defaultdict(list)
        for _, a, b, offset, prob in paths:
            raw[_key(a, b, offset)].append(prob)
        r = p.rows(j)
        for a, b, offset, xy in zip(p.prev[r], p.next[r], p.offset[r], p.xy[r], strict=True):
            length = g.lengths[g.slot(a, b)]  # (a, b) is an edge ...
            assert 0.0 <= offset < length  # ... and the point lies on it, at offset from a
            assert np.hypot(*(xy - g.xy[a])) == pytest.approx(offset, abs=1e-9)
            assert np.hypot(*(xy - g.xy[b])) == pytest.approx(length - offset, abs=1e-9)
            assert _key(a, b, offset) in raw  # ... and it is a true end point
        kept = sorted(p.prob[r] * p.mass[j])
        if len(paths) <= max_paths:  # all of them, with their exact probabilities
            assert p.count[j] == len(paths) and p.exact[j]
            assert kept == pytest.approx(sorted(prob for *_, prob in paths), rel=1e-12, abs=0)
            assert p.mass[j] == pytest.approx(1.0, abs=1e-12)
        else:  # the most likely max_paths of them
            assert p.count[j] == max_paths
            best = sorted(prob for *_, prob in paths)[-max_paths:]
            assert kept == pytest.approx(best, rel=1e-12, abs=0)


@SLOW
@given(worlds(max_vertices=25), st.integers(1, 12), st.integers(1, 16), st.integers(0, 20))
def test_points_stay_true_when_the_frontier_or_budget_binds(world, max_paths, frontier, budget):
    g, s, distance, u_turns = world
    p = predict(g, s, distance, 1, u_turns, max_paths, max_frontier=frontier,
                max_expansions=budget)  # fmt: skip
    for j in range(s.n_targets):
        paths = _expected(g, s, j, distance, u_turns)
        raw = defaultdict(list)
        for _, a, b, offset, prob in paths:
            raw[_key(a, b, offset)].append(prob)
        r = p.rows(j)
        for a, b, offset, prob in zip(p.prev[r], p.next[r], p.offset[r], p.prob[r], strict=True):
            # a true end point, with its true path probability before renormalisation
            true = raw[_key(a, b, offset)]
            assert any(q == pytest.approx(prob * p.mass[j], rel=1e-12, abs=0) for q in true)
        assert abs(p.prob[r].sum() - 1.0) < 1e-12
        if p.exact[j]:  # certified: a most likely set
            best = sorted(prob for *_, prob in paths)[-int(p.count[j]) :]
            assert sorted(p.prob[r] * p.mass[j]) == pytest.approx(best, rel=1e-12, abs=0)


@SLOW
@given(worlds(max_vertices=25), st.integers(1, 12), st.sampled_from([1, 4, 16, 2048]),
       st.integers(0, 20), st.lists(st.floats(0.0, 1.0), min_size=1, max_size=6))  # fmt: skip
def test_a_reused_workspace_without_padding_gives_the_same_points(
    world, max_paths, frontier, budget, fractions
):
    """One workspace (``frontier_nb``) for several distances in turn, rows unpadded, as the
    planner predicts its sample blocks: every target's points, probabilities, edge states,
    mass and exactness equal a fresh padded call's, bit for bit (frontiers of a sorted
    run and of the heap); the padding is all that is left out."""
    g, s, distance, u_turns = world
    n = s.n_targets
    targets = KernelTargets(s.prev, s.next, s.offset, s.length, np.zeros(n, dtype=np.int64))
    limits = Limits(max_paths, frontier, budget)
    work = frontier_nb(limits, UNIFORM, g.csr.indptr)
    reused = empty_predicted(n, max_paths)
    for fraction in fractions:
        d = distance * fraction
        fresh = empty_predicted(n, max_paths)
        predict_states_nb(g.csr, targets, d, u_turns, limits, fresh)
        predict_turns_into_nb(g.csr, targets, d, u_turns, limits, reused, UNIFORM,
                              no_traffic(), 0, work, False)  # fmt: skip
        assert np.array_equal(reused.count, fresh.count)
        assert np.array_equal(reused.mass, fresh.mass)
        assert np.array_equal(reused.exact, fresh.exact)
        for j in range(n):
            rows = slice(j * max_paths, j * max_paths + int(fresh.count[j]))
            for name in ("xy", "prob", "prev", "next", "offset"):
                assert np.array_equal(getattr(reused, name)[rows], getattr(fresh, name)[rows])


def test_underflowing_probabilities_fall_back_to_uniform():
    # over 1074 passes of a degree-2 vertex with U-turns: the products underflow to 0
    g = path3()
    p = predict(g, state(g, 0, 1, 0.5), 3.0, 1100, max_paths=4, max_expansions=50)
    assert p.mass[0] == 0.0 and not p.exact[0]
    assert np.array_equal(p.prob[:4], np.full(4, 0.25))


# --------------------------------------------------------------------------------------
# Against the real motion kernel (Monte Carlo)

N_DRAWS = 20_000  # per case, in 4 streams of 5000
ALPHA = 1e-6  # chance that a correct prediction fails a case


def monte_carlo(graph, s, speed, horizon, u_turns, n=N_DRAWS, keys=(11, 12, 13, 14)):
    """End states of n independent runs of ``targets.advance`` from each target of s."""
    ends = []
    for key in keys:
        copies = repeat(s, n // len(keys))
        for _ in range(horizon):
            targets.advance(graph, copies, speed, u_turns, key=key)
        ends.append(copies)
    return [
        np.concatenate([getattr(c, name).reshape(s.n_targets, -1) for c in ends], axis=1)
        for name in ("prev", "next", "offset")
    ]


def agreement(p: Prediction, j, prev, nxt, offset):
    """(number of MC ends matching no predicted point, chi-square p-value) for target j.

    Simulated ends are matched to predicted points on the same edge within 1e-7
    (the simulation adds up h steps, the prediction travels RV * h at once).
    """
    groups = defaultdict(float)  # coincident predicted points merged
    for a, b, off, prob in rows(p, j):
        groups[_key(a, b, off)] += prob
    keys = np.array(list(groups), dtype=float).reshape(-1, 3)
    match = (prev[:, None] == keys[:, 0]) & (nxt[:, None] == keys[:, 1])
    match &= np.abs(offset[:, None] - keys[:, 2]) < 1e-7
    unmatched = int((~match.any(axis=1)).sum())
    observed = np.bincount(match.argmax(axis=1)[match.any(axis=1)], minlength=len(keys))
    expected = np.array(list(groups.values())) * len(prev)
    small = expected < 5  # pool cells too small for the chi-square approximation
    if small.any():
        observed = np.r_[observed[~small], observed[small].sum()]
        expected = np.r_[expected[~small], expected[small].sum()]
    if len(expected) == 1:
        return unmatched, 1.0
    chi2 = float(((observed - expected) ** 2 / expected).sum())
    return unmatched, float(stats.chi2.sf(chi2, len(expected) - 1))


CASES = [
    # graph, (prev, next, offset), speed, horizon
    (star3, (1, 0, 0.37), 0.45, 9),
    (path3, (1, 2, 1.3), 0.55, 11),
    (triangle, (0, 1, 1.1), 0.8, 14),
    (spider, (4, 1, 0.9), 0.6, 12),
]


@pytest.mark.parametrize("u_turns", [True, False])
@pytest.mark.parametrize(("make", "start", "speed", "horizon"), CASES)
def test_matches_monte_carlo_on_small_graphs(make, start, speed, horizon, u_turns):
    g = make()
    s = state(g, *start)
    p = predict(g, s, speed, horizon, u_turns, max_paths=512)
    assert p.exact[0] and p.count[0] < 512 and p.mass[0] == pytest.approx(1.0, abs=1e-12)
    prev, nxt, offset = monte_carlo(g, s, speed, horizon, u_turns)
    unmatched, pvalue = agreement(p, 0, prev[0], nxt[0], offset[0])
    assert unmatched == 0  # every simulated end is a predicted point
    assert pvalue > ALPHA  # and the frequencies fit the probabilities


@pytest.mark.parametrize("u_turns", [True, False])
def test_matches_monte_carlo_on_a_delaunay_graph(u_turns):
    g = delaunay40()
    s = targets.place(g, 4, np.random.default_rng(42))
    p = predict(g, s, 1.0, 40, u_turns, max_paths=512)
    assert p.exact.all() and (p.count < 512).all() and (p.count > 1).any()
    prev, nxt, offset = monte_carlo(g, s, 1.0, 40, u_turns)
    for j in range(s.n_targets):
        unmatched, pvalue = agreement(p, j, prev[j], nxt[j], offset[j])
        assert unmatched == 0 and pvalue > ALPHA


def test_monte_carlo_check_detects_a_wrong_rule():
    # the check has power: predicting with U-turns what moves without them fails it
    g = star3()
    s = state(g, 1, 0, 0.37)
    p = predict(g, s, 0.45, 9, u_turns=True, max_paths=512)
    prev, nxt, offset = monte_carlo(g, s, 0.45, 9, u_turns=False)
    unmatched, pvalue = agreement(p, 0, prev[0], nxt[0], offset[0])
    assert pvalue < ALPHA
    # and so does a wrong distance
    p = predict(g, s, 0.45, 10, u_turns=False, max_paths=512)
    assert agreement(p, 0, prev[0], nxt[0], offset[0])[0] == N_DRAWS


@pytest.mark.parametrize("u_turns", [True, False])
def test_one_step_reproduces_the_motion_kernel_bit_for_bit(u_turns):
    g = delaunay40()
    s = targets.place(g, 24, np.random.default_rng(7))
    speed = 25.0  # long enough to pass one or more vertices often
    p = predict(g, s, speed, 1, u_turns, max_paths=512)
    assert p.exact.all() and (p.count < 512).all() and (p.count > 1).any()
    copies = repeat(s, 200)
    targets.advance(g, copies, speed, u_turns, key=99)
    where = targets.positions(g, copies)
    for i in range(copies.n_targets):
        j = i // 200
        r = p.rows(j)
        hit = (p.prev[r] == copies.prev[i]) & (p.next[r] == copies.next[i])
        hit &= p.offset[r] == copies.offset[i]
        assert hit.sum() >= 1
        assert np.array_equal(p.xy[r][hit][0], where[i])


# --------------------------------------------------------------------------------------
# The compiled kernel and its pure-Python twin


@SLOW
@given(worlds(), st.integers(1, 24), st.integers(1, 48), st.integers(0, 60))
def test_kernel_and_twin_agree_exactly(world, max_paths, frontier, budget):
    g, s, distance, u_turns = world
    common = dict(u_turns=u_turns, max_paths=max_paths, max_frontier=frontier,
                  max_expansions=budget)  # fmt: skip
    a = predict(g, s, distance, 1, backend="numba", **common)
    b = predict(g, s, distance, 1, backend="numpy", **common)
    assert_same(a, b)


@SLOW
@given(worlds(), st.integers(1, 24), st.integers(1, 96), st.integers(0, 600))
def test_sorted_and_heap_frontiers_give_the_twins_points(world, max_paths, extra, budget):
    """Frontiers just beyond ``SORTED_FRONTIER`` are a min-max heap, those up to it a
    sorted run: both must be the twin's search. (Frontiers this large do not fill here;
    a full sorted run is the test above, the heap's discards its own test below.)"""
    g, s, distance, u_turns = world
    for frontier in (SORTED_FRONTIER - extra + 1, SORTED_FRONTIER + extra):
        common = dict(u_turns=u_turns, max_paths=max_paths, max_frontier=frontier,
                      max_expansions=budget)  # fmt: skip
        a = predict(g, s, distance, 1, backend="numba", **common)
        b = predict(g, s, distance, 1, backend="numpy", **common)
        assert_same(a, b)


@settings(max_examples=15, deadline=None)
@given(worlds(), st.integers(1, 16))
def test_default_kernels_agree_exactly(world, max_paths):
    g, s, distance, u_turns = world
    n = s.n_targets
    outs = []
    for kernel in (predict_nb, predict_np):
        out = (np.full((n * max_paths, 2), 7.0), np.full(n * max_paths, 7.0),
               np.full(n, 7, dtype=np.int64))  # fmt: skip
        kernel(g.csr, s, distance, u_turns, max_paths, *out)
        outs.append(out)
    for x, y in zip(*outs, strict=True):
        assert np.array_equal(x, y, equal_nan=True)
    ref = predict(g, s, distance, 1, u_turns, max_paths)  # the wrapper, same defaults
    assert np.array_equal(outs[0][0], ref.xy, equal_nan=True)
    assert np.array_equal(outs[0][1], ref.prob) and np.array_equal(outs[0][2], ref.count)


@pytest.mark.parametrize("n_targets", [1, 5, PACK_BLOCK, 2 * PACK_BLOCK + 37])
@pytest.mark.parametrize("max_paths", [1, 3, 16])
def test_packed_prediction_is_the_padded_one_without_its_padding(n_targets, max_paths):
    rng = np.random.default_rng(n_targets * 100 + max_paths)
    g = delaunay(30, 150.0, 150.0, rng)
    s = targets.place(g, n_targets, rng)
    distance = 1.5 * g.lengths.mean()
    args = (g.csr, s, distance, True, max_paths)
    rows = n_targets * max_paths
    xy, prob, count = np.empty((rows, 2)), np.empty(rows), np.empty(n_targets, dtype=np.int64)
    predict_nb(*args, xy, prob, count)
    p_xy, p_prob = np.full((rows, 2), 7.0), np.full(rows, 7.0)
    p_first, p_count = np.full(n_targets, -7), np.full(n_targets, -7)
    used = predict_packed_nb(*args, p_xy, p_prob, p_first, p_count)
    assert used == count.sum() and np.array_equal(p_count, count)
    assert np.array_equal(p_first, np.cumsum(count) - count)
    keep = (np.arange(rows) % max_paths) < np.repeat(count, max_paths)
    assert np.array_equal(p_xy[:used], xy[keep]) and np.array_equal(p_prob[:used], prob[keep])
    assert (p_xy[used:] == 7.0).all() and (p_prob[used:] == 7.0).all()  # nothing written beyond


def test_kernels_and_twins_have_the_same_signatures():
    pairs = [(predict_states_nb, predict_states_np), (predict_nb, predict_np)]
    for kernel, twin in pairs:
        assert twin.__doc__ and kernel.__name__ in twin.__doc__
        code, twin_code = kernel.py_func.__code__, twin.__code__
        n = code.co_argcount
        assert n == twin_code.co_argcount
        assert code.co_varnames[:n] == twin_code.co_varnames[:n]


# ------------------------------------------------------- the frontier's min-max heap
_HEAP_OP = st.tuples(
    st.sampled_from(["push", "push", "push", "best", "worst", "replace"]), st.integers(0, 5)
)


@settings(max_examples=100, deadline=None)
@given(ops=st.lists(_HEAP_OP, min_size=200, max_size=600))
def test_frontier_heap_gives_the_best_and_the_last_ranked_as_a_sorted_list_does(ops):
    """Paths rank by probability descending, then creation number ascending; many ties.

    Mostly additions, so that the heap grows deep enough (five levels and more) for
    an entry to move past a level of the other kind on its way down. ``replace`` is
    what a full frontier does with a child that outranks its last-ranked path: the
    child takes the root's place, then the heap is restored from the root down.
    """
    from ctograph._kernels import prediction as kp

    cap = len(ops)
    heap = np.empty(cap, dtype=np.int64)
    prob = np.empty(cap)
    seq = np.empty(cap, dtype=np.int64)
    size, made, reference = 0, 0, []
    rank = lambda n: (-prob[n], seq[n])  # noqa: E731
    for op, level in ops:
        if op in ("push", "replace") or size == 0:
            prob[made], seq[made] = 0.5**level, made  # probabilities tie often
            if op == "replace" and size and rank(made) < rank(heap[0]):
                reference.remove(heap[0])
                heap[0] = made
                kp._trickle_down(heap, size, 0, prob, seq)
            else:
                kp._push(heap, size, made, prob, seq)
                size += 1
            reference.append(made)
            made += 1
        else:
            at = kp._best_at(heap, size, prob, seq) if op == "best" else 0
            node = kp._take(heap, size, at, prob, seq)
            size -= 1
            reference.sort(key=rank)
            assert node == (reference.pop(0) if op == "best" else reference.pop())
        if size:
            ranked = sorted(reference, key=rank)
            assert heap[kp._best_at(heap, size, prob, seq)] == ranked[0]
            assert heap[0] == ranked[-1]


# ------------------------------------------------------- the frontier's sorted run
_RUN_OP = st.tuples(
    st.sampled_from(["add", "add", "add", "best", "worst", "down", "up"]), st.integers(0, 5)
)


@settings(max_examples=100, deadline=None)
@given(ops=st.lists(_RUN_OP, min_size=50, max_size=400), most=st.integers(1, 40))
def test_frontier_run_gives_the_best_and_the_last_ranked_as_a_sorted_list_does(ops, most):
    """The sorted run of at most ``most`` paths in its array of ``3 * most + 3``: each
    path is added where ``_rank_position`` says (it is created after all the others), and
    the run drifts to either end of the array and is centred again. ``down``: the best is
    taken and a path less likely than all is added (the run creeps down, as in a search
    whose children rank last); ``up``: the last-ranked goes and a most likely one comes.
    Runs of them (``level`` times) reach the ends of the array."""
    from ctograph._kernels import prediction as kp

    order = np.empty(3 * most + 3, dtype=np.int64)
    lo = hi = most + 1
    made, reference = 0, []
    rank = lambda n: (-prob[n], seq[n])  # noqa: E731
    steps = []
    for op, level in ops:  # a "down" or "up" is repeated to drift far
        steps += [(op, level)] * (8 * level + 1 if op in ("down", "up") else 1)
    prob = np.empty(len(steps) + 1)
    seq = np.arange(len(steps) + 1)
    for op, level in steps:
        if op in ("down", "up") and reference:
            ranked = sorted(reference, key=rank)
            if op == "down":
                hi -= 1
                assert order[hi] == ranked[0]
                reference.remove(ranked[0])
                ranked = ranked[1:]
                prob[made] = prob[ranked[-1]] / 2 if ranked else 1.0
            else:
                assert order[lo] == ranked[-1]
                lo += 1
                reference.remove(ranked[-1])
                ranked = ranked[:-1]
                prob[made] = prob[ranked[0]] * 2 if ranked else 1.0
            at = kp._rank_position(order, lo, hi, prob, prob[made])
            lo, hi, landed = kp._place(order, lo, hi, at, made)
            assert order[landed] == made and 0 <= lo <= landed < hi <= order.shape[0]
            reference.append(made)
            made += 1
        elif op in ("add", "down", "up") or not reference:
            if len(reference) == most:  # full: the last-ranked goes first, as in the search
                reference.sort(key=rank)
                assert order[lo] == reference.pop()
                lo += 1
            prob[made] = 0.5**level  # probabilities tie often
            at = kp._rank_position(order, lo, hi, prob, prob[made])
            lo, hi, landed = kp._place(order, lo, hi, at, made)
            assert order[landed] == made and 0 <= lo <= landed < hi <= order.shape[0]
            reference.append(made)
            made += 1
        elif op == "best":
            hi -= 1
            reference.sort(key=rank)
            assert order[hi] == reference.pop(0)
        else:
            reference.sort(key=rank)
            assert order[lo] == reference.pop()
            lo += 1
        assert list(order[lo:hi]) == sorted(reference, key=rank)[::-1]  # worst-first


@settings(max_examples=300, deadline=None)
@given(
    levels=st.lists(st.integers(0, 12), max_size=300),
    p_level=st.integers(0, 13),
    offset=st.integers(0, 5),
)
def test_rank_position_is_where_bisect_puts_a_path(levels, p_level, offset):
    """``_rank_position`` (steps from the least likely end, then halving) gives the first
    place of the worst-first run whose path is at least as likely, as ``bisect_left`` on
    the probabilities does: below every path, past all of them, and among long runs of
    equal ones (probabilities tie often)."""
    import bisect

    from ctograph._kernels import prediction as kp

    prob = np.sort(0.5 ** np.array(levels, dtype=np.float64))  # worst first
    n = prob.shape[0]
    order = np.full(n + 2 * offset, -1, dtype=np.int64)
    order[offset : offset + n] = np.random.default_rng(n).permutation(n)
    by_node = np.empty(n)
    by_node[order[offset : offset + n]] = prob
    p = 0.5**p_level
    at = kp._rank_position(order, offset, offset + n, by_node, p)
    assert at == offset + bisect.bisect_left(prob.tolist(), p)


@settings(max_examples=150, deadline=None)
@given(
    ops=st.lists(
        st.tuples(st.integers(1, 6), st.integers(0, 6), st.sampled_from(["low", "high", "level"])),
        max_size=60,
    ),
    most=st.integers(6, 40),
)
def test_frontier_run_takes_blocks_of_siblings_as_one_at_a_time_does(ops, most):
    """``_make_room`` + writing a block of ``n`` siblings (as likely as each other, each
    created after the last) where ``_rank_position`` says keeps the run sorted as a sorted
    list does. ``low``: the best is taken out first (a search's step) and the block ranks
    below every path, so the run creeps to the start of its array; ``high``: the
    last-ranked goes first and the block ranks above every path, so it creeps to the end;
    at either end it must be centred (no index outside the array)."""
    from ctograph._kernels import prediction as kp

    order = np.full(3 * most + 3, -1, dtype=np.int64)
    lo = hi = most + 1
    steps = []
    for n, level, mode in ops:  # a "low" or "high" is repeated to drift far
        steps += [(n, level, mode)] * (1 if mode == "level" else 4 * level + 1)
    prob = np.empty(sum(n for n, _, _ in steps) + 1)
    made, reference = 0, []
    rank = lambda node: (-prob[node], node)  # noqa: E731  (nodes are made in seq order)
    for n, level, mode in steps:
        if reference and len(reference) + n > most:
            reference.sort(key=rank)
            if mode == "high":  # the last-ranked goes
                assert order[lo] == reference.pop()
                lo += 1
            else:  # the best is taken out
                hi -= 1
                assert order[hi] == reference.pop(0)
        n = min(n, most - len(reference))
        if mode == "low":
            p = min(prob[reference]) / 2 if reference else 1.0
        elif mode == "high":
            p = max(prob[reference]) * 2 if reference else 1.0
        else:
            p = 0.5**level
        at = kp._rank_position(order, lo, hi, prob, p)
        lo, hi, top = kp._make_room(order, lo, hi, at, n)
        assert 0 <= lo and hi <= order.shape[0]
        for i in range(n):
            prob[made] = p
            order[top - i] = made
            reference.append(made)
            made += 1
        assert hi - lo == len(reference)
        assert list(order[lo:hi]) == sorted(reference, key=rank)[::-1]  # worst-first


@pytest.mark.parametrize("most", [2, 5, 40])
@pytest.mark.parametrize("direction", ["down", "up"])
def test_frontier_run_is_centred_again_at_either_end(most, direction):
    """A full run whose best is taken and a least likely path added, again and again,
    creeps to the start of its array (``up``: to the end, the last-ranked dropped and a
    most likely path added); each time it gets there it is centred, and stays sorted."""
    from ctograph._kernels import prediction as kp

    n = 5 * most + 10
    order = np.empty(3 * most + 3, dtype=np.int64)
    prob = (0.5 if direction == "down" else 2.0) ** np.arange(n, dtype=np.float64)
    lo = hi = most + 1
    centred = 0
    for made in range(n):
        if hi - lo == most:
            if direction == "down":
                hi -= 1
            else:
                lo += 1
        at = kp._rank_position(order, lo, hi, prob, prob[made])
        before = lo
        lo, hi, landed = kp._place(order, lo, hi, at, made)
        centred += abs(lo - before) > 1  # the run moved by more than a place: centred
        assert order[landed] == made
        want = list(range(made, max(-1, made - most), -1))  # newest worst ("down") ...
        assert list(order[lo:hi]) == (want if direction == "down" else want[::-1])
    assert centred >= 2
