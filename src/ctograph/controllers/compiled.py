"""Controllers with a compiled planning kernel (docs/model.md §6.1).

Such a controller declares a typed parameter record ``Params`` (a
``NamedTuple`` class), a compiled ``kernel`` and its NumPy ``twin``, both with
the signature of :mod:`ctograph._kernels.planner`::

    kernel(params, work, call, key, state, graph, rules, out)

Defining a subclass with these three registers its kernel for its record
type, so the compiled run loop (specialised per record type) plans with it
and compiles nothing else. :meth:`params_record` builds the record from the
validated parameters and :meth:`workspace` sizes the scratch.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from ctograph._kernels.planner import register_planner
from ctograph._kernels.state import Graph, Rules, State, TargetState, new_work, no_traffic
from ctograph.controllers.base import Controller, StateView


def rules_of(scenario) -> Rules:
    """The kernel record of a scenario's fixed numbers."""
    s = scenario
    return Rules(
        float(s.width),
        float(s.height),
        float(s.sensor_range),
        float(s.target_speed),
        float(s.observer_speed),
        bool(s.u_turns),
        int(s.period),
        s.update == "lossy",
        float(s.update_rate),
    )


class CompiledController(Controller):
    """A controller whose ``plan`` is a compiled kernel (plus a NumPy twin).

    Subclasses set ``Params``, ``kernel`` and ``twin`` and, when they have
    parameters or need scratch, override :meth:`params_record` and
    :meth:`workspace`.
    """

    Params: ClassVar[type] = None
    kernel: ClassVar[Any] = None
    twin: ClassVar[Any] = None
    #: What :meth:`plan` calls: ``"numba"`` (the kernel) or ``"numpy"`` (the twin).
    backend: str = "numba"

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        if cls.__dict__.get("kernel") is not None:
            register_planner(cls.Params, cls.__dict__["kernel"])

    def params_record(self, scenario):
        """The kernel's parameter record (an instance of ``Params``)."""
        return self.Params()

    def workspace(self, scenario) -> tuple[int, int]:
        """Sizes (float64, int64) of the scratch buffers the kernel needs."""
        return 1, 1

    def memory_bytes(self, scenario) -> int:
        """Memory the kernel needs during a run, bytes: its scratch, and what it allocates."""
        n_float, n_int = self.workspace(scenario)
        return 8 * (n_float + n_int)

    def reset(self, view: StateView) -> None:
        self._record = self.params_record(view.scenario)
        self._work = new_work(*self.workspace(view.scenario))
        self._rules = rules_of(view.scenario)

    def plan(self, view: StateView) -> np.ndarray:
        """The kernel's plan for a view (copies the view's arrays; the simulation does not)."""
        if not hasattr(self, "_record"):
            self.reset(view)
        g = view.graph
        targets = TargetState(
            np.array(view.target_prev),
            np.array(view.target_next),
            np.array(view.target_offset),
            np.array(view.target_length),
            np.zeros(view.target_prev.shape[0], dtype=np.int64),
        )
        state = State(
            np.array(view.observers, dtype=np.float64),
            np.array(view.destinations, dtype=np.float64),
            targets,
            np.array(view.targets, dtype=np.float64),
            np.array([view.step, view.plan_index], dtype=np.int64),
            no_traffic() if view.traffic is None else view.traffic,
        )
        out = np.empty((view.observers.shape[0], 2))
        graph = Graph(g.xy, g.indptr, g.indices, g.lengths)
        cls = type(self)
        (cls.twin if self.backend == "numpy" else cls.kernel)(
            self._record,
            self._work,
            view.plan_index,
            np.uint64(view.controller_key),
            state,
            graph,
            self._rules,
            out,
        )
        return out
