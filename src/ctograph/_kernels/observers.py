"""Compiled observer motion and destination clipping."""

import math

from ctograph._kernels import jit


@jit
def move_nb(observers, destinations, speed):
    """Move each observer straight toward its destination by min(speed, distance), in place."""
    for k in range(observers.shape[0]):
        dx = destinations[k, 0] - observers[k, 0]
        dy = destinations[k, 1] - observers[k, 1]
        dist = math.sqrt(dx * dx + dy * dy)
        if dist <= speed:
            observers[k, 0] = destinations[k, 0]
            observers[k, 1] = destinations[k, 1]
        else:
            f = speed / dist
            observers[k, 0] += dx * f
            observers[k, 1] += dy * f


@jit
def clip_nb(points, width, height):
    """Clip (n, 2) points to the field [0, width] x [0, height], in place."""
    for k in range(points.shape[0]):
        points[k, 0] = min(max(points[k, 0], 0.0), width)
        points[k, 1] = min(max(points[k, 1], 0.0), height)
