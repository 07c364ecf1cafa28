"""Compiled coverage counting (twin of ``metric.count_np``).

A point is covered when it lies within the sensor range SR of at least one
observer: ``dx*dx + dy*dy <= SR*SR`` with ``dx = observer_x - point_x``, the
same floating-point operations in every kernel here and in the NumPy twin, so
every strategy gives the same count. Three strategies, one answer:

- :func:`count_nb`: for each point, the observers in order until one covers
  it. Best when N is large but M small, or when nearly every point is
  covered (the first observers usually hit).
- :func:`count_split_nb`: observers copied to separate x and y arrays
  (:func:`split_nb`) and tested without a branch, so the inner loop is
  vectorised. Best for small and moderate N (the paper's N = 12; up to
  ``SPLIT_MAX_OBSERVERS``): every point costs N tests, but 8 per instruction.
- :func:`count_grid_nb`: a uniform grid of square cells no smaller than SR
  (:func:`grid_shape_nb`, :func:`grid_build_nb`); an observer within SR of a
  point lies in the point's cell or one of its 8 neighbours, so only those
  are tested. O(N + cells) to build, then a few tests per point whatever N:
  best for large N and M (by 5x and more when coverage is sparse).

:func:`counter_nb` picks one by (N, M) (:func:`strategy_nb`) and allocates its
scratch; :func:`count_with_nb` counts with it. The NumPy references of the grid
(:func:`grid_np`, :func:`count_grid_np`) sit at the end.
"""

import math
from typing import NamedTuple

import numpy as np

from ctograph._kernels import inline, jit

#: Strategies of :func:`strategy_nb`.
SCAN = 0
SPLIT = 1
GRID = 2

#: Up to this many observers the branch-free scan (:func:`count_split_nb`) is used: it costs
#: about 3 ns + 0.18 ns per observer per point on the benchmark machine, with no branch to
#: mispredict, while a grid lookup costs 15-40 ns per point (see docs/performance.md).
SPLIT_MAX_OBSERVERS = 128
#: The grid is used for more observers than ``SPLIT_MAX_OBSERVERS`` if M is at least this.
GRID_MIN_POINTS = 32
#: Cells are this much larger than SR, relatively: far above rounding error, so that an
#: observer the distance test accepts is never two cells away from the point.
CELL_MARGIN = 1e-6


@inline
def seen_nb(observers, x, y, r2):
    """Whether the point (x, y) is within sqrt(``r2``) of some observer (the first one found)."""
    for k in range(observers.shape[0]):
        dx = observers[k, 0] - x
        dy = observers[k, 1] - y
        if dx * dx + dy * dy <= r2:
            return True
    return False


@jit
def covered_nb(observers, points, sensor_range, out):
    """Write into boolean ``out`` (M,) whether each point is within SR of an observer."""
    r2 = sensor_range * sensor_range
    for j in range(points.shape[0]):
        out[j] = seen_nb(observers, points[j, 0], points[j, 1], r2)


@jit
def count_nb(observers, points, sensor_range):
    """Number of points within ``sensor_range`` of at least one observer (docs/model.md §5).

    Parameters
    ----------
    observers : ndarray of shape (N, 2), float64
        Observer positions, field units.
    points : ndarray of shape (M, 2), float64
        Target positions, field units.
    sensor_range : float
        SR, field units.

    Returns
    -------
    int64
        The count, in [0, M].
    """
    r2 = sensor_range * sensor_range
    n = 0
    for j in range(points.shape[0]):
        px = points[j, 0]
        py = points[j, 1]
        for k in range(observers.shape[0]):
            dx = observers[k, 0] - px
            dy = observers[k, 1] - py
            if dx * dx + dy * dy <= r2:
                n += 1
                break
    return np.int64(n)


# ------------------------------------------------------------------ branch-free scan
@jit
def split_nb(observers, ox, oy):
    """Copy the (N, 2) observers into separate (N,) coordinate arrays ``ox``, ``oy``."""
    for k in range(observers.shape[0]):
        ox[k] = observers[k, 0]
        oy[k] = observers[k, 1]


@jit
def hits_split_nb(ox, oy, px, py, r2):
    """Number of observers of ``ox``/``oy`` within ``sqrt(r2)`` of (px, py), branch-free."""
    h = 0
    for k in range(ox.shape[0]):
        dx = ox[k] - px
        dy = oy[k] - py
        h += dx * dx + dy * dy <= r2
    return h


@jit
def count_split_nb(ox, oy, points, sensor_range):
    """:func:`count_nb` with the observers split by :func:`split_nb` (vectorised inner loop)."""
    r2 = sensor_range * sensor_range
    n = 0
    for j in range(points.shape[0]):
        n += hits_split_nb(ox, oy, points[j, 0], points[j, 1], r2) > 0
    return np.int64(n)


# ------------------------------------------------------------------------- the grid
@jit
def grid_shape_nb(width, height, sensor_range, max_cells):
    """Cell size and grid shape for a field of ``width`` x ``height``.

    Cells are squares of side ``c = SR * (1 + CELL_MARGIN)``, or larger if that
    would give more than about ``max_cells`` cells. Any side >= SR is correct.

    Returns
    -------
    inv : float
        1 / c, per field unit.
    nx, ny : int
        Cells along x and y; a coordinate v maps to cell ``clamp(floor(v * inv), 0, n - 1)``.
    """
    c = sensor_range * (1.0 + CELL_MARGIN)
    area = width * height
    if area > max_cells * c * c:
        c = math.sqrt(area / max_cells) * (1.0 + CELL_MARGIN)
    inv = 1.0 / c
    nx = np.int64(min(width * inv, 1e9)) + 1
    ny = np.int64(min(height * inv, 1e9)) + 1
    return inv, nx, ny


@jit
def cell_nb(v, inv, n):
    """Cell index of coordinate ``v``: ``floor(v * inv)`` clamped to [0, n - 1]."""
    f = v * inv
    if not f > 0.0:  # also NaN
        return np.int64(0)
    if f >= n - 1:
        return np.int64(n - 1)
    return np.int64(f)


@jit
def grid_build_nb(observers, inv, nx, ny, start, gx, gy, cell):
    """Sort the observers into the grid (a counting sort, stable).

    Parameters
    ----------
    observers : ndarray of shape (N, 2), float64
    inv, nx, ny
        From :func:`grid_shape_nb`.
    start : ndarray of shape (nx * ny + 1,), int64
        Written: the observers of cell ``c = iy * nx + ix`` are ``start[c]:start[c + 1]``.
    gx, gy : ndarray of shape (N,), float64
        Written: observer coordinates in cell order (observer index order within a cell).
    cell : ndarray of shape (N,), int64
        Written: the cell of each observer.
    """
    n_cells = nx * ny
    for c in range(n_cells + 1):
        start[c] = 0
    for k in range(observers.shape[0]):
        c = cell_nb(observers[k, 1], inv, ny) * nx + cell_nb(observers[k, 0], inv, nx)
        cell[k] = c
        start[c + 1] += 1
    for c in range(n_cells):
        start[c + 1] += start[c]
    for k in range(observers.shape[0]):
        c = cell[k]
        q = start[c]
        gx[q] = observers[k, 0]
        gy[q] = observers[k, 1]
        start[c] = q + 1
    for c in range(n_cells, 0, -1):
        start[c] = start[c - 1]
    start[0] = 0


@jit
def hits_grid_nb(px, py, r2, inv, nx, ny, start, gx, gy):
    """Whether (px, py) is within ``sqrt(r2)`` of an observer of the grid.

    The three cells of each neighbouring row are consecutive in cell order, so
    each row is one contiguous run of observers, scanned without a branch.
    """
    ix = cell_nb(px, inv, nx)
    iy = cell_nb(py, inv, ny)
    x0 = max(ix - 1, 0)
    x1 = min(ix + 1, nx - 1) + 1
    for cy in range(max(iy - 1, 0), min(iy + 1, ny - 1) + 1):
        row = cy * nx
        h = 0
        for q in range(start[row + x0], start[row + x1]):
            dx = gx[q] - px
            dy = gy[q] - py
            h += dx * dx + dy * dy <= r2
        if h > 0:
            return True
    return False


@jit
def count_grid_nb(points, sensor_range, inv, nx, ny, start, gx, gy):
    """:func:`count_nb` through a grid built by :func:`grid_build_nb` (same count).

    Parameters
    ----------
    points : ndarray of shape (M, 2), float64
    sensor_range : float
        SR, field units; the grid's cells must be no smaller.
    inv, nx, ny, start, gx, gy
        The grid (:func:`grid_shape_nb`, :func:`grid_build_nb`).
    """
    r2 = sensor_range * sensor_range
    n = 0
    for j in range(points.shape[0]):
        if hits_grid_nb(points[j, 0], points[j, 1], r2, inv, nx, ny, start, gx, gy):
            n += 1
    return np.int64(n)


# ---------------------------------------------------------------- choice of strategy
@jit
def strategy_nb(n_observers, n_points):
    """The fastest strategy for N observers and M points (SCAN, SPLIT or GRID); measured."""
    if n_observers <= SPLIT_MAX_OBSERVERS:
        return SPLIT
    if n_points >= GRID_MIN_POINTS:
        return GRID
    return SCAN


@jit
def max_cells_nb(n_observers, n_points):
    """Grid size cap: building costs O(cells) per step, so keep cells O(N + M)."""
    return 4 * (n_observers + n_points) + 64


class Counter(NamedTuple):
    """A coverage strategy with its scratch, made once per run by :func:`counter_nb`."""

    strategy: int  #: SCAN, SPLIT or GRID
    inv: float  #: grid: 1 / cell side, per field unit
    nx: int  #: grid: cells along x
    ny: int  #: grid: cells along y
    start: np.ndarray  #: grid: (nx * ny + 1,) int64, first observer of each cell
    ox: np.ndarray  #: (N,) float64, observer x (in cell order for the grid)
    oy: np.ndarray  #: (N,) float64, observer y
    cell: np.ndarray  #: grid: (N,) int64, each observer's cell


@jit
def counter_nb(n_observers, n_points, width, height, sensor_range):
    """The strategy :func:`strategy_nb` picks for (N, M), with its scratch allocated."""
    strategy = strategy_nb(n_observers, n_points)
    if strategy == GRID:
        inv, nx, ny = grid_shape_nb(
            width, height, sensor_range, max_cells_nb(n_observers, n_points)
        )
    else:
        inv, nx, ny = 1.0, np.int64(1), np.int64(1)
    return Counter(
        strategy,
        inv,
        nx,
        ny,
        np.empty(nx * ny + 1, dtype=np.int64),
        np.empty(n_observers),
        np.empty(n_observers),
        np.empty(n_observers, dtype=np.int64),
    )


@inline
def count_with_nb(counter, observers, points, sensor_range):
    """:func:`count_nb` by the counter's strategy (the same count, faster)."""
    c = counter
    if c.strategy == SPLIT:
        split_nb(observers, c.ox, c.oy)
        return count_split_nb(c.ox, c.oy, points, sensor_range)
    if c.strategy == GRID:
        grid_build_nb(observers, c.inv, c.nx, c.ny, c.start, c.ox, c.oy, c.cell)
        return count_grid_nb(points, sensor_range, c.inv, c.nx, c.ny, c.start, c.ox, c.oy)
    return count_nb(observers, points, sensor_range)


# --------------------------------------------------------------------------------------
# NumPy references of the grid: the specification in code.


def cell_np(v, inv, n):
    """NumPy reference of :func:`cell_nb`, vectorised over ``v``."""
    f = np.asarray(v, dtype=np.float64) * inv
    with np.errstate(invalid="ignore"):
        idx = np.where(f > 0.0, np.minimum(f, n - 1), 0.0)
    return idx.astype(np.int64)


def grid_np(observers, inv, nx, ny):
    """NumPy reference of :func:`grid_build_nb`: ``(start, gx, gy, cell)``."""
    cell = cell_np(observers[:, 1], inv, ny) * nx + cell_np(observers[:, 0], inv, nx)
    order = np.argsort(cell, kind="stable")
    start = np.zeros(nx * ny + 1, dtype=np.int64)
    np.cumsum(np.bincount(cell, minlength=nx * ny), out=start[1:])
    return start, observers[order, 0].copy(), observers[order, 1].copy(), cell


def count_grid_np(observers, points, sensor_range, inv, nx, ny):
    """NumPy reference of the grid count: test each point against its 3 x 3 cells only.

    Equal to ``metric.count_np`` whenever the cells are no smaller than SR.
    """
    start, gx, gy, _ = grid_np(observers, inv, nx, ny)
    r2 = sensor_range * sensor_range
    ix = cell_np(points[:, 0], inv, nx)
    iy = cell_np(points[:, 1], inv, ny)
    n = 0
    for j in range(points.shape[0]):
        x0, x1 = max(ix[j] - 1, 0), min(ix[j] + 1, nx - 1) + 1
        hit = False
        for cy in range(max(iy[j] - 1, 0), min(iy[j] + 1, ny - 1) + 1):
            q = slice(start[cy * nx + x0], start[cy * nx + x1])
            dx = gx[q] - points[j, 0]
            dy = gy[q] - points[j, 1]
            hit = hit or bool((dx * dx + dy * dy <= r2).any())
        n += hit
    return n
