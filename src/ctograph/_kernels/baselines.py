"""Compiled planners of the reference controllers ``hold`` and ``random`` (docs/model.md §6.2)."""

from typing import NamedTuple

from ctograph._kernels import inline
from ctograph._kernels.random import uniform_nb


class HoldParams(NamedTuple):
    """``hold`` has no parameters."""


class RandomParams(NamedTuple):
    """``random`` has no parameters."""


@inline
def plan_hold_nb(params, work, call, key, state, graph, rules, out):
    """Every observer's destination is its own position."""
    observers = state.observers
    for k in range(observers.shape[0]):
        out[k, 0] = observers[k, 0]
        out[k, 1] = observers[k, 1]


@inline
def plan_random_nb(params, work, call, key, state, graph, rules, out):
    """Observer k heads to ``(u_2k W, u_2k+1 H)``, u the draws of call c of the controller."""
    for k in range(out.shape[0]):
        out[k, 0] = uniform_nb(key, call, 2 * k) * rules.width
        out[k, 1] = uniform_nb(key, call, 2 * k + 1) * rules.height
