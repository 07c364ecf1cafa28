"""The spread tie-break (``_kernels/spread.py``): its bounds hold, its choice is the reference's."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from ctograph._kernels.score import (
    select_nb,
    select_np,
    select_workspace,
    strided_first,
    tie_counters,
)
from ctograph._kernels.spread import (
    DIRECT,
    double_bounds_nb,
    fast_bounds_nb,
    spread_bounds_nb,
    spread_nb,
    tie_setup_nb,
    tie_workspace,
)

#: One target far outside the field: every candidate scores 0, as the base, so all tie.
FAR = (np.array([[-1e7, -1e7]]), np.ones(1), strided_first(1, 1), np.ones(1, dtype=np.int64))


def _reach(cand, base):
    """The reaches as the scorer measures them: per coordinate maxima, then their norm."""
    m = np.abs(cand - base[None]).max(axis=0) if cand.shape[0] else np.zeros_like(base)
    return np.hypot(m[:, 0], m[:, 1])


def _select(cand, base, pts=FAR, sr=15.0):
    points, w, first, counts = pts
    n_f, n_i = select_workspace(base.shape[0], counts.shape[0], points.shape[0])
    work_f = np.full(n_f, np.nan)
    work_i = np.full(n_i, -7, dtype=np.int64)
    got = select_nb(cand, base, points, w, first, counts, sr, True, True, work_f, work_i)
    stats = tie_counters(work_i)
    return got, stats


def _moves(rng, n, c, width, delta, mode, coincide=True):
    base = rng.uniform(0, width, (n, 2))
    if coincide and rng.random() < 0.3 and n > 1:  # coincident observers
        base[rng.integers(0, n, n // 2 + 1)] = base[0]
    step = rng.uniform(-delta, delta, (c, n, 2))
    if mode == "single":
        mask = np.zeros((c, n, 1))
        mask[np.arange(c), np.arange(c) % n] = 1.0
        step = step * mask
    elif mode == "some":
        step = step * (rng.random((c, n, 1)) < 0.3)
    return base, np.clip(base[None] + step, 0, width)


@settings(max_examples=300, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    n=st.integers(1, 40),
    width=st.sampled_from([1.0, 150.0, 5000.0, 1e6]),
    delta=st.sampled_from([1e-9, 0.01, 1.0, 10.0, 200.0]),
    mode=st.sampled_from(["joint", "single", "some"]),
    lattice=st.booleans(),
)
def test_bounds_hold_the_fixed_order_sum(seed, n, width, delta, mode, lattice):
    rng = np.random.default_rng(seed)
    base, cand = _moves(rng, n, 12, width, delta, mode)
    if lattice:
        base, cand = np.round(base), np.round(cand)
    tie_f = np.full(tie_workspace(n)[0], np.nan)
    tie_setup_nb(base, _reach(cand, base), tie_f)
    spread0 = spread_nb(base)
    for c in cand:
        exact = spread_nb(c)
        lo, hi = spread_bounds_nb(c, base, spread0, tie_f)
        assert lo <= exact <= hi
        lo, hi = fast_bounds_nb(c, tie_f)
        assert lo <= exact <= hi
        lo, hi = double_bounds_nb(c, tie_f)
        assert lo <= exact <= hi


def _adversarial(rng, n, c):
    """Candidates whose spreads tie exactly or within rounding of each other and the base.

    Permutations of the base (the same distances summed in another order),
    copies of it and of each other, mirror images, moves of one ulp, and
    small joint moves, in random order.
    """
    base = np.round(rng.uniform(0, 20, (n, 2)), int(rng.integers(0, 3)))
    if rng.random() < 0.3 and n > 1:
        base[1] = base[0]
    kinds = []
    for _ in range(c):
        kind = rng.integers(0, 6)
        if kind == 0:
            x = base[rng.permutation(n)]
        elif kind == 1:
            x = base.copy()
        elif kind == 2:
            x = np.c_[20.0 - base[:, 0], base[:, 1]][rng.permutation(n)]
        elif kind == 3:
            x = np.nextafter(base, rng.choice([-np.inf, np.inf], base.shape))
        elif kind == 4 and kinds:
            x = kinds[int(rng.integers(0, len(kinds)))].copy()
        else:
            x = base + rng.uniform(-0.5, 0.5, base.shape)
        kinds.append(x)
    return np.array(kinds).reshape(c, n, 2), base


@settings(max_examples=300, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    n=st.one_of(st.integers(1, 12), st.integers(DIRECT - 2, DIRECT + 16)),
    c=st.integers(0, 30),
)
def test_adversarial_ties_are_chosen_as_the_reference_chooses(seed, n, c):
    rng = np.random.default_rng(seed)
    cand, base = _adversarial(rng, n, c)
    got, stats = _select(cand, base)
    assert got == select_np(cand, base, *FAR, 15.0, True)
    assert stats["tied"] == c
    assert stats["decided_by_bounds"] <= stats["tied"]


@settings(max_examples=200, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    n=st.one_of(st.integers(1, 12), st.integers(DIRECT - 2, 80)),
    width=st.sampled_from([40.0, 150.0, 3000.0]),
    mode=st.sampled_from(["joint", "single", "some"]),
)
def test_random_ties_are_chosen_as_the_reference_chooses(seed, n, width, mode):
    rng = np.random.default_rng(seed)
    base, cand = _moves(rng, n, int(rng.integers(1, 40)), width, 10.0, mode)
    pts = rng.uniform(0, width, (8, 2))
    weighted = (pts, np.ones(8), strided_first(8, 1), np.ones(8, dtype=np.int64))
    for case in (FAR, weighted):
        assert _select(cand, base, case)[0] == select_np(cand, base, *case, 15.0, True)


def test_permutations_of_the_base_go_to_the_exact_sum():
    """Equal spreads but for the order of summation: only the fixed-order sum can tell."""
    rng = np.random.default_rng(7)
    for n in (9, DIRECT + 8):
        base = rng.uniform(0, 150, (n, 2))
        cand = np.array([base[rng.permutation(n)] for _ in range(40)])
        exact = np.array([spread_nb(c) for c in cand])
        assert len(set(exact.tolist()) | {spread_nb(base)}) > 1  # they differ at rounding level
        got, stats = _select(cand, base)
        assert got == select_np(cand, base, *FAR, 15.0, True)
        assert stats["exact_sums"] > 0
        assert (stats["fast_sums"] > 0) == (n >= DIRECT)


def test_one_and_two_observers():
    base = np.array([[10.0, 10.0]])
    cand = np.array([[[12.0, 10.0]], [[10.0, 10.0]]])
    got, stats = _select(cand, base)
    assert got == (-1, 0.0, 0.0) == select_np(cand, base, *FAR, 15.0, True)  # N = 1: spread 0
    assert stats["tied"] == 2
    base = np.array([[10.0, 10.0], [10.0, 10.0]])  # coincident
    cand = np.array([[[10.0, 10.0], [10.0, 10.0]], [[9.0, 10.0], [11.0, 10.0]],
                     [[11.0, 10.0], [9.0, 10.0]], [[10.0, 13.0], [10.0, 10.0]]])  # fmt: skip
    got, _ = _select(cand, base)
    assert got == (3, 0.0, 0.0) == select_np(cand, base, *FAR, 15.0, True)


def test_bounds_decide_when_observers_are_far_apart_or_move_alone():
    rng = np.random.default_rng(8)
    for mode in ("joint", "single"):
        base, cand = _moves(rng, 60, 100, 3000.0, 10.0, mode, coincide=False)
        got, stats = _select(cand, base)
        assert got == select_np(cand, base, *FAR, 15.0, True)
        assert stats["tied"] == 100
        assert stats["decided_by_bounds"] >= 80


def test_setup_coefficients_match_a_numpy_reference():
    rng = np.random.default_rng(9)
    for n, width in ((1, 10.0), (2, 10.0), (7, 150.0), (40, 150.0), (40, 3000.0)):
        base = rng.uniform(0, width, (n, 2))
        if n > 2:
            base[2] = base[1]  # a coincident pair
        reach = rng.uniform(0, 14, n)
        tie_f = np.full(tie_workspace(n)[0], np.nan)
        tie_setup_nb(base, reach, tie_f)
        gx, gy, h, t, row = tie_f[: 5 * n].reshape(5, n)
        diff = base[:, None] - base[None]  # (k, l, 2)
        d = np.hypot(diff[..., 0], diff[..., 1])
        unit = np.divide(diff, d[..., None], out=np.zeros_like(diff), where=d[..., None] > 0)
        np.testing.assert_allclose(gx, unit[..., 0].sum(axis=1), rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(gy, unit[..., 1].sum(axis=1), rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(row, d.sum(axis=1), rtol=1e-12)
        rho = reach * (1 + 1e-9)
        span = rho[:, None] + rho[None]
        gap = d * (1 - 1e-9) - span
        quad = (gap > 0) & (rho[:, None] ** 2 + rho[None] ** 2 < 2 * span * gap)
        np.fill_diagonal(quad, False)
        off = ~np.eye(n, dtype=bool)
        inv_gap = np.divide(1.0, gap, out=np.zeros_like(gap), where=quad)
        np.testing.assert_allclose(h, inv_gap.sum(axis=1), rtol=1e-12)
        assert np.array_equal(t, (off & ~quad).sum(axis=1).astype(float))
