"""Candidate scoring (``_kernels/score.py``): the compiled kernel against its NumPy reference."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.distance import pdist

from ctograph import metric
from ctograph._kernels.score import (
    packed_first,
    score_nb,
    scores_np,
    select_nb,
    select_np,
    select_workspace,
    spreads_np,
    strided_first,
)
from ctograph._kernels.spread import spread_nb


def _select_nb(cand, base, pts, w, first, counts, sr, ties, unit):
    n_f, n_i = select_workspace(base.shape[0], counts.shape[0], pts.shape[0])
    # scratch full of garbage: the kernel must not rely on it being zeroed
    work_f = np.full(n_f, np.nan)
    work_i = np.full(n_i, -7, dtype=np.int64)
    return select_nb(cand, base, pts, w, first, counts, sr, ties, unit, work_f, work_i)


def _random_case(rng, lattice=False, unit=None):
    """Random candidates around a base, grouped weighted points; optionally on a lattice (ties).

    The groups are stored either padded to a fixed stride (nan rows between
    them) or packed one after another.
    """
    n = int(rng.integers(1, 7))
    m = int(rng.integers(1, 9))
    c = int(rng.integers(0, 25))
    stride = int(rng.integers(1, 4))
    width = 40.0
    base = rng.uniform(0, width, (n, 2))
    cand = np.clip(base[None] + rng.uniform(-8, 8, (c, n, 2)), 0, width)
    counts = rng.integers(1, stride + 1, m).astype(np.int64)
    if rng.random() < 0.5:
        first = strided_first(m, stride)
        pts = rng.uniform(0, width, (m * stride, 2))
        pts[np.arange(m * stride) % stride >= np.repeat(counts, stride)] = np.nan  # padding rows
    else:
        first = packed_first(counts)
        pts = rng.uniform(0, width, (int(counts.sum()), 2))
    if lattice:  # integer coordinates: many exact ties and points exactly at SR
        base, cand, pts = np.round(base), np.round(cand), np.round(pts)
    if unit is None:
        unit = bool(rng.random() < 0.5)
    rows = pts.shape[0]
    w = np.ones(rows) if unit else rng.choice([0.125, 0.25, 0.5, 1 / 3, 0.1, 0.7], rows)
    sr = float(rng.choice([3.0, 5.0, 10.0]))
    return cand, base, pts, w, first, counts, sr, unit


def test_score_is_the_count_of_observed_targets():
    rng = np.random.default_rng(1)
    for _ in range(200):
        n, m = rng.integers(1, 8, 2)
        config = rng.uniform(0, 50, (n, 2))
        pts = rng.uniform(0, 50, (m, 2))
        ones, counts = np.ones(m), np.ones(m, dtype=np.int64)
        expected = metric.count_np(config, pts, 9.0)
        first = strided_first(m, 1)
        assert score_nb(config, pts, ones, first, counts, 9.0) == expected
        assert scores_np(config[None], pts, ones, first, counts, 9.0)[0] == expected


def test_score_counts_a_point_exactly_at_the_sensor_range():
    config = np.array([[0.0, 0.0]])
    pts = np.array([[3.0, 4.0], [3.0, 4.000001]])
    ones = np.ones(2, dtype=np.int64)
    assert score_nb(config, pts, np.ones(2), strided_first(2, 1), ones, 5.0) == 1.0


def test_expected_score_sums_probabilities_of_covered_points():
    config = np.array([[0.0, 0.0]])
    # target 0: two points, one covered (p = 0.25); target 1: one point, covered (p = 1)
    pts = np.array([[1.0, 0.0], [50.0, 0.0], [0.0, 2.0], [np.nan, np.nan]])
    w = np.array([0.25, 0.75, 1.0, 0.0])
    counts = np.array([2, 1])
    first = np.array([0, 2])
    assert score_nb(config, pts, w, first, counts, 5.0) == 1.25
    assert scores_np(config[None], pts, w, first, counts, 5.0)[0] == 1.25


def test_spread_is_the_sum_of_pairwise_distances():
    rng = np.random.default_rng(2)
    configs = rng.uniform(0, 100, (50, 7, 2))
    ref = np.array([pdist(c).sum() for c in configs])
    nb = np.array([spread_nb(c) for c in configs])
    assert np.array_equal(nb, spreads_np(configs))
    assert np.allclose(nb, ref, rtol=1e-12)
    assert spread_nb(configs[0, :1]) == 0.0 and spreads_np(configs[:, :1]).tolist() == [0.0] * 50


@settings(max_examples=300, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), lattice=st.booleans(), ties=st.booleans())
def test_kernel_selects_exactly_as_the_reference(seed, lattice, ties):
    rng = np.random.default_rng(seed)
    cand, base, pts, w, first, counts, sr, unit = _random_case(rng, lattice)
    got = _select_nb(cand, base, pts, w, first, counts, sr, ties, unit)
    want = select_np(cand, base, pts, w, first, counts, sr, ties)
    assert got[0] == want[0]
    assert got[1] == want[1] and got[2] == want[2]


def test_unit_flag_changes_nothing_but_speed():
    rng = np.random.default_rng(3)
    for _ in range(300):
        cand, base, pts, w, first, counts, sr, _ = _random_case(rng, lattice=True, unit=True)
        a = _select_nb(cand, base, pts, w, first, counts, sr, True, True)
        b = _select_nb(cand, base, pts, w, first, counts, sr, True, False)
        assert a == b


def test_the_rule_by_hand():
    base = np.array([[0.0, 0.0], [1.0, 0.0]])
    pts = np.array([[20.0, 0.0]])
    one = (np.ones(1), strided_first(1, 1), np.ones(1, dtype=np.int64), 15.0)
    reach = np.array([[[0.0, 0.0], [5.0, 0.0]]])  # covers the target exactly at SR
    tie_wider = np.array([[[0.0, 0.0], [2.0, 0.0]]])  # same score, more spread
    tie_narrower = np.array([[[0.5, 0.0], [1.0, 0.0]]])
    # a strict improvement wins, even after a wider tie
    cands = np.concatenate([tie_wider, reach, reach])
    assert _select_nb(cands, base, pts, *one, True, True) == (1, 0.0, 1.0)
    assert select_np(cands, base, pts, *one, True) == (1, 0.0, 1.0)
    # only ties: the widest wins if wider than the base, but never for hc
    cands = np.concatenate([tie_narrower, tie_wider, tie_wider])
    assert _select_nb(cands, base, pts, *one, True, True)[0] == 1
    assert _select_nb(cands, base, pts, *one, False, True)[0] == -1
    assert _select_nb(tie_narrower, base, pts, *one, True, True)[0] == -1
    # no candidates at all
    assert _select_nb(np.empty((0, 2, 2)), base, pts, *one, True, True)[0] == -1


def test_points_exactly_at_the_reach_bounds_are_classified_safely():
    # candidates move observer 0 by exactly (3, 4) = 5 units; points at SR +- 5 of the base
    sr = 10.0
    base = np.array([[0.0, 0.0]])
    cand = np.array([[[3.0, 4.0]], [[-3.0, -4.0]]])
    # |b - x| = 10, 10, 15 (= SR + reach), 5 (= SR - reach)
    pts = np.array([[6.0, 8.0], [-6.0, -8.0], [9.0, 12.0], [3.0, 4.0]])
    w = np.ones(4)
    counts = np.ones(4, dtype=np.int64)
    for ties in (False, True):
        want = select_np(cand, base, pts, w, strided_first(4, 1), counts, sr, ties)
        assert _select_nb(cand, base, pts, w, strided_first(4, 1), counts, sr, ties, True) == want
    s = scores_np(cand, pts, w, strided_first(4, 1), counts, sr)
    # (9, 12) is exactly SR from (3, 4); (3, 4) exactly SR from (-3, -4)
    assert s.tolist() == [3.0, 2.0]


@pytest.mark.parametrize("unit", [True, False])
def test_larger_problem_with_many_candidates(unit):
    rng = np.random.default_rng(4)
    for _ in range(20):
        n, m, stride, c = 12, 24, 8, 100
        base = rng.uniform(0, 150, (n, 2))
        cand = np.clip(base[None] + rng.uniform(-10, 10, (c, n, 2)), 0, 150)
        pts = rng.uniform(0, 150, (m * stride, 2))
        counts = rng.integers(1, stride + 1, m).astype(np.int64)
        w = np.ones(m * stride) if unit else rng.dirichlet(np.ones(stride), m).ravel()
        first = strided_first(m, stride)
        got = _select_nb(cand, base, pts, w, first, counts, 15.0, True, unit)
        assert got == select_np(cand, base, pts, w, first, counts, 15.0, True)


@pytest.mark.parametrize("unit", [True, False])
def test_many_unsure_points_are_ordered_by_the_merge_sort_path(unit):
    """Hundreds of points near the sensor rings: more than SMALL_SORT unsure points."""
    from ctograph._kernels.score import SMALL_SORT

    rng = np.random.default_rng(5)
    for _ in range(10):
        n, m, c, sr = 6, 600, 60, 10.0
        base = rng.uniform(20, 80, (n, 2))
        cand = base[None] + rng.uniform(-3, 3, (c, n, 2))
        # points on rings of radius SR +- 3 around the observers: all unsure
        k = rng.integers(0, n, m)
        angle = rng.uniform(0, 2 * np.pi, m)
        radius = sr + rng.uniform(-3, 3, m)
        pts = base[k] + radius[:, None] * np.c_[np.cos(angle), np.sin(angle)]
        counts = np.ones(m, dtype=np.int64)
        w = np.ones(m) if unit else rng.choice([0.25, 0.5, 1 / 3, 0.1], m)
        first = strided_first(m, 1)
        got = _select_nb(cand, base, pts, w, first, counts, sr, True, unit)
        assert got == select_np(cand, base, pts, w, first, counts, sr, True)
    assert m > 10 * SMALL_SORT
