"""When observers take a new command (docs/model.md §4).

``periodic``: every observer at each step t with ``t % period == 0``.
``lossy``: the command is computed at every step, and observer k receives it
at step t when ``uniform(losses_key, t, k) < update_rate``.
"""

import numpy as np

from ctograph._kernels.random import uniform_np


def is_update_step(step: int, update: str, period: int) -> bool:
    """Whether the controller plans at ``step``."""
    return update == "lossy" or step % period == 0


def receivers(step: int, n_observers: int, update: str, update_rate: float, losses_key: int):
    """Boolean (N,) mask of the observers that take the command computed at ``step``."""
    if update == "periodic":
        return np.ones(n_observers, dtype=bool)
    return uniform_np(losses_key, step, np.arange(n_observers)) < update_rate
