"""Compiled (numba) twins of the hot loops.

Every kernel here has a readable NumPy twin in the public module of the same
idea (``targets.advance_np`` for ``_kernels.targets.advance_nb``, ...). Kernels
take only arrays and scalars, assume validated input, draw random numbers only
through the counter-based generator of :mod:`ctograph._kernels.random`, and
are compiled with the flags below: no fastmath, so that kernel and twin give
bit-identical results. (The one exception, ``_kernels.spread.any_order``,
compiles sums whose results are only ever used inside a bound on their
rounding error, never as results.)

Compiled code is cached on disk (``cache=True``). numba checks only the file
that defines a cached function, not the kernels it calls, so a changed callee
(a planner called by the whole-run loop) would leave a stale loop in the
cache. :func:`_invalidate_stale_cache` therefore keys the cache on a digest of
every kernel source in this package and empties it when any of them changed.
"""

import hashlib
import os
from pathlib import Path

from numba import njit
from numba.core.cpu import CPUTargetOptions

JIT_OPTIONS = {"cache": True, "nogil": True, "fastmath": False, "error_model": "numpy"}

jit = njit(**JIT_OPTIONS)
#: For small kernels on the hot path: inlined into their callers in numba's IR, so that
#: records of arrays passed to them cost no call (an inlined kernel with a loop still
#: counts references to the arrays it is given: see ``leaf``).
inline = njit(inline="always", **JIT_OPTIONS)
#: For small kernels called in hot loops that only read and write the arrays they are
#: given and hand none back (they allocate nothing, which numba checks when it compiles
#: them; ``tests/test_leaf.py`` checks what they return): compiled without
#: numba's reference counting. A called kernel with a loop otherwise counts a reference to
#: each array argument at every call, an atomic operation of about 6 ns, which numba's
#: pruning leaves in place; in ``greedy-predictive`` those were a sixth of a run. (numba's
#: ``_nrt`` option; a numba without it compiles these as every other kernel.)
leaf = njit(_nrt=False, **JIT_OPTIONS) if hasattr(CPUTargetOptions, "_nrt") else jit

_HERE = Path(__file__).resolve().parent


def _sources_digest() -> str:
    h = hashlib.sha256()
    for path in sorted(_HERE.glob("*.py")):
        h.update(path.name.encode())
        h.update(path.read_bytes())
    return h.hexdigest()


def _invalidate_stale_cache() -> None:
    cache = _HERE / "__pycache__"
    stamp = cache / "ctograph-kernels.digest"
    try:
        digest = _sources_digest()
        if stamp.is_file() and stamp.read_text() == digest:
            return
        if cache.is_dir():
            for entry in cache.iterdir():
                if entry.suffix in (".nbi", ".nbc"):
                    entry.unlink(missing_ok=True)
        cache.mkdir(exist_ok=True)
        tmp = cache / f".digest.{os.getpid()}.tmp"
        tmp.write_text(digest)
        os.replace(tmp, stamp)
    except OSError:  # a read-only install: numba falls back to its own cache dir
        pass


_invalidate_stale_cache()
