"""Exact nearest items on a grid (``_kernels.nearest``): the ring searches pick what comparing
every item picks, ties and duplicates included."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from ctograph._kernels.nearest import (
    FEW_CANDIDATES,
    FEW_STRIDE,
    NEAREST_BRUTE,
    ONE_BRUTE,
    _select_few_nb,
    kth_smallest_nb,
    nearest_goals_nb,
    nearest_one_nb,
)


def _nearest_goals_brute(x, y, observers, max_moves):
    """The ``max_moves`` least squared distances, lower index first among equals, ascending."""
    rows = []
    for ox, oy in observers:
        d2 = (x - ox) * (x - ox) + (y - oy) * (y - oy)  # the kernel's expression, elementwise
        rows.append(np.sort(np.lexsort((np.arange(x.shape[0]), d2))[:max_moves]))
    return np.array(rows, np.int64).reshape(len(observers), max_moves)


@settings(max_examples=80, deadline=None)
@given(
    st.integers(1, 1200),
    st.integers(1, 300),
    st.sampled_from([0.0, 1.0, 150.0, 1e4]),
    st.integers(0, 2**32 - 1),
)
def test_nearest_one_is_the_nearest_lower_index_first(n, m, extent, seed):
    rng = np.random.default_rng(seed)
    items = rng.uniform(0, extent, (n, 2)).round(1)  # rounded: equal distances occur
    items[1::7] = items[0]  # coincident items
    points = rng.uniform(-0.2 * extent, 1.2 * extent, (m, 2)).round(1)  # some outside
    points[0] = items[0]
    out = np.full(m, -1, dtype=np.int64)
    nearest_one_nb(items, points, out)
    assert np.array_equal(out, _nearest_goals_brute(items[:, 0], items[:, 1], points, 1)[:, 0])


def test_items_in_a_line_and_far_points_take_the_grid_path_exactly():
    """A degenerate grid (every item on one horizontal line) and points far outside it."""
    n = ONE_BRUTE + 50
    items = np.column_stack([np.arange(n, dtype=np.float64), np.zeros(n)])
    points = np.array([[-1e6, 3.0], [0.5, 0.0], [n + 1e5, -7.0], [17.5, 1e3], [40.0, 0.0]])
    out = np.full(points.shape[0], -1, dtype=np.int64)
    nearest_one_nb(items, points, out)
    assert np.array_equal(out, _nearest_goals_brute(items[:, 0], items[:, 1], points, 1)[:, 0])
    assert out.tolist()[:2] == [0, 0]  # 0.5 is as near 0 as 1: the lower index


@settings(max_examples=80, deadline=None)
@given(
    st.integers(2, 1500),
    st.integers(1, 40),
    st.sampled_from([0.0, 1.0, 150.0, 1e4]),
    st.integers(0, 2**32 - 1),
)
def test_nearest_goals_are_the_nearest_lower_index_first(n, max_moves, extent, seed):
    """The ring search on a grid (beyond ``NEAREST_BRUTE`` goals) picks exactly what
    ranking every goal does, ties and duplicates included, observers inside or outside."""
    max_moves = min(max_moves, n - 1)
    rng = np.random.default_rng(seed)
    x = rng.uniform(0, extent, n).round(1)  # rounded: equal distances occur
    y = rng.uniform(0, extent, n).round(1)
    x[1::7], y[1::7] = x[0], y[0]
    observers = rng.uniform(-0.2 * extent, 1.2 * extent, (7, 2)).round(1)
    observers[0] = x[0], y[0]
    got = nearest_goals_nb(x, y, observers, max_moves)
    assert np.array_equal(got, _nearest_goals_brute(x, y, observers, max_moves))


@settings(max_examples=200, deadline=None)
@given(
    st.lists(
        st.one_of(
            st.sampled_from([0.0, 1.0, 2.0, np.inf, np.nan]),
            st.floats(-1e6, 1e6, allow_nan=False),
        ),
        min_size=1,
        max_size=60,
    ),
    st.data(),
)
def test_kth_smallest_is_what_np_partition_gives(values, data):
    values = np.array(values)
    k = data.draw(st.integers(0, values.shape[0] - 1))
    got = kth_smallest_nb(values, values.shape[0], k, np.empty(values.shape[0]))
    want = np.partition(values, k)[k]
    assert got == want or (np.isnan(got) and np.isnan(want))


@settings(max_examples=150, deadline=None)
@given(
    st.integers(2, NEAREST_BRUTE),
    st.integers(1, 40),
    st.booleans(),
    st.integers(0, 2**32 - 1),
)
def test_branch_free_selection_settles_without_ties_and_is_exact(n, max_moves, ties, seed):
    """The selection by a sampled cut (up to ``NEAREST_BRUTE`` goals) keeps the lexicographic
    first ``max_moves`` by (distance, index); with distinct distances it settles whenever
    its first cut takes in enough candidates and not too many, and where it gives up the
    caller's quickselect decides."""
    max_moves = min(max_moves, n - 1)
    rng = np.random.default_rng(seed)
    dist2 = rng.integers(0, 6, n).astype(float) if ties else rng.permutation(n) * 0.5
    out = np.full(max_moves, -1, dtype=np.int64)
    scratch = np.empty(n, np.int64), np.empty(n), np.empty(n, np.int64)
    settled = _select_few_nb(dist2, n, max_moves, out, *scratch)
    want = np.sort(np.lexsort((np.arange(n), dist2))[:max_moves])
    if settled:
        assert np.array_equal(out, want)
    sample = np.sort(dist2[::FEW_STRIDE])
    cut = sample[min(max_moves // FEW_STRIDE + 2, sample.shape[0]) - 1]
    if not ties and max_moves <= np.count_nonzero(dist2 <= cut) <= FEW_CANDIDATES:
        assert settled  # distinct distances, few enough candidates within the first cut
