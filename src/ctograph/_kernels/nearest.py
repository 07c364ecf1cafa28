"""Exact nearest items on a uniform grid (used by ``greedy-predictive`` and ``kmeans``).

:func:`bucket_nb` is the counting sort of items into grid cells;
:func:`nearest_goals_nb` finds, for each query point, its ``max_moves``
nearest items exactly (ties to the lower index) by searching square rings of
cells around it, so that its work is O(queries (max_moves + ring cells)) for
items spread over the field instead of O(queries items). Twin: the brute
force ranking it falls back to (and ``tests/test_greedy.py`` checks it against).
"""

import math

import numpy as np

from ctograph._kernels import inline, jit, leaf


@jit
def bucket_nb(keys, n_buckets):
    """Counting sort of items into buckets (grid cells).

    Parameters
    ----------
    keys : ndarray of shape (n,), int64
        Each item's bucket in [0, n_buckets), or -1 to leave it out.
    n_buckets : int

    Returns
    -------
    start : ndarray of shape (n_buckets + 1,), int64
        Bucket b's items are ``order[start[b]:start[b + 1]]``.
    order : ndarray of shape (items kept,), int64
        Item indices, bucket by bucket, each bucket's in ascending index order.
    """
    start = np.zeros(n_buckets + 1, dtype=np.int64)
    for i in range(keys.shape[0]):
        if keys[i] >= 0:
            start[keys[i] + 1] += 1
    for b in range(n_buckets):
        start[b + 1] += start[b]
    fill = start[:-1].copy()
    order = np.empty(start[n_buckets], dtype=np.int64)
    for i in range(keys.shape[0]):
        if keys[i] >= 0:
            order[fill[keys[i]]] = i
            fill[keys[i]] += 1
    return start, order


#: Most cells a side of a grid of items (here, and for ``greedy.close_pairs_nb``).
MAX_CELLS = 256
#: Up to this many goals, :func:`nearest_goals_nb` ranks every goal for every observer.
NEAREST_BRUTE = 256
#: Relative margin by which the ring search of :func:`nearest_goals_nb` must clear the cut
#: (far above the rounding error of a squared distance).
RING_MARGIN = 1e-9
#: Up to this many items, :func:`nearest_one_nb` compares every item with every point.
ONE_BRUTE = 96


@jit
def kth_smallest_nb(values, n, k, scratch):
    """The k-th smallest (0-based) of ``values[:n]``, 0 <= k < n: the value
    ``np.partition(values[:n], k)[k]`` gives (NaN ranks last), by a quickselect on
    ``scratch[:n]`` (a hand-written loop compiles in a fraction of the time
    ``np.partition`` takes)."""
    m = 0
    for i in range(n):
        if not np.isnan(values[i]):
            scratch[m] = values[i]
            m += 1
    if k >= m:
        return np.nan
    lo = 0
    hi = m - 1
    while lo < hi:
        pivot = scratch[(lo + hi) // 2]
        i = lo
        j = hi
        while i <= j:
            while scratch[i] < pivot:
                i += 1
            while scratch[j] > pivot:
                j -= 1
            if i <= j:
                scratch[i], scratch[j] = scratch[j], scratch[i]
                i += 1
                j -= 1
        if k <= j:
            hi = j
        elif k >= i:
            lo = i
        else:
            return scratch[k]
    return scratch[k]


@jit
def item_grid_nb(x, y):
    """The items (x[i], y[i]), all finite, bucketed on a grid over their bounding box.

    About 4 items a cell, at most ``MAX_CELLS`` a side. Returns ``(x_lo, y_lo,
    cell, nx, ny, start, order)``: the box's lower corner, the cell side (field
    units), the cells along x and y, and :func:`bucket_nb`'s offsets and items
    (cell ``gy * nx + gx``; each cell's items ascending).
    """
    n = x.shape[0]
    x_lo = x_hi = x[0]
    y_lo = y_hi = y[0]
    for i in range(1, n):  # by a loop: np.min and np.max compile a second each
        x_lo = min(x_lo, x[i])
        x_hi = max(x_hi, x[i])
        y_lo = min(y_lo, y[i])
        y_hi = max(y_hi, y[i])
    extent = max(x_hi - x_lo, y_hi - y_lo)
    side = min(MAX_CELLS, 1 + np.int64(math.sqrt(n / 4.0)))
    cell = extent / side
    if not cell > 0.0:
        cell = 1.0
    nx = np.int64(math.floor((x_hi - x_lo) / cell)) + 1
    ny = np.int64(math.floor((y_hi - y_lo) / cell)) + 1
    key = np.empty(n, dtype=np.int64)
    for i in range(n):
        gx = min(np.int64(math.floor((x[i] - x_lo) / cell)), nx - 1)
        gy = min(np.int64(math.floor((y[i] - y_lo) / cell)), ny - 1)
        key[i] = gy * nx + gx
    start, order = bucket_nb(key, nx * ny)
    return x_lo, y_lo, cell, nx, ny, start, order


@inline
def cell_of_nb(px, py, x_lo, y_lo, cell, nx, ny):
    """The grid cell of a finite point, clamped to the grid: an item in a cell r + 1 rings
    away from it is more than r cells away from the point along x or y."""
    cx0 = min(max(np.int64(math.floor((px - x_lo) / cell)), 0), nx - 1)
    cy0 = min(max(np.int64(math.floor((py - y_lo) / cell)), 0), ny - 1)
    return cx0, cy0


@inline
def covers_grid_nb(cx0, cy0, r, nx, ny):
    """Whether the rings 0 .. r around cell (cx0, cy0) hold every cell of the grid."""
    return cx0 - r <= 0 and cy0 - r <= 0 and cx0 + r >= nx - 1 and cy0 + r >= ny - 1


@inline
def ring_nb(start, order, nx, ny, cx0, cy0, r, found, n_found):
    """Append the items of the cells r rings around (cx0, cy0) to ``found[n_found:]``;
    returns the new count."""
    for yy in range(max(cy0 - r, 0), min(cy0 + r, ny - 1) + 1):
        if yy == cy0 - r or yy == cy0 + r:  # the ring's bottom or top row: all new
            lo = yy * nx + max(cx0 - r, 0)
            hi = yy * nx + min(cx0 + r, nx - 1) + 1
            for i in range(start[lo], start[hi]):
                found[n_found] = order[i]
                n_found += 1
            continue
        for xx in (cx0 - r, cx0 + r):  # a row inside: its left and right cells
            if 0 <= xx < nx:
                for i in range(start[yy * nx + xx], start[yy * nx + xx + 1]):
                    found[n_found] = order[i]
                    n_found += 1
    return n_found


@inline
def nearest_one_nb(items, points, out):
    """Each point's nearest item (ties to the lower index), exactly, into ``out``.

    The item of least squared distance ``(px - items[i, 0])**2 + (py - items[i, 1])**2``,
    the first of equals; a point at NaN distance from every item gets item 0.
    Up to ``ONE_BRUTE`` items (or with one not finite) every item is
    compared; beyond, the ring search of :func:`nearest_goals_nb` on the grid
    of :func:`item_grid_nb`: O(points + items) for items spread over the
    field instead of O(points items).

    Parameters
    ----------
    items : ndarray of shape (K, 2), float64
        The items, field units, K >= 1.
    points : ndarray of shape (M, 2), float64
        The query points, field units.
    out : ndarray of shape (M,), int64
        Written: each point's item.
    """
    n_items = items.shape[0]
    grid = n_items > ONE_BRUTE
    if grid:
        for i in range(n_items):
            if not (math.isfinite(items[i, 0]) and math.isfinite(items[i, 1])):
                grid = False
    if grid:
        _nearest_one_grid_nb(items, points, out)
        return
    for j in range(points.shape[0]):
        out[j] = _nearest_one_brute_nb(items, points[j, 0], points[j, 1])


@inline
def _nearest_one_brute_nb(items, px, py):
    """The item nearest (px, py), the first of equals, by comparing every item (item 0 if
    every distance is NaN)."""
    best = 0
    best_d = np.inf
    for i in range(items.shape[0]):
        dx = px - items[i, 0]
        dy = py - items[i, 1]
        d = dx * dx + dy * dy
        if d < best_d:
            best_d = d
            best = i
    return best


@jit
def _nearest_one_grid_nb(items, points, out):
    """:func:`nearest_one_nb` by the ring search, for finite items."""
    x = items[:, 0]
    y = items[:, 1]
    x_lo, y_lo, cell, nx, ny, start, order = item_grid_nb(x, y)
    found = np.empty(items.shape[0], dtype=np.int64)
    for j in range(points.shape[0]):
        px = points[j, 0]
        py = points[j, 1]
        if not (math.isfinite(px) and math.isfinite(py)):
            out[j] = _nearest_one_brute_nb(items, px, py)
            continue
        best = 0
        best_d = np.inf
        cx0, cy0 = cell_of_nb(px, py, x_lo, y_lo, cell, nx, ny)
        r = 0
        while True:
            n_found = ring_nb(start, order, nx, ny, cx0, cy0, r, found, 0)
            for f in range(n_found):
                i = found[f]
                dx = px - x[i]
                dy = py - y[i]
                d = dx * dx + dy * dy
                if d < best_d or (d == best_d and i < best):
                    best_d = d
                    best = i
            reach = r * cell
            if covers_grid_nb(cx0, cy0, r, nx, ny) or best_d < reach * reach * (1.0 - RING_MARGIN):
                break
            r += 1
        out[j] = best


@jit
def _select_nearest_nb(dist2, index, n, max_moves, out, scratch):
    """The ``max_moves`` of the n items ``index[:n]`` (ascending) of least ``dist2[:n]``:
    all below the ``max_moves``-th smallest, and at it the first ones; written ascending
    into ``out[:max_moves]``. Returns that smallest squared distance (the cut)."""
    cut = kth_smallest_nb(dist2, n, max_moves - 1, scratch)
    at_cut = max_moves
    for i in range(n):
        if dist2[i] < cut:
            at_cut -= 1
    m = 0
    for i in range(n):
        if dist2[i] < cut:
            out[m] = index[i]
            m += 1
        elif dist2[i] == cut and at_cut > 0:
            out[m] = index[i]
            m += 1
            at_cut -= 1
    return cut


#: :func:`_select_few_nb` samples every this many goals for its first cut.
FEW_STRIDE = 4
#: ... and ranks by counting up to this many candidates (a square of compares).
FEW_CANDIDATES = 64


@leaf
def _select_few_nb(dist2, n, max_moves, out, candidates, candidate_dist2, rank):
    """:func:`_select_nearest_nb` over ``dist2[:n]`` (every goal, finite), without branches
    that depend on the distances, for a few hundred goals at most; False if it cannot
    settle (then ``out`` is to be ignored).

    The quickselect of :func:`_select_nearest_nb` mispredicts about every other comparison,
    and on the base world (about 120 goals, 16 kept) cost 1.7 us an observer; this costs
    0.5. A cut t is taken from a strided sample of the distances, as the value with at
    most ``max_moves / FEW_STRIDE + 1`` smaller ones there (raised while fewer than
    ``max_moves`` goals are within it); the goals with ``dist2 <= t``, which include every
    goal kept, are compacted in index order, and each is kept if fewer than ``max_moves``
    candidates are nearer. That gives ``max_moves`` goals unless distances tie at the
    cut, where this returns False and the caller ranks them as before. ``candidates``,
    ``candidate_dist2`` and ``rank`` are scratch of n entries.
    """
    n_sample = (n + FEW_STRIDE - 1) // FEW_STRIDE
    for s in range(n_sample):
        v = dist2[s * FEW_STRIDE]
        r = 0
        for s2 in range(n_sample):
            r += dist2[s2 * FEW_STRIDE] < v
        rank[s] = r
    j = min(max_moves // FEW_STRIDE + 2, n_sample) - 1
    while True:
        cut = 0.0
        for s in range(n_sample):
            if rank[s] <= j:
                cut = max(cut, dist2[s * FEW_STRIDE])
        m = 0
        for c in range(n):  # compaction: each goal written, kept if within the cut
            candidates[m] = c
            candidate_dist2[m] = dist2[c]
            m += dist2[c] <= cut
        if m >= max_moves or j >= n_sample - 1:
            break
        j += 2
    if m < max_moves or m > FEW_CANDIDATES:
        return False
    kept = 0
    for i in range(m):  # compaction in place (kept <= i): the distances stay as they are
        v = candidate_dist2[i]
        nearer = 0
        for i2 in range(m):
            nearer += candidate_dist2[i2] < v
        candidates[kept] = candidates[i]
        kept += nearer < max_moves
    if kept != max_moves:
        return False
    for i in range(max_moves):
        out[i] = candidates[i]
    return True


@jit
def nearest_goals_nb(x, y, observers, max_moves):
    """Each observer's ``max_moves`` nearest goals (ties to the lower index), exactly.

    The ranking is by the squared distance from the observer to the goal's
    first destination (x[c], y[c]); where several share the ``max_moves``-th
    smallest distance, the lower indices are taken. Up to
    ``NEAREST_BRUTE`` goals every goal is ranked; beyond, the goals are
    bucketed on a grid (about 4 a cell, at most ``MAX_CELLS`` a side) and
    the cells are searched in square rings around the observer's cell until
    the cut is nearer than any cell not yet searched: O(N (max_moves + ring
    cells)) for goals spread over the field instead of O(N n_goal).

    Parameters
    ----------
    x, y : ndarray of shape (G,), float64
        Goals' first destinations, field units, G > max_moves >= 1.
    observers : ndarray of shape (N, 2), float64
        Observer positions, field units.
    max_moves : int
        Goals kept per observer.

    Returns
    -------
    ndarray of shape (N, max_moves), int64
        Each observer's goals, ascending.
    """
    n_goal = x.shape[0]
    n_obs = observers.shape[0]
    out = np.empty((n_obs, max_moves), dtype=np.int64)
    dist2 = np.empty(n_goal)
    scratch = np.empty(n_goal)
    index = np.empty(n_goal, dtype=np.int64)
    rank = np.empty(n_goal, dtype=np.int64)
    finite = True
    for c in range(n_goal):
        if not (math.isfinite(x[c]) and math.isfinite(y[c])):
            finite = False
    if n_goal <= NEAREST_BRUTE or not finite:
        for k in range(n_obs):
            for c in range(n_goal):
                dx = x[c] - observers[k, 0]
                dy = y[c] - observers[k, 1]
                dist2[c] = dx * dx + dy * dy
            if finite and _select_few_nb(dist2, n_goal, max_moves, out[k], index, scratch, rank):
                continue
            for c in range(n_goal):
                index[c] = c
            _select_nearest_nb(dist2, index, n_goal, max_moves, out[k], scratch)
        return out
    x_lo, y_lo, cell, nx, ny, start, order = item_grid_nb(x, y)
    found = np.empty(n_goal, dtype=np.int64)
    for k in range(n_obs):
        ox = observers[k, 0]
        oy = observers[k, 1]
        if not (math.isfinite(ox) and math.isfinite(oy)):
            for c in range(n_goal):
                index[c] = c
                dx = x[c] - ox
                dy = y[c] - oy
                dist2[c] = dx * dx + dy * dy
            _select_nearest_nb(dist2, index, n_goal, max_moves, out[k], scratch)
            continue
        cx0, cy0 = cell_of_nb(ox, oy, x_lo, y_lo, cell, nx, ny)
        n_found = 0
        r = 0
        while True:
            n_found = ring_nb(start, order, nx, ny, cx0, cy0, r, found, n_found)
            everything = covers_grid_nb(cx0, cy0, r, nx, ny)
            if n_found >= max_moves:
                reach = r * cell
                for i in range(n_found):
                    dx = x[found[i]] - ox
                    dy = y[found[i]] - oy
                    dist2[i] = dx * dx + dy * dy
                cut = kth_smallest_nb(dist2, n_found, max_moves - 1, scratch)
                if everything or cut < reach * reach * (1.0 - RING_MARGIN):
                    break
            elif everything:
                break
            r += 1
        found[:n_found].sort()
        for i in range(n_found):
            dx = x[found[i]] - ox
            dy = y[found[i]] - oy
            dist2[i] = dx * dx + dy * dy
        _select_nearest_nb(dist2, found, n_found, max_moves, out[k], scratch)
    return out
