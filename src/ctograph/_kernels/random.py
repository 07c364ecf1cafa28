"""Counter-based random numbers, identical in numba and NumPy.

A draw is a pure function of a 64-bit stream key and integer counters, so the
numbers a run uses do not depend on the order in which they are asked for, on
the backend, or on the number of workers (docs/model.md §7). The mixing
function is SplitMix64's finaliser, applied twice with the counters folded in.
"""

import numpy as np

from ctograph._kernels import jit

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_S30 = np.uint64(30)
_S27 = np.uint64(27)
_S31 = np.uint64(31)
_S11 = np.uint64(11)
_INV53 = 1.0 / 9007199254740992.0  # 2**-53


@jit
def _mix(z):
    z = (z ^ (z >> _S30)) * _M1
    z = (z ^ (z >> _S27)) * _M2
    return z ^ (z >> _S31)


@jit
def uniform_nb(key, a, b):
    """Uniform float in [0, 1) for stream ``key`` at counters ``(a, b)``.

    Parameters
    ----------
    key : uint64
        Stream key (from :func:`ctograph.rng.streams`).
    a, b : int
        Non-negative counters, e.g. (target index, decision number).
    """
    z = _mix(np.uint64(key) + _GOLDEN * np.uint64(a + 1))
    z = _mix(z + _GOLDEN * np.uint64(b + 1) + _M2)
    return np.float64(z >> _S11) * _INV53


def uniform_np(key, a, b):
    """NumPy twin of :func:`uniform_nb`, vectorised over ``a`` and ``b``."""
    with np.errstate(over="ignore"):
        a = np.asarray(a, dtype=np.uint64)
        b = np.asarray(b, dtype=np.uint64)
        one = np.uint64(1)
        z = _mix_np(np.uint64(key) + _GOLDEN * (a + one))
        z = _mix_np(z + _GOLDEN * (b + one) + _M2)
        return (z >> _S11).astype(np.float64) * _INV53


def _mix_np(z):
    z = (z ^ (z >> _S30)) * _M1
    z = (z ^ (z >> _S27)) * _M2
    return z ^ (z >> _S31)
