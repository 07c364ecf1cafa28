"""Compiled (numba) twins of the hot loops.

Every kernel here has a readable NumPy twin in the public module of the same
idea (``targets.advance_np`` for ``_kernels.targets.advance_nb``, ...). Kernels
take only arrays and scalars, assume validated input, draw random numbers only
through the counter-based generator of :mod:`ctograph._kernels.random`, and
are compiled with the flags below: no fastmath, so that kernel and twin give
bit-identical results.
"""

from numba import njit

JIT_OPTIONS = {"cache": True, "nogil": True, "fastmath": False, "error_model": "numpy"}

jit = njit(**JIT_OPTIONS)
