"""Controllers with a compiled planning kernel.

Such a controller plans through one kernel, ``_kernels.dispatch.plan_nb``,
selected by ``kernel_id`` and a float64 parameter vector, and has a NumPy
twin ``plan_np`` with the same signature. The same kernel runs inside the
compiled whole-run loop (``_kernels.loop.run_nb``), so a run of a built-in
controller needs no Python per step; through the Python loop it gives the
same destinations, bit for bit.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from ctograph.controllers.base import Controller, StateView


class CompiledController(Controller):
    """A controller whose ``plan`` is a compiled kernel (plus a NumPy twin)."""

    kernel_id: ClassVar[int] = -1
    backend: str = "numba"

    def kernel_params(self, scenario) -> np.ndarray:
        """Parameter vector for the kernel, float64."""
        return np.zeros(1)

    def workspace(self, scenario) -> tuple[int, int]:
        """Sizes (float64, int64) of the scratch buffers the kernel needs."""
        return 1, 1

    def reset(self, view: StateView) -> None:
        scenario = view.scenario
        self._params = self.kernel_params(scenario)
        n_float, n_int = self.workspace(scenario)
        self._work_f = np.zeros(max(1, n_float))
        self._work_i = np.zeros(max(1, n_int), dtype=np.int64)

    def plan(self, view: StateView) -> np.ndarray:
        from ctograph._kernels.dispatch import plan_nb
        from ctograph.controllers.dispatch_np import plan_np

        if not hasattr(self, "_params"):
            self.reset(view)
        s = view.scenario
        g = view.graph
        out = np.empty((s.n_observers, 2))
        fn = plan_np if self.backend == "numpy" else plan_nb
        fn(
            self.kernel_id,
            self._params,
            view.plan_index,
            np.uint64(view.controller_key),
            np.ascontiguousarray(view.observers),
            np.ascontiguousarray(view.destinations),
            np.ascontiguousarray(view.targets),
            view.target_prev,
            view.target_next,
            view.target_offset,
            view.target_length,
            g.xy,
            g.indptr,
            g.indices,
            g.lengths,
            float(s.width),
            float(s.height),
            float(s.sensor_range),
            float(s.target_speed),
            bool(s.u_turns),
            self._work_f,
            self._work_i,
            out,
        )
        return out
