"""The simulation, step by step or whole: :class:`Simulation` and :func:`simulate` (model §5).

For t = 0 .. T-1: (1) on an update step the controller plans (or the
destinations come from outside) and the observers that receive the command
take it; (2) observers move; (3) targets move; (4) count_t is taken.

One engine serves every use. A :class:`Simulation` holds the run's state as
kernel records (:mod:`ctograph._kernels.state`); ``step(k)`` advances it.
With a compiled controller and ``backend="compiled"`` the k steps are one
call of the compiled loop, planning included; ``simulate()`` is the same
call for all T steps. Other controllers, and the ``numba`` and ``numpy``
backends, run the same steps in a Python loop (over the compiled step
kernels, or over their NumPy twins); every path gives the same numbers, bit
for bit.
"""

from __future__ import annotations

import copy
import functools
import threading
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from ctograph import __version__, metric
from ctograph import step as step_np
from ctograph._kernels.fastcall import FastCall, layout
from ctograph._kernels.record import record_np
from ctograph._kernels.state import (
    COMMANDS,
    STEP,
    Keys,
    State,
    TargetState,
    Tracks,
    Traffic,
    new_tracks,
    new_work,
    no_traffic,
)
from ctograph.config import Scenario
from ctograph.constraints import ConfigError
from ctograph.controllers import Controller, ControllerSpec, StateView
from ctograph.controllers.compiled import CompiledController, rules_of
from ctograph.resources import check_memory, run_bytes
from ctograph.result import RunResult
from ctograph.targets import positions
from ctograph.traffic import build_traffic, route_bytes
from ctograph.world import World

__all__ = ["BACKENDS", "ControllerOutputError", "Simulation", "Snapshot", "simulate"]

#: Most vertices a target may pass in one step (RV / shortest edge): every step stays finite.
MAX_CROSSINGS = 1_000_000
#: How often ``run(progress=...)`` reports, seconds.
PROGRESS_SECONDS = 0.2
#: Steps run first, in the calling thread, to time a long ``step`` call.
PROBE_STEPS = 256
#: A ``step`` call whose remaining steps would take longer than this (seconds) runs them in a
#: worker thread, so that Ctrl-C stops it between two steps.
THREAD_AFTER_SECONDS = 0.3

#: The compiled step loops and the one-step kernel, called through their entry points
#: once the arguments' layout has been seen (``_kernels.fastcall``).
_FAST: dict = {}


def _fast(dispatcher) -> FastCall:
    fast = _FAST.get(dispatcher)
    if fast is None:
        fast = _FAST[dispatcher] = FastCall(dispatcher)
    return fast


#: ``compiled``: one compiled loop per ``step`` call when the controller has a kernel;
#: ``numba``: a Python loop over the compiled step kernels; ``numpy``: a Python loop
#: over their NumPy twins (the readable reference).
BACKENDS = ("compiled", "numba", "numpy")


class ControllerOutputError(RuntimeError):
    """A controller (or a caller of ``step``) gave what is not N x 2 finite destinations."""


def _check_plan(out, n_observers: int, who: str) -> np.ndarray:
    try:
        plan = np.array(out, dtype=np.float64)
    except (TypeError, ValueError):
        raise ControllerOutputError(f"{who} returned a non-numeric plan") from None
    if plan.shape != (n_observers, 2):
        raise ControllerOutputError(
            f"{who} returned shape {plan.shape}, expected ({n_observers}, 2)"
        )
    if not np.isfinite(plan).all():
        raise ControllerOutputError(f"{who} returned non-finite destinations")
    return plan


def _check_crossings(scenario, graph) -> None:
    # A target passes at most RV / (shortest edge) + 1 vertices a step; bounding that keeps
    # every step's work finite, whatever the numbers (model §2).
    shortest = float(np.min(graph.lengths)) if graph.lengths.size else 0.0
    if scenario.target_speed > MAX_CROSSINGS * shortest:
        raise ConfigError(
            f"target_speed={scenario.target_speed:g}: a target would pass up to "
            f"{scenario.target_speed / shortest:.3g} vertices a step on this graph (shortest "
            f"edge {shortest:.3g} field units); at most {MAX_CROSSINGS:,} (model §2)"
        )


def _traffic_of(world: World, controller) -> Traffic:
    """The run's Traffic record: the motion model's tables, and turn counts if the
    controller predicts with learned turns (docs/traffic.md)."""
    s = world.scenario
    params = getattr(controller, "params", None) or {}
    learn = params.get("predictor") == "learned"
    if s.target_motion == "random-walk" and not learn:
        return no_traffic()
    routes = None
    if s.target_motion == "trips":
        v = world.graph.n_vertices
        check_memory({"route table": 2 * route_bytes(v)}, f"the route table of {v:,} vertices")
        routes = world.routes
    return build_traffic(
        s.target_motion, world.graph, s.n_targets, learn, routes, world.pace,
        learn_speeds=s.road_speeds == "map",
    )  # fmt: skip


def _start_sumo(world: World, state: State):
    """The SUMO fleet of a ``sumo`` run, its departure points written into ``state``."""
    from ctograph.sumo import LaneMap, SumoFleet, import_libsumo

    import_libsumo()  # before the lane map: a missing extra is the first thing said
    s = world.scenario
    lanes = LaneMap(s.graph, world.graph)
    fleet = SumoFleet(
        s.graph, lanes, s.n_targets, world.seed, s.seconds_per_step,
        s.target_speed / s.seconds_per_step,
    )  # fmt: skip
    state.target_xy[:] = fleet.initial(world.graph, state.targets)
    return fleet


def _read_only(a: np.ndarray) -> np.ndarray:
    v = a.view()
    v.setflags(write=False)
    return v


@dataclass(frozen=True, eq=False)
class Snapshot:
    """A copy of a simulation's whole state, to branch from (:meth:`Simulation.restore`).

    It owns its arrays and its copy of the controller: the simulation it came
    from, and every simulation restored from it, run on without touching it.
    """

    world: World
    spec: ControllerSpec
    backend: str
    state: State
    counts: np.ndarray
    tracks: Tracks
    controller: Any
    rng: np.random.Generator
    reset_done: bool
    wall_seconds: float

    @property
    def step(self) -> int:
        """Steps done when the snapshot was taken."""
        return int(self.state.clock[STEP])


class Simulation:
    """One run of the model, advanced step by step.

    Parameters
    ----------
    scenario : Scenario, optional
        The world; the model's defaults if omitted.
    controller : str, ControllerSpec or Controller, optional
        A registered name (with its default parameters), a spec, or a
        controller instance (which the simulation then owns); the default
        controller (``hchp``) if omitted.
    seed : int, default 0
        Fixes the graph, the start, the target trajectories and all draws.
    backend : {"compiled", "numba", "numpy"}, default "compiled"
        See :data:`BACKENDS`; every backend gives the same numbers.
    record : bool, default False
        Keep, for the result, each step's positions, destinations, target edges and
        which targets were observed (:class:`RunResult`'s optional arrays).
    world : World, optional
        A prebuilt ``World.build(scenario, seed)`` to reuse.

    Examples
    --------
    >>> import ctograph
    >>> sim = ctograph.Simulation(ctograph.Scenario(n_steps=40), controller="kmeans", seed=1)
    >>> sim.step(10)
    >>> sim.state.step, sim.done
    (10, False)
    >>> branch = sim.snapshot()
    >>> sim.run().rho == ctograph.Simulation.restore(branch).run().rho
    True
    """

    def __init__(
        self,
        scenario: Scenario | None = None,
        controller: str | ControllerSpec | Controller | None = None,
        seed: int = 0,
        *,
        backend: str = "compiled",
        record: bool = False,
        world: World | None = None,
    ):
        if backend not in BACKENDS:
            raise ConfigError(f"backend={backend!r}: must be one of {', '.join(BACKENDS)}")
        scenario = Scenario() if scenario is None else scenario
        if not isinstance(scenario, Scenario):
            raise TypeError(f"scenario must be a Scenario, not {type(scenario).__name__}")
        self.spec = ControllerSpec.of(controller)
        self.controller = controller if isinstance(controller, Controller) else self.spec.make()
        check_memory(run_bytes(scenario, self.controller, record), "this run")
        if world is None or world.scenario != scenario or world.seed != seed:
            world = World.build(scenario, seed)
        _check_crossings(scenario, world.graph)
        self.world = world
        self.backend = backend
        s = scenario
        self._graph = world.graph.csr
        self._rules = rules_of(s)
        st = world.streams
        self._keys = Keys(
            np.uint64(st.branches_key), np.uint64(st.losses_key), np.uint64(st.controller_key)
        )
        # every array the kernels get is built here, with one dtype and layout each, so
        # that the compiled loop's arguments always have the same layout (see _run_loop)
        wt = world.targets
        targets = TargetState(
            *(np.array(a, dtype=d) for a, d in zip(wt, (np.int64, np.int64, float, float, np.int64),
                                                   strict=True))
        )  # fmt: skip
        observers = np.array(world.observers, dtype=np.float64)
        self._state = State(
            observers,
            observers.copy(),
            targets,
            positions(world.graph, targets, "numpy" if backend == "numpy" else "numba"),
            np.zeros(2, dtype=np.int64),
            _traffic_of(world, self.controller),
        )
        # SUMO's vehicles are stepped from Python, outside the compiled loop (docs/traffic.md)
        self._fleet = _start_sumo(world, self._state) if s.target_motion == "sumo" else None
        self._counts = np.zeros(s.n_steps, dtype=np.int64)
        self._tracks = new_tracks(record, s.n_steps, s.n_observers, s.n_targets)
        if record:
            record_np(self._tracks, 0, self._state, self._rules.sensor_range)
        self._rng = np.random.default_rng(st.controller_seed)
        self._stop = np.zeros(1, dtype=np.int64)  # set to stop a compiled loop between steps
        self._progress = None
        self._reset_done = False
        self._wall = 0.0
        self._setup_controller()

    def _setup_controller(self) -> None:
        ctrl = self.controller
        self._compiled = isinstance(ctrl, CompiledController)
        if self._compiled:
            s = self.world.scenario
            self._params = ctrl.params_record(s)
            self._work = new_work(*ctrl.workspace(s))
        # what runs the steps: the compiled loop, or a Python loop over "numba" or "numpy" kernels
        if self.backend == "numpy":
            self._engine = "numpy"
        elif self._compiled and self.backend == "compiled" and self._fleet is None:
            self._engine = "compiled"
        else:
            self._engine = "numba"
        self._counter = None
        self._warm = False
        self._layout = None  # of the arguments that vary: the controller's record and the graph
        self._graph_layout = None

    # ------------------------------------------------------------------ reading
    @property
    def scenario(self) -> Scenario:
        return self.world.scenario

    @property
    def seed(self) -> int:
        return self.world.seed

    @property
    def sumo_fleet(self):
        """The :class:`ctograph.sumo.SumoFleet` of a ``sumo`` run (None for other motions)."""
        return self._fleet

    @property
    def t(self) -> int:
        """Steps done so far."""
        return int(self._state.clock[STEP])

    @property
    def done(self) -> bool:
        """Whether all T steps have been run."""
        return self.t >= self.scenario.n_steps

    @property
    def next_update(self) -> int | None:
        """The next step, from the current one on, at which a command is issued (None: none)."""
        t, s = self.t, self.scenario
        if t >= s.n_steps:
            return None
        if self._rules.lossy:
            return t
        nxt = -(-t // s.period) * s.period
        return nxt if nxt < s.n_steps else None

    @property
    def state(self) -> StateView:
        """A read-only view of the current state (the same view a controller is handed).

        Its arrays are views of the simulation's own: they follow later steps
        (copy what you want to keep).
        """
        return self._view()

    def _view(self) -> StateView:
        st = self._state
        tg = st.targets
        t = self.t
        return StateView(
            step=t,
            plan_index=int(st.clock[COMMANDS]),
            observers=_read_only(st.observers),
            destinations=_read_only(st.destinations),
            targets=_read_only(st.target_xy),
            target_prev=_read_only(tg.prev),
            target_next=_read_only(tg.next),
            target_offset=_read_only(tg.offset),
            target_length=_read_only(tg.length),
            counts=_read_only(self._counts[:t]),
            graph=self.world.graph,
            scenario=self.scenario,
            rng=self._rng,
            controller_key=int(self._keys.controller),
            traffic=st.traffic,
        )

    # ----------------------------------------------------------------- stepping
    def compile(self) -> None:
        """Compile (or load from the cache) the kernels this run needs, without stepping."""
        from ctograph._kernels.loop import physics_nb  # noqa: F401  (imported for numba)

        if self.backend == "numpy":
            return
        if self._engine == "compiled":
            self._run_loop(0)
        else:
            self._ensure_counter()
        self._warm = True

    def _layout_of_graph(self) -> tuple:
        # What varies between simulations in the layout of the kernels' arguments: all else
        # is built by this class with fixed dtypes and layouts (see __init__).
        if self._graph_layout is None:
            self._graph_layout = layout((self._graph,))
        return self._graph_layout

    def _layout_of_record(self) -> tuple:
        if self._layout is None:
            self._layout = (*self._layout_of_graph(), *layout((self._params,)))
        return self._layout

    def _run_loop(self, n_steps: int) -> None:
        """``n_steps`` steps of the compiled loop (0: only make sure it is compiled)."""
        args = (self._params, self._work, self._state, self._graph, self._rules, self._keys,
                int(n_steps), self._counts, self._tracks, self._stop)  # fmt: skip
        _fast(self._loop()).call(self._layout_of_record(), *args)

    def _run_compiled(self, k: int) -> None:
        """``k`` steps of the compiled loop, stoppable by Ctrl-C within a fraction of a second.

        A first slice of the steps runs in this thread and times the rest. If
        the rest would take long, it runs in a worker thread (the compiled loop
        releases the GIL) that stops between two steps when asked, while this
        thread waits and stays able to receive KeyboardInterrupt.
        """
        first = min(k, PROBE_STEPS)
        start = time.perf_counter()
        self._run_loop(first)
        rest = k - first
        if not rest:
            return
        if (time.perf_counter() - start) / first * rest < THREAD_AFTER_SECONDS:
            self._run_loop(rest)
            return
        failure = []

        def work():
            try:
                self._run_loop(rest)
            except BaseException as exc:  # re-raised in the calling thread
                failure.append(exc)

        self._stop[0] = 0
        worker = threading.Thread(target=work, name="ctograph-run", daemon=True)
        worker.start()
        try:
            last = time.perf_counter()
            while worker.is_alive():
                worker.join(0.05)
                last = self._report(last)
        except BaseException:
            self._stop[0] = 1  # the loop ends after the step it is in
            worker.join()
            self._stop[0] = 0
            raise
        if failure:
            raise failure[0]

    def _loop(self):
        from ctograph._kernels import loop

        own = type(self.controller).__module__.startswith("ctograph.")
        return loop.run_steps_nb if own else loop.run_steps_uncached_nb

    def _ensure_counter(self):
        if self._counter is None:
            from ctograph._kernels.coverage import counter_nb

            s = self.scenario
            self._counter = counter_nb(
                s.n_observers, s.n_targets, float(s.width), float(s.height),
                float(s.sensor_range),
            )  # fmt: skip
        return self._counter

    def step(self, k: int = 1, destinations=None) -> None:
        """Run ``k`` steps (at most the steps left).

        Parameters
        ----------
        k : int, default 1
            Number of steps, >= 1.
        destinations : array_like of shape (N, 2), optional
            A command from outside for the current step, instead of the
            controller's plan: the current step must be an update step
            (:attr:`next_update`), and the observers that receive this step's
            command (all, for periodic updates) take it, clipped to the field.
            Later update steps within the k steps are planned by the controller.
        """
        if isinstance(k, bool) or not isinstance(k, int | np.integer) or k < 1:
            raise ConfigError(f"k={k!r}: must be an integer >= 1")
        left = self.scenario.n_steps - self.t
        if left <= 0:
            raise RuntimeError(f"the run is over: all {self.scenario.n_steps} steps are done")
        if k > left:
            raise ConfigError(f"k={k}: only {left} steps are left in this run")
        if self._engine == "compiled" and not self._warm:
            self.compile()  # outside the timing: wall_seconds is the run's own time
        start = time.perf_counter()
        k = int(k)
        if destinations is not None:
            self._external_step(destinations)
            k -= 1
        if k:
            if self._engine == "compiled":
                self._run_compiled(k)
            else:
                self._python_steps(k)
        self._wall += time.perf_counter() - start

    def run(self, progress=None) -> RunResult:
        """Run the steps left and return the result.

        Parameters
        ----------
        progress : callable, optional
            ``progress(steps_done, n_steps)``, called about every 0.2 s while a
            long run goes on (not at all for a run of a fraction of a second).
        """
        if not self.done:
            self._progress = progress
            try:
                self.step(self.scenario.n_steps - self.t)
            finally:
                self._progress = None
        return self.result()

    def _report(self, last: float) -> float:
        """Call the progress callback if 0.2 s have passed since ``last``; the new ``last``."""
        now = time.perf_counter()
        if self._progress is not None and now - last >= PROGRESS_SECONDS:
            self._progress(self.t, self.scenario.n_steps)
            return now
        return last

    def _external_step(self, destinations) -> None:
        t = self.t
        if not step_np.is_update_step(t, self._rules):
            raise ConfigError(
                f"destinations: step {t} is not an update step (the next is step "
                f"{self.next_update}; model §4)"
            )
        new = _check_plan(destinations, self.scenario.n_observers, "destinations")
        if self._engine == "numpy":
            st = self._state
            st.clock[COMMANDS] += 1
            step_np.command_np(new, st.destinations, t, self._rules, self._keys.losses)
            self._move_vehicles()
            self._counts[t] = step_np.physics_np(st, self._graph, self._rules, self._keys.branches)
            self._record(t)
        else:
            from ctograph._kernels.loop import command_step_nb

            self._move_vehicles()
            _fast(command_step_nb).call(
                self._layout_of_graph(), new, self._state, self._graph, self._rules, self._keys,
                self._counts, self._tracks,
            )  # fmt: skip

    def _record(self, t: int) -> None:
        """Row t + 1 of the tracks after step t, by the backend's own kernel (if recording)."""
        if not self._tracks.record:
            return
        args = (self._tracks, t + 1, self._state, self._rules.sensor_range)
        if self._engine == "numpy":
            record_np(*args)
        else:
            from ctograph._kernels.record import record_nb

            _fast(record_nb).call((), *args)  # arguments all built by this class: one layout

    def _plan(self) -> np.ndarray:
        """The controller's plan for the current (update) step, checked."""
        st = self._state
        call = int(st.clock[COMMANDS])
        n = self.scenario.n_observers
        if self._compiled:
            out = np.empty((n, 2))
            cls = type(self.controller)
            args = (self._params, self._work, call, self._keys.controller, st, self._graph,
                    self._rules, out)  # fmt: skip
            if self._engine == "numpy":
                cls.twin(*args)
            else:
                _fast(cls.kernel).call(self._layout_of_record(), *args)
            return out
        view = self._view()
        if not self._reset_done:
            self.controller.reset(view)
            self._reset_done = True
        ctrl = self.controller
        who = f"controller {ctrl.name or type(ctrl).__name__!r}"
        return _check_plan(ctrl.plan(view), n, who)

    def _python_steps(self, k: int) -> None:
        st, rules, keys, graph = self._state, self._rules, self._keys, self._graph
        if self._engine == "numpy":
            command, physics, extra = step_np.command_np, step_np.physics_np, ()
        else:
            from ctograph._kernels.loop import command_nb, physics_nb

            key = self._layout_of_graph()
            command = functools.partial(_fast(command_nb).call, key)
            physics = functools.partial(_fast(physics_nb).call, key)
            extra = (self._ensure_counter(),)
        last = time.perf_counter()
        for _ in range(k):
            last = self._report(last)
            t = int(st.clock[STEP])
            if step_np.is_update_step(t, rules):
                new = self._plan()
                st.clock[COMMANDS] += 1
                command(new, st.destinations, t, rules, keys.losses)
            self._move_vehicles()
            self._counts[t] = physics(st, graph, rules, keys.branches, *extra)
            self._record(t)

    def _move_vehicles(self) -> None:
        """Sub-step 3 of a ``sumo`` run, before the compiled rest of the step: one SUMO step."""
        if self._fleet is None:
            return
        st = self._state
        backend = "numpy" if self._engine == "numpy" else "numba"
        self._fleet.advance(self.world.graph, st.targets, st.target_xy, backend)
        if st.clock[STEP] + 1 >= self.scenario.n_steps:
            self._fleet.close()  # the last step: SUMO is free for the next run of the process

    # ------------------------------------------------------------------ results
    def result(self) -> RunResult:
        """The :class:`RunResult` of the finished run (identical to ``simulate``'s)."""
        if not self.done:
            raise RuntimeError(
                f"the run is not over: {self.t} of {self.scenario.n_steps} steps done "
                "(sim.run() finishes it)"
            )
        counts = self._counts.copy()
        s = self.scenario
        tracks = self._tracks
        return RunResult(
            scenario=s,
            controller=self.spec,
            seed=self.seed,
            counts=counts,
            anot=metric.anot(counts),
            rho=metric.rho(counts, s.n_targets),
            wall_seconds=self._wall,
            n_plans=int(self._state.clock[COMMANDS]),
            backend=self._engine,
            version=__version__,
            graph=self.world.graph,
            observers=tracks.observers.copy() if tracks.record else None,
            targets=tracks.targets.copy() if tracks.record else None,
            destinations=tracks.destinations.copy() if tracks.record else None,
            observed=tracks.observed.copy() if tracks.record else None,
            target_edges=tracks.edges.copy() if tracks.record else None,
        )

    # ---------------------------------------------------------------- branching
    def snapshot(self) -> Snapshot:
        """A copy of the whole state (controller and its memory included), to restore later."""
        if self._fleet is not None:
            raise RuntimeError(
                "snapshot: a target_motion='sumo' run cannot be branched (its vehicles live in "
                "the one SUMO of this process)"
            )
        return Snapshot(
            world=self.world,
            spec=self.spec,
            backend=self.backend,
            state=self._state.copy(),
            counts=self._counts.copy(),
            tracks=self._tracks.copy(),
            controller=copy.deepcopy(self.controller),
            rng=copy.deepcopy(self._rng),
            reset_done=self._reset_done,
            wall_seconds=self._wall,
        )

    @classmethod
    def restore(cls, snapshot: Snapshot) -> Simulation:
        """A new simulation that continues from ``snapshot`` (which stays as it was)."""
        sim = cls.__new__(cls)
        w = snapshot.world
        sim.spec = snapshot.spec
        sim.controller = copy.deepcopy(snapshot.controller)
        sim.world = w
        sim.backend = snapshot.backend
        sim._graph = w.graph.csr
        sim._rules = rules_of(w.scenario)
        st = w.streams
        sim._keys = Keys(
            np.uint64(st.branches_key), np.uint64(st.losses_key), np.uint64(st.controller_key)
        )
        sim._state = snapshot.state.copy()
        sim._counts = snapshot.counts.copy()
        sim._tracks = snapshot.tracks.copy()
        sim._rng = copy.deepcopy(snapshot.rng)
        sim._stop = np.zeros(1, dtype=np.int64)
        sim._progress = None
        sim._reset_done = snapshot.reset_done
        sim._wall = snapshot.wall_seconds
        sim._fleet = None
        sim._setup_controller()
        return sim

    def __repr__(self) -> str:
        return (
            f"Simulation(controller={self.spec.name!r}, seed={self.seed}, "
            f"step={self.t}/{self.scenario.n_steps}, backend={self.backend!r})"
        )


def simulate(
    scenario: Scenario | None = None,
    controller: str | ControllerSpec | Controller | None = None,
    seed: int = 0,
    *,
    record: bool = False,
    backend: str = "compiled",
    world: World | None = None,
) -> RunResult:
    """Run one whole simulation: ``Simulation(...).run()``.

    Parameters
    ----------
    scenario : Scenario, optional
        The world; the model's defaults if omitted.
    controller : str, ControllerSpec or Controller, optional
        A registered name (with its default parameters), a spec, or an
        instance; the default controller (``hchp``) if omitted.
    seed : int, default 0
        Fixes the graph, the start, the target trajectories and all draws.
    record : bool, default False
        Keep each step's positions, destinations, target edges and which targets
        were observed in the result.
    backend : {"compiled", "numba", "numpy"}, default "compiled"
        See :data:`BACKENDS`; with a compiled controller, ``compiled`` runs
        the T steps as one compiled call.
    world : World, optional
        A prebuilt ``World.build(scenario, seed)`` to reuse.

    Returns
    -------
    RunResult

    Examples
    --------
    >>> import ctograph
    >>> r = ctograph.simulate(ctograph.Scenario(n_steps=50), controller="hold", seed=1)
    >>> 0.0 <= r.rho <= 1.0
    True
    """
    sim = Simulation(scenario, controller, seed, backend=backend, record=record, world=world)
    return sim.run()
