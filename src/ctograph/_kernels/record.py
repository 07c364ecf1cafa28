"""What a recording run keeps of each step (the rows of :class:`~ctograph._kernels.state.Tracks`).

Row t+1 of the tracks is the state after step t (row 0 the start): observer
and target positions, the destinations the observers hold, each target's edge
and the number of observers that see it. A target is seen by observer k when
``dx*dx + dy*dy <= SR*SR`` with ``dx = observer_x - target_x``: the same
floating-point operations as the coverage count (docs/model.md §5), so a
target is observed in the tracks exactly when the count counts it, and
``count_t == (observed[t + 1] > 0).sum()``.

:func:`record_nb` is the compiled writer (called by the run loop only when
``tracks.record``); :func:`record_np` its NumPy reference.
"""

import numpy as np

from ctograph._kernels import jit


@jit
def observers_within_nb(observers, points, sensor_range, out):
    """Write into ``out`` (M,) how many of the (N, 2) observers are within SR of each point."""
    r2 = sensor_range * sensor_range
    for j in range(points.shape[0]):
        px = points[j, 0]
        py = points[j, 1]
        h = 0
        for k in range(observers.shape[0]):
            dx = observers[k, 0] - px
            dy = observers[k, 1] - py
            h += dx * dx + dy * dy <= r2
        out[j] = h


@jit
def _copy_points_nb(src, dst):
    """``dst[:] = src`` for (n, 2) arrays, by loops (an array assignment compiles numba's
    broadcasting checks, seconds of every cold start, for no gain here)."""
    for i in range(src.shape[0]):
        dst[i, 0] = src[i, 0]
        dst[i, 1] = src[i, 1]


@jit
def record_nb(tracks, row, state, sensor_range):
    """Write the current ``state`` into row ``row`` of ``tracks`` (which must be recording)."""
    _copy_points_nb(state.observers, tracks.observers[row])
    _copy_points_nb(state.target_xy, tracks.targets[row])
    _copy_points_nb(state.destinations, tracks.destinations[row])
    observers_within_nb(state.observers, state.target_xy, sensor_range, tracks.observed[row])
    tg = state.targets
    edges = tracks.edges[row]
    for j in range(tg.prev.shape[0]):
        edges[j, 0] = tg.prev[j]
        edges[j, 1] = tg.next[j]


# --------------------------------------------------------------------------------------
# NumPy reference.


def observers_within_np(observers, points, sensor_range) -> np.ndarray:
    """(M,) int32: observers within SR of each point; NumPy twin of :func:`observers_within_nb`."""
    dx = observers[None, :, 0] - points[:, None, 0]
    dy = observers[None, :, 1] - points[:, None, 1]
    return (dx * dx + dy * dy <= sensor_range * sensor_range).sum(axis=1).astype(np.int32)


def record_np(tracks, row, state, sensor_range) -> None:
    """NumPy twin of :func:`record_nb`."""
    tracks.observers[row] = state.observers
    tracks.targets[row] = state.target_xy
    tracks.destinations[row] = state.destinations
    tracks.observed[row] = observers_within_np(state.observers, state.target_xy, sensor_range)
    tracks.edges[row, :, 0] = state.targets.prev
    tracks.edges[row, :, 1] = state.targets.next
