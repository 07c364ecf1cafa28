"""Coverage and the metric (docs/model.md §5, §6.5).

A target is observed when it lies within ``sensor_range`` (SR) of at least one
observer, distance compared squared: ``dx*dx + dy*dy <= SR*SR``. ANOT is the
mean observed count over the T steps and rho = ANOT / M.
"""

import numpy as np

from ctograph._kernels.coverage import count_nb, covered_nb


def covered_np(observers: np.ndarray, points: np.ndarray, sensor_range: float) -> np.ndarray:
    """Boolean (M,): point j is within SR of some observer. NumPy twin of ``covered_nb``."""
    dx = observers[None, :, 0] - points[:, None, 0]
    dy = observers[None, :, 1] - points[:, None, 1]
    return (dx * dx + dy * dy <= sensor_range * sensor_range).any(axis=1)


def count_np(observers: np.ndarray, points: np.ndarray, sensor_range: float) -> int:
    """Number of points observed; NumPy twin of ``count_nb``."""
    return int(covered_np(observers, points, sensor_range).sum())


def covered(observers, points, sensor_range, backend: str = "numba") -> np.ndarray:
    """Boolean (M,) mask of observed points."""
    if backend == "numpy":
        return covered_np(observers, points, sensor_range)
    out = np.empty(points.shape[0], dtype=np.bool_)
    covered_nb(observers, points, float(sensor_range), out)
    return out


def count(observers, points, sensor_range, backend: str = "numba") -> int:
    """Number of points within SR of at least one observer (the score of model §6.5)."""
    if backend == "numpy":
        return count_np(observers, points, sensor_range)
    return int(count_nb(observers, points, float(sensor_range)))


def anot(counts: np.ndarray) -> float:
    """Average number of observed targets over the T counted steps."""
    return float(np.mean(counts))


def rho(counts: np.ndarray, n_targets: int) -> float:
    """ANOT / M."""
    return anot(counts) / n_targets
