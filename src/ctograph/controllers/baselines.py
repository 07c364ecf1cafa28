"""Two reference controllers: ``hold`` and ``random`` (docs/model.md §6.2)."""

import numpy as np

from ctograph._kernels import baselines as kernels
from ctograph._kernels.random import uniform_np
from ctograph.controllers.base import register
from ctograph.controllers.compiled import CompiledController


@register
class Hold(CompiledController):
    """Observers never move: each destination is the observer's own position."""

    name = "hold"
    summary = "observers never move"
    Params = kernels.HoldParams
    kernel = kernels.plan_hold_nb

    @staticmethod
    def twin(params, work, call, key, state, graph, rules, out):
        out[:] = state.observers


@register
class RandomWaypoint(CompiledController):
    """Each observer heads to a uniform random point of the field, a new one every update."""

    name = "random"
    summary = "each observer heads to a new uniform random point at every update"
    Params = kernels.RandomParams
    kernel = kernels.plan_random_nb

    @staticmethod
    def twin(params, work, call, key, state, graph, rules, out):
        n = out.shape[0]
        u = uniform_np(key, call, np.arange(2 * n)).reshape(n, 2)
        out[:] = u * np.array([rules.width, rules.height])
