"""Compiled coverage counting (twin of ``metric.count_np``)."""

import numpy as np

from ctograph._kernels import jit


@jit
def covered_nb(observers, points, sensor_range, out):
    """Write into boolean ``out`` (M,) whether each point is within SR of an observer."""
    r2 = sensor_range * sensor_range
    for j in range(points.shape[0]):
        px = points[j, 0]
        py = points[j, 1]
        hit = False
        for k in range(observers.shape[0]):
            dx = observers[k, 0] - px
            dy = observers[k, 1] - py
            if dx * dx + dy * dy <= r2:
                hit = True
                break
        out[j] = hit


@jit
def count_nb(observers, points, sensor_range):
    """Number of points within ``sensor_range`` of at least one observer (SPEC.md 5)."""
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
