"""Observers: free 2-D motion at bounded speed toward a destination (docs/model.md §3)."""

import numpy as np

from ctograph._kernels.observers import clip_nb, move_nb


def move_np(observers: np.ndarray, destinations: np.ndarray, speed: float) -> None:
    """NumPy twin of the kernel: move (N, 2) ``observers`` toward ``destinations`` in place.

    Each observer flies in a straight line by ``min(speed, remaining distance)``:
    no overshoot, and since destinations lie in the field, neither do observers.
    """
    d = destinations - observers
    dist = np.sqrt(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1])
    arrive = dist <= speed
    f = np.where(arrive, 1.0, speed / np.where(arrive, 1.0, dist))
    moved = observers + d * f[:, None]
    observers[:] = np.where(arrive[:, None], destinations, moved)


def move(observers, destinations, speed, backend: str = "numba") -> None:
    """Move observers one step toward their destinations, in place."""
    if backend == "numpy":
        move_np(observers, destinations, speed)
    else:
        move_nb(observers, destinations, float(speed))


def clip_np(points: np.ndarray, width: float, height: float) -> None:
    """NumPy twin of the kernel: clip (n, 2) points to the field, in place."""
    np.clip(points[:, 0], 0.0, width, out=points[:, 0])
    np.clip(points[:, 1], 0.0, height, out=points[:, 1])


__all__ = ["move", "move_np", "move_nb", "clip_np", "clip_nb"]
