"""Tests of the exact coverage bound (ctograph.bound) against slow, obvious references."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ctograph import bound
from ctograph._kernels.bound import (
    best_coverage_nb,
    candidate_sets_nb,
    cluster_curve_nb,
    components_nb,
    undominated_nb,
)

# --- references ------------------------------------------------------------------------------


def coverage(centres: np.ndarray, points: np.ndarray, radius: float) -> int:
    """Number of points within ``radius`` of at least one centre (the score of model §6.5)."""
    if len(centres) == 0 or len(points) == 0:
        return 0
    d2 = ((points[:, None, :] - centres[None, :, :]) ** 2).sum(axis=2)
    return int((d2 <= radius * radius).any(axis=1).sum())


def fits_in_disk(points: np.ndarray, radius: float, tol: float) -> bool:
    """Whether ``points`` fit in one disk of radius ``radius`` (+ ``tol``).

    Tries the centres that can define a minimum enclosing circle: a point, the
    midpoint of two points, the circumcentre of three. Independent of the
    circle-intersection candidates of the code under test.
    """
    n = len(points)
    if n <= 1:
        return True
    reach = radius + tol
    centres = [points[0]]
    for a, b in itertools.combinations(range(n), 2):
        centres.append(0.5 * (points[a] + points[b]))
    for a, b, c in itertools.combinations(range(n), 3):
        (ax, ay), (bx, by), (cx, cy) = points[a], points[b], points[c]
        det = 2.0 * (ax * (by - cy) + bx * (cy - ay) + cx * (ay - by))
        if det == 0.0:
            continue
        ux = (ax**2 + ay**2) * (by - cy) + (bx**2 + by**2) * (cy - ay) + (cx**2 + cy**2) * (ay - by)
        uy = (ax**2 + ay**2) * (cx - bx) + (bx**2 + by**2) * (ax - cx) + (cx**2 + cy**2) * (bx - ax)
        centres.append(np.array([ux / det, uy / det]))
    for centre in centres:
        if np.all(np.hypot(*(points - centre).T) <= reach):
            return True
    return False


def brute_max_coverage(points: np.ndarray, n_disks: int, radius: float) -> int:
    """Max coverage by enumerating the subsets that fit in a disk, then k of them."""
    m = len(points)
    tol = bound.tolerance(points, radius)
    fitting = [
        frozenset(s)
        for size in range(1, m + 1)
        for s in itertools.combinations(range(m), size)
        if fits_in_disk(points[list(s)], radius, tol)
    ]
    maximal = [s for s in fitting if not any(s < t for t in fitting)]
    k = min(n_disks, len(maximal))
    if k == 0:
        return 0
    return max(len(frozenset().union(*combo)) for combo in itertools.combinations(maximal, k))


# --- strategies ------------------------------------------------------------------------------


@st.composite
def instances(draw, max_points=7, max_disks=3):
    """Points either on a half-unit grid (exact ties: points on disk boundaries) or continuous."""
    m = draw(st.integers(0, max_points))
    n_disks = draw(st.integers(0, max_disks))
    if draw(st.booleans()):
        coords = draw(st.lists(st.integers(0, 24), min_size=2 * m, max_size=2 * m))
        points = 0.5 * np.array(coords, dtype=np.float64).reshape(m, 2)
        radius = 0.5 * draw(st.integers(0, 12))
    else:
        rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
        points = rng.uniform(0.0, 20.0, size=(m, 2))
        radius = draw(st.floats(0.5, 8.0))
    return points, n_disks, radius


def field_points(seed: int, m: int, width: float = 150.0) -> np.ndarray:
    return np.random.default_rng(seed).uniform(0.0, width, size=(m, 2))


# --- hand-checked cases ----------------------------------------------------------------------


def test_docstring_example():
    assert bound.max_coverage([[0.0, 0.0], [2.0, 0.0], [10.0, 0.0]], 1, 1.0) == 2


def test_boundary_counts_as_covered():
    # two points exactly 2 SR apart: one disk, centred between them, has both on its boundary
    assert bound.max_coverage([[0.0, 0.0], [10.0, 0.0]], 1, 5.0) == 2
    # just farther apart: one disk covers only one
    assert bound.max_coverage([[0.0, 0.0], [10.001, 0.0]], 1, 5.0) == 1
    # three points on a circle of radius 5 (a 3-4-5 triangle), no two at distance 10
    pts = [[5.0, 0.0], [-3.0, 4.0], [-3.0, -4.0]]
    assert bound.max_coverage(pts, 1, 5.0) == 3
    assert bound.max_coverage(pts, 1, 4.99) == 2


def test_unit_square_corners():
    square = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]]
    assert bound.max_coverage(square, 1, np.sqrt(0.5)) == 4
    assert bound.max_coverage(square, 1, 0.7) == 2
    assert bound.max_coverage(square, 1, 0.49) == 1
    assert bound.max_coverage(square, 2, 0.5) == 4


def test_chain_needs_one_disk_per_pair():
    # points 1 apart on a line, SR = 0.5: a disk holds two neighbours at most
    pts = np.stack([np.arange(9.0), np.zeros(9)], axis=1)
    curve = bound.coverage_curve(pts, 6, 0.5)
    np.testing.assert_array_equal(curve, [0, 2, 4, 6, 8, 9, 9])


def test_abstract_regression():
    # equal new points in two branch sets at an inner node: the search must keep one of them
    sets = undominated_nb(
        np.array([0b10101101, 0b1010001, 0b11010000, 0b11, 0b100010, 0b1100000], dtype=np.uint64)
    )
    assert best_coverage_nb(sets, 8, 3, 0, 8) == 8


def test_within_tolerance_of_the_boundary():
    # computed distance a hair above 2 SR (tangent circles after rounding): still one disk
    tol = bound.tolerance(np.array([[0.0, 0.0], [10.0, 0.0]]), 5.0)
    assert bound.max_coverage([[0.0, 0.0], [10.0 + tol / 4, 0.0]], 1, 5.0) == 2
    assert bound.max_coverage([[0.0, 0.0], [10.0 + 1e-6, 0.0]], 1, 5.0) == 1
    # and in a rotated frame, where nothing is exact
    c, s = np.cos(0.3), np.sin(0.3)
    pts = np.array([[3.3, 7.1], [3.3 + 10.0 * c, 7.1 + 10.0 * s]])
    assert bound.max_coverage(pts, 1, 5.0) == 2


def test_coincident_points():
    pts = np.array([[1.0, 1.0]] * 5 + [[50.0, 50.0]] * 3)
    assert bound.max_coverage(pts, 1, 0.0) == 5
    assert bound.max_coverage(pts, 2, 0.0) == 8


def test_empty_and_zero():
    assert bound.max_coverage(np.zeros((0, 2)), 3, 5.0) == 0
    assert bound.max_coverage(field_points(0, 10), 0, 5.0) == 0
    np.testing.assert_array_equal(bound.coverage_curve(np.zeros((0, 2)), 2, 1.0), [0, 0, 0])


# --- exactness against references ------------------------------------------------------------


@settings(max_examples=300, deadline=None)
@given(instances())
def test_matches_brute_force(instance):
    points, n_disks, radius = instance
    expected = brute_max_coverage(points, n_disks, radius)
    assert bound.max_coverage(points, n_disks, radius) == expected
    assert bound.max_coverage(points, n_disks, radius, decompose=False) == expected


@settings(max_examples=60, deadline=None)
@given(instances(max_points=16, max_disks=6))
def test_decomposition_and_milp_agree(instance):
    points, n_disks, radius = instance
    value = bound.max_coverage(points, n_disks, radius)
    assert bound.max_coverage(points, n_disks, radius, decompose=False) == value
    assert bound.max_coverage(points, n_disks, radius, method="milp") == value


@pytest.mark.parametrize("radius", [5.0, 10.0, 15.0, 20.0, 25.0])
def test_field_instances_agree_with_milp(radius):
    for seed in range(8):
        points = field_points(seed, 24)
        for n_disks in (3, 6, 12):
            value = bound.max_coverage(points, n_disks, radius)
            assert value == bound.max_coverage(points, n_disks, radius, method="milp")
            assert value == bound.max_coverage(points, n_disks, radius, decompose=False)


def test_hard_clustered_instances_agree_with_milp():
    # targets on a few segments (as on a road graph): large clusters, many ties in gain
    rng = np.random.default_rng(7)
    for _ in range(10):
        ends = rng.uniform(0.0, 150.0, size=(6, 2, 2))
        seg = rng.integers(0, 6, size=24)
        f = rng.uniform(0.0, 1.0, size=(24, 1))
        points = ends[seg, 0] + f * (ends[seg, 1] - ends[seg, 0])
        for radius, n_disks in ((10.0, 6), (15.0, 4), (15.0, 8)):
            value = bound.max_coverage(points, n_disks, radius)
            assert value == bound.max_coverage(points, n_disks, radius, method="milp")


@st.composite
def set_systems(draw):
    """Abstract set systems (not from disks): every point alone plus random sets, undominated."""
    n = draw(st.integers(1, 10))
    pairs = st.tuples(st.integers(0, (1 << n) - 1), st.integers(0, (1 << n) - 1))
    extra = [a & b for a, b in draw(st.lists(pairs, min_size=0, max_size=9))]  # sparse sets
    masks = np.array(extra + [1 << j for j in range(n)], dtype=np.uint64)
    return undominated_nb(masks), n


@settings(max_examples=400, deadline=None)
@given(set_systems(), st.integers(0, 5))
def test_branch_and_bound_on_abstract_set_systems(system, k):
    # sets with equal new points at inner nodes, overlaps without geometry: the search itself
    sets, n = system
    expected = max(
        bin(int(np.bitwise_or.reduce(np.array(c, dtype=np.uint64)))).count("1") if c else 0
        for c in itertools.combinations(sets.tolist(), min(k, len(sets)))
    )
    assert best_coverage_nb(sets, n, k, 0, n) == expected
    curve = np.zeros(k + 1, np.int64)
    cluster_curve_nb(sets, n, k, curve)
    assert curve[k] == expected


def test_branch_and_bound_random_set_systems():
    # many sparse random systems: hypothesis rarely builds the inner-node ties that these do
    rng = np.random.default_rng(0)
    for _ in range(2000):
        n = int(rng.integers(3, 11))
        dense = rng.integers(1, 1 << n, size=int(rng.integers(2, 10)))
        extra = [int(a) & int(rng.integers(1, 1 << n)) or int(a) for a in dense]
        sets = undominated_nb(np.array(extra + [1 << j for j in range(n)], dtype=np.uint64))
        for k in range(1, 5):
            expected = max(
                bin(int(np.bitwise_or.reduce(np.array(c, dtype=np.uint64)))).count("1")
                for c in itertools.combinations(sets.tolist(), min(k, len(sets)))
            )
            assert best_coverage_nb(sets, n, k, 0, n) == expected


@settings(max_examples=50, deadline=None)
@given(instances(max_points=12, max_disks=5))
def test_kernel_candidates_match_numpy_twin(instance):
    points, _, radius = instance
    tol = bound.tolerance(points, radius)
    if len(points) == 0:
        return
    masks = candidate_sets_nb(points, radius, tol)
    rows = bound._candidate_sets_np(points, radius, tol)
    as_masks = {int(sum(1 << j for j in np.flatnonzero(row))) for row in rows}
    assert {int(x) for x in masks} == as_masks
    # every point is in some set, and every set lies in one cluster
    union = 0
    for x in masks:
        union |= int(x)
    assert union == (1 << len(points)) - 1
    clusters = [int(c) for c in components_nb(masks, len(points))]
    for x in masks:
        assert sum(1 for c in clusters if int(x) & c) == 1


# --- properties ------------------------------------------------------------------------------


@settings(max_examples=100, deadline=None)
@given(instances(max_points=14, max_disks=5), st.integers(0, 2**32 - 1))
def test_never_below_any_placement(instance, seed):
    points, n_disks, radius = instance
    rng = np.random.default_rng(seed)
    value = bound.max_coverage(points, n_disks, radius)
    lo, hi = (points.min(axis=0) - radius, points.max(axis=0) + radius) if len(points) else (0, 1)
    for _ in range(20):
        centres = rng.uniform(lo, hi, size=(n_disks, 2))
        assert coverage(centres, points, radius) <= value
    # centres on the targets themselves
    if len(points) and n_disks:
        centres = points[rng.choice(len(points), size=min(n_disks, len(points)), replace=False)]
        assert coverage(centres, points, radius) <= value


def test_never_below_local_search():
    # a greedy + hill-climbing placement is a strong lower bound to beat
    for seed in range(20):
        rng = np.random.default_rng(seed)
        points = field_points(seed, 24)
        centres = points[rng.choice(24, size=12, replace=False)].copy()
        best = coverage(centres, points, 15.0)
        for _ in range(300):
            trial = centres + rng.uniform(-10, 10, size=centres.shape)
            score = coverage(trial, points, 15.0)
            if score >= best:
                centres, best = trial, score
        assert best <= bound.max_coverage(points, 12, 15.0)


@settings(max_examples=60, deadline=None)
@given(instances(max_points=20, max_disks=8))
def test_monotone_and_bounded(instance):
    points, n_disks, radius = instance
    m = len(points)
    curve = bound.coverage_curve(points, n_disks, radius)
    assert curve[0] == 0
    assert np.all(np.diff(curve) >= 0)
    assert np.all(curve <= m)
    for k in range(n_disks + 1):
        assert bound.max_coverage(points, k, radius) == curve[k]
    assert bound.max_coverage(points, n_disks, radius * 1.3 + 0.1) >= curve[n_disks]
    assert bound.max_coverage(points, m, radius) == m
    assert bound.max_coverage(points, m + 3, 0.0) == m


def test_monotone_in_radius_field():
    points = field_points(3, 24)
    values = [bound.max_coverage(points, 12, r) for r in np.linspace(0.0, 30.0, 31)]
    assert np.all(np.diff(values) >= 0)
    assert values[-1] == 24


# --- per-step bound ---------------------------------------------------------------------------


def trajectory(seed: int, n_steps: int, m: int = 24) -> np.ndarray:
    rng = np.random.default_rng(seed)
    start = rng.uniform(0.0, 150.0, size=(m, 2))
    steps = rng.normal(0.0, 0.5, size=(n_steps, m, 2))
    return np.clip(start + np.cumsum(steps, axis=0), 0.0, 150.0)


def test_coverage_bound_is_per_step_max():
    pos = trajectory(0, 40)
    out = bound.coverage_bound(pos, 12, 15.0)
    assert out.shape == (40,) and out.dtype == np.int64
    np.testing.assert_array_equal(out, [bound.max_coverage(p, 12, 15.0) for p in pos])
    assert bound.rho_bound(pos, 12, 15.0) == pytest.approx(out.mean() / 24)


def test_start_constraint_is_tighter_and_valid():
    rng = np.random.default_rng(1)
    pos = trajectory(1, 60)
    starts = rng.uniform(0.0, 150.0, size=(12, 2))
    plain = bound.coverage_bound(pos, 12, 10.0)
    tight = bound.coverage_bound(pos, 12, 10.0, observer_start=starts)
    assert np.all(tight <= plain)
    assert tight[0] < plain[0]
    # a fast enough observer reaches everything at once
    fast = bound.coverage_bound(pos, 12, 10.0, observer_start=starts, observer_speed=500.0)
    np.testing.assert_array_equal(fast, plain)
    # any feasible motion (speed <= 1 from the starts) stays under the bound
    obs = starts.copy()
    for t in range(pos.shape[0]):
        goal = pos[t, rng.choice(24, size=12)]
        step = goal - obs
        dist = np.linalg.norm(step, axis=1, keepdims=True)
        obs = obs + step * np.minimum(1.0, 1.0 / np.maximum(dist, 1e-12))
        assert coverage(obs, pos[t], 10.0) <= tight[t]


def test_more_than_64_points():
    # two groups far apart, each solved by the kernel: the sum of the parts
    a = field_points(5, 40, width=60.0)
    b = field_points(6, 40, width=60.0) + 200.0
    both = np.concatenate([a, b])
    curve = bound.coverage_curve(both, 6, 8.0)
    ca, cb = bound.coverage_curve(a, 6, 8.0), bound.coverage_curve(b, 6, 8.0)
    for k in range(7):
        assert curve[k] == max(ca[i] + cb[k - i] for i in range(k + 1))
    assert bound.max_coverage(both, 6, 8.0) == curve[6]
    # one cluster of 66 points in a chain (MILP path): a disk holds two neighbours
    chain = np.stack([np.arange(66.0), np.zeros(66)], axis=1)
    assert bound.max_coverage(chain, 10, 0.5) == 20
    pos = np.stack([chain, chain + 0.25])
    np.testing.assert_array_equal(bound.coverage_bound(pos, 10, 0.5), [20, 20])


def test_validation():
    with pytest.raises(ValueError, match="shape"):
        bound.max_coverage(np.zeros((3, 3)), 1, 1.0)
    with pytest.raises(ValueError, match="finite"):
        bound.max_coverage([[0.0, np.nan]], 1, 1.0)
    with pytest.raises(ValueError, match="n_disks"):
        bound.max_coverage([[0.0, 0.0]], -1, 1.0)
    with pytest.raises(ValueError, match="n_disks"):
        bound.max_coverage([[0.0, 0.0]], 1.5, 1.0)
    with pytest.raises(ValueError, match="radius"):
        bound.max_coverage([[0.0, 0.0]], 1, -1.0)
    with pytest.raises(ValueError, match="method"):
        bound.max_coverage([[0.0, 0.0]], 1, 1.0, method="greedy")
    with pytest.raises(ValueError, match="observer_start"):
        bound.coverage_bound(np.zeros((2, 3, 2)), 2, 1.0, observer_start=np.zeros((3, 2)))
    with pytest.raises(ValueError, match="T, M, 2"):
        bound.coverage_bound(np.zeros((3, 2)), 2, 1.0)
