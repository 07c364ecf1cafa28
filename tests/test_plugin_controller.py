"""A compiled controller written outside the package: its module and one registration line."""

from typing import NamedTuple

import numpy as np

import ctograph
from ctograph._kernels import jit
from ctograph.constraints import Interval
from ctograph.controllers import Param, register
from ctograph.controllers.compiled import CompiledController


class PullParams(NamedTuple):
    gain: float  #: fraction of the way to the targets' centroid, in (0, 1]


@jit
def plan_pull_nb(params, work, call, key, state, graph, rules, out):
    tx = state.target_xy
    cx = 0.0
    cy = 0.0
    for j in range(tx.shape[0]):
        cx += tx[j, 0]
        cy += tx[j, 1]
    cx /= tx.shape[0]
    cy /= tx.shape[0]
    obs = state.observers
    for k in range(obs.shape[0]):
        out[k, 0] = obs[k, 0] + params.gain * (cx - obs[k, 0])
        out[k, 1] = obs[k, 1] + params.gain * (cy - obs[k, 1])


def plan_pull_np(params, work, call, key, state, graph, rules, out):
    c = state.target_xy.mean(axis=0)
    out[:] = state.observers + params.gain * (c - state.observers)


@register
class Pull(CompiledController):
    name = "test-pull"
    summary = "every observer heads toward the targets' centroid"
    PARAMS = {"gain": Param(0.5, Interval(float, 0.0, 1.0, low_open=True), "fraction, (0, 1]")}
    Params = PullParams
    kernel = plan_pull_nb
    twin = staticmethod(plan_pull_np)

    def params_record(self, scenario):
        return PullParams(float(self.params["gain"]))


def test_a_plugged_in_compiled_controller_runs_in_the_compiled_loop_on_every_backend():
    s = ctograph.Scenario(n_steps=80, n_observers=4, n_targets=9, n_vertices=12)
    spec = ctograph.ControllerSpec("test-pull", {"gain": 0.25})
    runs = [ctograph.simulate(s, spec, seed=2, record=True, backend=b)
            for b in ("compiled", "numba", "numpy")]  # fmt: skip
    assert runs[0].backend == "compiled" and runs[0].algorithm == "test-pull"
    for r in runs[1:]:
        assert np.array_equal(r.counts, runs[0].counts)
        assert np.array_equal(r.observers, runs[0].observers)
    # it does plan: the observers drift toward the targets
    assert not np.array_equal(runs[0].observers[-1], runs[0].observers[0])
