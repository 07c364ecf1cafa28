"""Calling a compiled kernel from Python without typing its arguments every time.

A numba dispatcher types every argument of every call to find the compiled
version to run. For records of arrays that costs about 25 us a call, more
than a whole run of a few hundred steps with ``hold``, and it is paid on
every ``Simulation.step`` call. :class:`FastCall` types the arguments once
per *layout* (the Python types, dtypes, dimensions and memory layout of every
leaf of the arguments, :func:`layout`), keeps the compiled entry point of
that signature, and calls it directly the next time the same layout comes.
Arguments of another layout go through the dispatcher as usual, so nothing
is ever run on arguments of the wrong types.
"""

from __future__ import annotations

import numpy as np

__all__ = ["FastCall", "layout"]


def _leaf(x):
    if isinstance(x, np.ndarray):
        # flags.num holds contiguity, alignment and writeability in one integer
        return (x.dtype.str, x.ndim, x.flags.num)
    if isinstance(x, tuple):
        return (type(x), tuple(_leaf(v) for v in x))
    return type(x)


def layout(args: tuple) -> tuple:
    """What numba's typing of ``args`` depends on, as a hashable key."""
    return tuple(_leaf(a) for a in args)


class FastCall:
    """A dispatcher called through the entry point of each argument layout it has seen."""

    def __init__(self, dispatcher):
        self.dispatcher = dispatcher
        self._entries = {}

    def __call__(self, *args):
        return self.call(layout(args), *args)

    def call(self, key, *args):
        """Call with ``key = layout(args)`` computed by the caller (once, for many calls).

        The caller promises that the arguments still have that layout.
        """
        entry = self._entries.get(key)
        if entry is not None:
            return entry(*args)
        out = self.dispatcher(*args)  # compiles or loads if needed
        entry = self._entry_point(args)
        if entry is not None:
            self._entries[key] = entry
        return out

    def _entry_point(self, args):
        d = self.dispatcher
        try:
            sig = tuple(d.typeof_pyval(a) for a in args)
            return d.overloads[sig].entry_point
        except (AttributeError, KeyError, TypeError):  # another numba: the dispatcher it is
            return None
