"""Exact nearest items on a grid (``_kernels.nearest``): the ring search picks what comparing
every item picks, ties and duplicates included."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from ctograph._kernels.nearest import ONE_BRUTE, nearest_one_nb


def _nearest_brute(items, points):
    """The definition: least squared distance, the first of equals."""
    dx = points[:, None, 0] - items[None, :, 0]
    dy = points[:, None, 1] - items[None, :, 1]
    return np.argmin(dx * dx + dy * dy, axis=1).astype(np.int64)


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
    assert np.array_equal(out, _nearest_brute(items, points))


def test_items_in_a_line_and_far_points_take_the_grid_path_exactly():
    """A degenerate grid (every item on one horizontal line) and points far outside it."""
    n = ONE_BRUTE + 50
    items = np.column_stack([np.arange(n, dtype=np.float64), np.zeros(n)])
    points = np.array([[-1e6, 3.0], [0.5, 0.0], [n + 1e5, -7.0], [17.5, 1e3], [40.0, 0.0]])
    out = np.full(points.shape[0], -1, dtype=np.int64)
    nearest_one_nb(items, points, out)
    assert np.array_equal(out, _nearest_brute(items, points))
    assert out.tolist()[:2] == [0, 0]  # 0.5 is as near 0 as 1: the lower index
