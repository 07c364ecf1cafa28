"""B worlds of one scenario in stacked arrays, stepped together (docs/model.md §5).

:class:`WorldBatch` holds the :class:`~ctograph._kernels.batch.Worlds` and
:class:`~ctograph._kernels.batch.Graphs` records of B worlds, loads a
:class:`~ctograph.world.World` into a row exactly as :class:`~ctograph.Simulation`
starts a run from it, and steps them with the compiled kernel
(:func:`ctograph._kernels.batch.step_worlds_nb`, one call for all B) or with
its NumPy twin :func:`step_worlds_np`.
"""

from __future__ import annotations

import numpy as np

from ctograph import step as step_np
from ctograph._kernels.batch import BRANCHES, CONTROLLER, LOSSES, Graphs, Worlds
from ctograph._kernels.fastcall import FastCall, layout
from ctograph._kernels.state import COMMANDS, STEP, Graph, State, TargetState
from ctograph.config import Scenario
from ctograph.constraints import ConfigError
from ctograph.controllers import StateView
from ctograph.controllers.compiled import rules_of
from ctograph.resources import check_memory
from ctograph.targets import positions
from ctograph.world import World

__all__ = ["ENGINES", "WorldBatch", "step_worlds_np"]

#: ``numba``: the compiled batched kernel; ``numpy``: its NumPy twin, world by world.
ENGINES = ("numba", "numpy")

_STEP_WORLDS: dict[bool, FastCall] = {}


def _compiled(parallel: bool) -> FastCall:
    fast = _STEP_WORLDS.get(parallel)
    if fast is None:
        from ctograph._kernels.batch import step_worlds_nb, step_worlds_serial_nb

        kernel = step_worlds_nb if parallel else step_worlds_serial_nb
        fast = _STEP_WORLDS[parallel] = FastCall(kernel)
    return fast


def _row_state(worlds: Worlds, b: int) -> State:
    w = worlds
    targets = TargetState(w.prev[b], w.next[b], w.offset[b], w.length[b], w.decisions[b])
    return State(w.observers[b], w.destinations[b], targets, w.target_xy[b], w.clock[b])


def _row_graph(graphs: Graphs, b: int) -> Graph:
    return Graph(graphs.xy[b], graphs.indptr[b], graphs.indices[b], graphs.lengths[b])


def step_worlds_np(worlds, graphs, rules, commands, active, steps, n_steps, rewards):
    """NumPy twin of :func:`ctograph._kernels.batch.step_worlds_nb` (same arguments, no chunks).

    Each active world runs ``command_np`` then ``physics_np`` of :mod:`ctograph.step`,
    the readable reference of a single run's step.
    """
    n_targets = worlds.prev.shape[1]
    for b in np.flatnonzero(active):
        state = _row_state(worlds, b)
        graph = _row_graph(graphs, b)
        clock = state.clock
        clock[COMMANDS] += 1
        step_np.command_np(
            commands[b], state.destinations, int(clock[STEP]), rules, worlds.keys[b, LOSSES]
        )
        run = min(steps, n_steps - int(clock[STEP]))
        total = 0
        for _ in range(run):
            t = int(clock[STEP])
            count = step_np.physics_np(state, graph, rules, worlds.keys[b, BRANCHES])
            worlds.counts[b, t] = count
            total += count
        worlds.totals[b] += total
        rewards[b] = total / (run * n_targets)


def _batch_bytes(scenario: Scenario, n_worlds: int) -> dict[str, int]:
    s = scenario
    n, m = s.n_observers, s.n_targets
    return {
        "the per-step counts": 8 * n_worlds * s.n_steps,
        "the worlds' states": 8 * n_worlds * (4 * n + 7 * m + 6),
        "the road graphs": 8 * n_worlds * 24 * max(s.n_vertices, 3),
    }


class WorldBatch:
    """The stacked state of B worlds of one scenario.

    Parameters
    ----------
    scenario : Scenario
        The world every row runs (one scenario for all).
    n_worlds : int
        B, >= 1.
    engine : {"numba", "numpy"}, default "numba"
        What :meth:`step` runs: the compiled batched kernel, or its NumPy twin.

    Attributes
    ----------
    worlds : Worlds
        The changing state, row b world b.
    graphs : Graphs
        The road graphs, padded to the largest loaded so far.
    sources : list of World or None
        The :class:`World` each row was loaded from.
    """

    def __init__(self, scenario: Scenario, n_worlds: int, engine: str = "numba"):
        s = scenario
        if s.target_motion != "random-walk":
            raise ConfigError(
                f"target_motion={s.target_motion!r}: the batched worlds move targets by "
                "random walk only; the single and parallel environments take any motion "
                "(docs/traffic.md)"
            )
        check_memory(_batch_bytes(s, n_worlds), f"{n_worlds} worlds")
        self.scenario = s
        self.engine = engine
        self.rules = rules_of(s)
        n, m, b = s.n_observers, s.n_targets, n_worlds
        self.worlds = Worlds(
            np.zeros((b, n, 2)),
            np.zeros((b, n, 2)),
            np.zeros((b, m), dtype=np.int64),
            np.ones((b, m), dtype=np.int64),
            np.zeros((b, m)),
            np.ones((b, m)),
            np.zeros((b, m), dtype=np.int64),
            np.zeros((b, m, 2)),
            np.zeros((b, 2), dtype=np.int64),
            np.zeros((b, 3), dtype=np.uint64),
            np.zeros((b, s.n_steps), dtype=np.int64),
            np.zeros(b, dtype=np.int64),
        )
        self.graphs = self._new_graphs(b, 2, 2)
        self.sources: list[World | None] = [None] * b
        self._layout = None

    @property
    def n_worlds(self) -> int:
        return int(self.worlds.clock.shape[0])

    @staticmethod
    def _new_graphs(b: int, n_vertices: int, n_slots: int) -> Graphs:
        return Graphs(
            np.zeros((b, n_vertices, 2)),
            np.zeros((b, n_vertices + 1), dtype=np.int64),
            np.zeros((b, n_slots), dtype=np.int64),
            np.ones((b, n_slots)),
        )

    def _fit(self, n_vertices: int, n_slots: int) -> None:
        """Grow the padded graph arrays to hold a graph of this size (rows kept)."""
        g = self.graphs
        v, s = g.xy.shape[1], g.indices.shape[1]
        if n_vertices <= v and n_slots <= s:
            return
        v, s = max(v, n_vertices), max(s, n_slots)
        new = self._new_graphs(self.n_worlds, v, s)
        new.xy[:, : g.xy.shape[1]] = g.xy
        new.indptr[:, : g.indptr.shape[1]] = g.indptr
        new.indices[:, : g.indices.shape[1]] = g.indices
        new.lengths[:, : g.lengths.shape[1]] = g.lengths
        self.graphs = new

    def load(self, b: int, world: World) -> None:
        """Start row ``b`` at the first step of ``world``, as ``Simulation`` starts a run."""
        g = world.graph
        v, s = g.n_vertices, g.indices.shape[0]
        self._fit(v, s)
        gr = self.graphs
        gr.xy[b, :v] = g.xy
        gr.indptr[b, : v + 1] = g.indptr
        gr.indptr[b, v + 1 :] = g.indptr[-1]
        gr.indices[b, :s] = g.indices
        gr.lengths[b, :s] = g.lengths
        w = self.worlds
        t = world.targets
        w.prev[b] = t.prev
        w.next[b] = t.next
        w.offset[b] = t.offset
        w.length[b] = t.length
        w.decisions[b] = t.decisions
        w.target_xy[b] = positions(g, TargetState(*(np.array(a) for a in t)), "numba")
        w.observers[b] = world.observers
        w.destinations[b] = world.observers
        w.clock[b] = 0
        st = world.streams
        w.keys[b, BRANCHES] = st.branches_key
        w.keys[b, LOSSES] = st.losses_key
        w.keys[b, CONTROLLER] = st.controller_key
        w.counts[b] = 0
        w.totals[b] = 0
        self.sources[b] = world

    def step(self, commands, active, steps: int, rewards, n_chunks: int = 1) -> None:
        """One command and up to ``steps`` steps for each active world (see the kernel).

        ``commands`` (B, N, 2) float64 C-contiguous and ``rewards`` (B,) float64
        must be the same arrays on every call (their layout is taken once).
        ``n_chunks`` > 1 runs the parallel kernel over that many chunks; 1 the
        serial one, in the calling thread.
        """
        args = (self.worlds, self.graphs, self.rules, commands, active, int(steps),
                int(self.scenario.n_steps), rewards)  # fmt: skip
        if self.engine == "numpy":
            step_worlds_np(*args)
            return
        if self._layout is None:
            self._layout = layout((*args, 1))
        _compiled(n_chunks > 1).call(self._layout, *args, int(n_chunks))

    def view(self, b: int, rng: np.random.Generator | None = None) -> StateView:
        """The read-only :class:`StateView` of world ``b``, as ``Simulation.state`` gives it."""
        world = self.sources[b]
        if world is None:
            raise RuntimeError(f"world {b} has not been loaded")
        w = self.worlds
        t = int(w.clock[b, STEP])

        def ro(a):
            v = a.view()
            v.setflags(write=False)
            return v

        return StateView(
            step=t,
            plan_index=int(w.clock[b, COMMANDS]),
            observers=ro(w.observers[b]),
            destinations=ro(w.destinations[b]),
            targets=ro(w.target_xy[b]),
            target_prev=ro(w.prev[b]),
            target_next=ro(w.next[b]),
            target_offset=ro(w.offset[b]),
            target_length=ro(w.length[b]),
            counts=ro(w.counts[b, :t]),
            graph=world.graph,
            scenario=self.scenario,
            rng=rng if rng is not None else np.random.default_rng(world.streams.controller_seed),
            controller_key=int(w.keys[b, CONTROLLER]),
        )
