"""The simulation loop (SPEC.md section 5): scenario + seed + controller -> RunResult.

For t = 0 .. T-1: (1) on an update step the controller plans and the
observers that receive the command take its destinations; (2) observers
move; (3) targets move; (4) count_t is taken.

Built-in controllers run as one compiled loop (``_kernels.loop.run_nb``).
User-written controllers, and ``backend="numpy"`` (the readable reference),
run the same steps in a Python loop; both give identical counts.
"""

from __future__ import annotations

import time

import numpy as np

from ctograph import __version__, metric, observers, schedule, targets
from ctograph.config import Scenario
from ctograph.controllers import Controller, StateView, make
from ctograph.controllers.compiled import CompiledController
from ctograph.result import RunResult
from ctograph.world import World

BACKENDS = ("compiled", "numba", "numpy")


class ControllerOutputError(RuntimeError):
    """A controller returned something that is not N x 2 finite destinations."""


def _controller_for(scenario: Scenario, controller) -> tuple[Scenario, Controller]:
    if controller is None:
        return scenario, make(scenario.algorithm, **scenario.params)
    if isinstance(controller, str):
        scenario = scenario.replace(algorithm=controller)
        return scenario, make(scenario.algorithm, **scenario.params)
    if isinstance(controller, Controller):
        if controller.name and controller.name in _registered():
            scenario = scenario.replace(algorithm=controller.name, params=controller.params)
        return scenario, controller
    raise TypeError(f"controller must be a name or a Controller, not {type(controller).__name__}")


def _registered():
    from ctograph.controllers import available

    return available()


def simulate(
    scenario: Scenario | None = None,
    controller: str | Controller | None = None,
    seed: int = 0,
    *,
    record: bool = False,
    backend: str = "compiled",
    world: World | None = None,
) -> RunResult:
    """Run one simulation.

    Parameters
    ----------
    scenario : Scenario, optional
        The configuration; SPEC.md's defaults if omitted.
    controller : str or Controller, optional
        A registered name (overrides ``scenario.algorithm``, with that
        controller's default parameters) or a controller instance; by default
        ``scenario.algorithm`` with ``scenario.params``.
    seed : int, default 0
        Fixes the graph, the start, the target trajectories and all draws.
    record : bool, default False
        Keep the (T+1, N, 2) and (T+1, M, 2) trajectories in the result.
    backend : {"compiled", "numba", "numpy"}, default "compiled"
        ``compiled``: one compiled loop when the controller has a kernel
        (else falls back to ``numba``); ``numba``: Python loop over compiled
        step kernels; ``numpy``: Python loop over the NumPy reference twins.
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
    if backend not in BACKENDS:
        from ctograph.constraints import ConfigError

        raise ConfigError(f"backend={backend!r}: must be one of {', '.join(BACKENDS)}")
    scenario = Scenario() if scenario is None else scenario
    scenario, ctrl = _controller_for(scenario, controller)
    if (
        world is None
        or world.scenario.replace(algorithm="hold") != scenario.replace(algorithm="hold")
        or world.seed != seed
    ):
        world = World.build(scenario, seed)
    if isinstance(ctrl, CompiledController) and backend == "compiled":
        return _run_compiled(world, scenario, ctrl, record)
    if isinstance(ctrl, CompiledController):
        ctrl.backend = "numpy" if backend == "numpy" else "numba"
    return _run_python(world, scenario, ctrl, record, "numpy" if backend == "numpy" else "numba")


def _run_compiled(world: World, scenario: Scenario, ctrl: CompiledController, record: bool):
    from ctograph._kernels.loop import run_nb

    s = scenario
    g = world.graph
    t_state = world.targets.copy()
    obs = np.array(world.observers, dtype=np.float64)
    dest = obs.copy()
    T, N, M = s.n_steps, s.n_observers, s.n_targets
    counts = np.zeros(T, dtype=np.int64)
    shape_o, shape_t = ((T + 1, N, 2), (T + 1, M, 2)) if record else ((1, N, 2), (1, M, 2))
    obs_track = np.zeros(shape_o)
    tgt_track = np.zeros(shape_t)
    n_float, n_int = ctrl.workspace(s)
    work_f = np.zeros(max(1, n_float))
    work_i = np.zeros(max(1, n_int), dtype=np.int64)
    params = np.ascontiguousarray(ctrl.kernel_params(s), dtype=np.float64)
    st = world.streams
    args = (
        ctrl.kernel_id, params, g.xy, g.indptr, g.indices, g.lengths,
        obs, dest, t_state.prev, t_state.next, t_state.offset, t_state.length,
        t_state.decisions,
        float(s.width), float(s.height), float(s.sensor_range), float(s.target_speed),
        float(s.observer_speed), bool(s.u_turns),
    )  # fmt: skip
    if not run_nb.signatures:
        # compile (or load from the cache) with a zero-step run, outside the timing
        run_nb(*args, 0, s.period, s.update == "lossy", float(s.update_rate),
               np.uint64(0), np.uint64(0), np.uint64(0), work_f, work_i, counts, False,
               obs_track, tgt_track)  # fmt: skip
    start = time.perf_counter()
    calls = run_nb(*args, T, s.period, s.update == "lossy", float(s.update_rate),
                   np.uint64(st.branches_key), np.uint64(st.losses_key),
                   np.uint64(st.controller_key), work_f, work_i, counts, record,
                   obs_track, tgt_track)  # fmt: skip
    wall = time.perf_counter() - start
    return _result(
        world, scenario, counts, wall, int(calls), "compiled", record, obs_track, tgt_track
    )


def _result(world, scenario, counts, wall, calls, backend, record, obs_track, tgt_track):
    return RunResult(
        scenario=scenario,
        seed=world.seed,
        counts=counts,
        anot=metric.anot(counts),
        rho=metric.rho(counts, scenario.n_targets),
        wall_seconds=wall,
        n_plans=calls,
        backend=backend,
        version=__version__,
        graph=world.graph,
        observers=obs_track if record else None,
        targets=tgt_track if record else None,
    )


def _read_only(a: np.ndarray) -> np.ndarray:
    v = a.view()
    v.setflags(write=False)
    return v


def _check_output(out, n_observers: int, name: str) -> np.ndarray:
    try:
        dest = np.array(out, dtype=np.float64)
    except (TypeError, ValueError):
        raise ControllerOutputError(f"controller {name!r} returned a non-numeric plan") from None
    if dest.shape != (n_observers, 2):
        raise ControllerOutputError(
            f"controller {name!r} returned shape {dest.shape}, expected ({n_observers}, 2)"
        )
    if not np.isfinite(dest).all():
        raise ControllerOutputError(f"controller {name!r} returned non-finite destinations")
    return dest


def _run_python(world: World, scenario: Scenario, ctrl: Controller, record: bool, backend: str):
    s = scenario
    g = world.graph
    st = world.streams
    rng = np.random.default_rng(st.controller_seed)
    t_state = world.targets.copy()
    obs = np.array(world.observers, dtype=np.float64)
    dest = obs.copy()
    T = s.n_steps
    counts = np.zeros(T, dtype=np.int64)
    tx = targets.positions(g, t_state, backend)
    obs_track = [obs.copy()] if record else None
    tgt_track = [tx.copy()] if record else None
    calls = 0
    start = time.perf_counter()
    for t in range(T):
        if schedule.is_update_step(t, s.update, s.period):
            view = StateView(
                step=t,
                plan_index=calls,
                observers=_read_only(obs),
                destinations=_read_only(dest),
                targets=_read_only(tx),
                target_prev=_read_only(t_state.prev),
                target_next=_read_only(t_state.next),
                target_offset=_read_only(t_state.offset),
                target_length=_read_only(t_state.length),
                graph=g,
                scenario=s,
                rng=rng,
                controller_key=st.controller_key,
            )
            if calls == 0:
                ctrl.reset(view)
            new = _check_output(ctrl.plan(view), s.n_observers, ctrl.name or type(ctrl).__name__)
            calls += 1
            observers.clip_np(new, s.width, s.height)
            take = schedule.receivers(t, s.n_observers, s.update, s.update_rate, st.losses_key)
            dest[take] = new[take]
        observers.move(obs, dest, s.observer_speed, backend)
        targets.advance(g, t_state, s.target_speed, s.u_turns, st.branches_key, backend)
        tx = targets.positions(g, t_state, backend)
        counts[t] = metric.count(obs, tx, s.sensor_range, backend)
        if record:
            obs_track.append(obs.copy())
            tgt_track.append(tx.copy())
    wall = time.perf_counter() - start
    return _result(
        world, scenario, counts, wall, calls, backend, record,
        np.array(obs_track) if record else None, np.array(tgt_track) if record else None,
    )  # fmt: skip
