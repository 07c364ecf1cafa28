"""Record the states a controller sees in real runs, then time each planning call on them.

:func:`record` runs a simulation step by step with the compiled step kernels
(``_kernels.loop.command_nb`` and ``physics_nb``, in the order of the compiled
whole-run loop) and keeps a copy of the state handed to the planner at every
update step, with the planner's output. The run's counts are checked against
``ctograph.simulate``, so the states are exactly those of a real run.

Every call goes through ``ctograph._kernels.planner.plan(params, work, call,
key, state, graph, rules, out)``, which picks the planner by the type of its
parameter record (``KMeansParams``, ``HillClimbParams``, ...):

:func:`time_python` replays the calls one by one from Python, timed with
``time.perf_counter_ns()`` around each call, made as ``Simulation`` makes it
from Python: through the compiled entry point of the arguments' layout
(``_kernels.fastcall``), so the unboxing of its 8 arguments (records of arrays)
is included but not numba's typing of them; the ``hold`` planner (which only
copies N points) measures that overhead on the same states.

:func:`time_compiled` replays them inside compiled code, timed with the CPU's
time-stamp counter read just before and after each ``plan`` call: the replay
loop is compiled per controller (``plan`` resolves the planner while
compiling), so there is no dispatch, the cost a call has inside the whole-run
loop.

Both replays start from fresh scratch buffers and call in the run's order, and
check that every output equals the recorded one bit for bit.

:func:`stages` times the perturbation and the prediction of the hill climbers
apart; the prediction kernel is called in one place only, :func:`predict_nb`.
"""

from __future__ import annotations

import time

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic

from ctograph import Scenario
from ctograph._kernels.baselines import HoldParams
from ctograph._kernels.coverage import counter_nb
from ctograph._kernels.fastcall import FastCall, layout
from ctograph._kernels.hill_climb import HCHP, HillClimbParams, perturb_nb
from ctograph._kernels.loop import command_nb, is_update_nb, physics_nb
from ctograph._kernels.planner import kernel_of, plan
from ctograph._kernels.prediction import predict_packed_nb
from ctograph._kernels.state import COMMANDS, STEP, Keys, State, TargetState, new_work
from ctograph._kernels.traffic import no_traffic_nb
from ctograph.controllers import ControllerSpec
from ctograph.controllers.compiled import CompiledController, rules_of
from ctograph.simulation import simulate
from ctograph.targets import positions_np
from ctograph.world import World

#: The arrays of a planner's input kept per call (stacked: one row per call).
FIELDS = ("observers", "destinations", "target_xy", "prev", "next", "offset", "length",
          "decisions")  # fmt: skip


@intrinsic
def _readcyclecounter(typingctx):
    sig = types.uint64()

    def codegen(context, builder, signature, args):
        fnty = ir.FunctionType(ir.IntType(64), [])
        fn = cgutils.get_or_insert_function(builder.module, fnty, "llvm.readcyclecounter")
        return builder.call(fn, [])

    return sig, codegen


@njit(cache=True)
def cycles_nb():
    """The time-stamp counter (x86 ``rdtsc``), ticks."""
    return _readcyclecounter()


def tsc_hz(seconds: float = 0.2, repeats: int = 5) -> float:
    """Ticks per second of :func:`cycles_nb`, calibrated against ``perf_counter_ns``."""
    cycles_nb()
    rates = []
    for _ in range(repeats):
        t0, c0 = time.perf_counter_ns(), cycles_nb()
        time.sleep(seconds / repeats)
        t1, c1 = time.perf_counter_ns(), cycles_nb()
        rates.append((c1 - c0) / ((t1 - t0) * 1e-9))
    return float(np.median(rates))


def compiled_controller(controller) -> tuple[ControllerSpec, CompiledController]:
    """The spec and a new instance of ``controller`` (a name, a spec or an instance)."""
    spec = ControllerSpec.of(controller)
    ctrl = controller if isinstance(controller, CompiledController) else spec.make()
    if not isinstance(ctrl, CompiledController):
        raise TypeError(f"{spec.name!r} has no compiled planner")
    return spec, ctrl


def _initial_state(world: World) -> State:
    targets = world.targets.copy()
    observers = np.array(world.observers, dtype=np.float64)
    return State(observers, observers.copy(), targets, positions_np(world.graph, targets),
                 np.zeros(2, dtype=np.int64))  # fmt: skip


def _keys(world: World) -> Keys:
    st = world.streams
    return Keys(np.uint64(st.branches_key), np.uint64(st.losses_key),
                np.uint64(st.controller_key))  # fmt: skip


def record(scenario: Scenario, controller, seeds) -> list[dict]:
    """States and outputs of every planning call of ``controller`` in runs of ``seeds``.

    ``controller`` is a name, a :class:`ControllerSpec` or a compiled
    controller instance. Returns one dict per seed with the stacked arrays
    ``calls`` (S,) int64, ``observers``, ``destinations``, ``out`` (S, N, 2),
    ``target_xy`` (S, M, 2), ``prev``, ``next``, ``decisions`` (S, M) int64,
    ``offset``, ``length`` (S, M), plus ``world``, ``scenario``, ``spec``,
    ``params`` (the record), ``graph``, ``rules``, ``key`` and the workspace
    sizes ``n_float``, ``n_int``.
    """
    spec, ctrl = compiled_controller(controller)
    s = scenario
    params = ctrl.params_record(s)
    n_float, n_int = ctrl.workspace(s)
    rules = rules_of(s)
    runs = []
    for seed in seeds:
        w = World.build(s, seed)
        graph = w.graph.csr
        keys = _keys(w)
        state = _initial_state(w)
        work = new_work(n_float, n_int)
        counter = counter_nb(s.n_observers, s.n_targets, rules.width, rules.height,
                             rules.sensor_range)  # fmt: skip
        new = np.empty((s.n_observers, 2))
        counts = np.zeros(s.n_steps, dtype=np.int64)
        keep = {k: [] for k in ("calls", "out", *FIELDS)}
        clock = state.clock
        for _ in range(s.n_steps):
            t = int(clock[STEP])
            if is_update_nb(t, rules):
                call = int(clock[COMMANDS])
                keep["calls"].append(call)
                for k, a in zip(FIELDS, _arrays(state), strict=True):
                    keep[k].append(a.copy())
                plan(params, work, call, keys.controller, state, graph, rules, new)
                keep["out"].append(new.copy())
                clock[COMMANDS] += 1
                command_nb(new, state.destinations, t, rules, keys.losses)
            counts[t] = physics_nb(state, graph, rules, keys.branches, counter)
        real = simulate(s, spec, seed=seed, world=w)
        if not np.array_equal(real.counts, counts):
            raise AssertionError(f"{spec.name} seed {seed}: recorded run differs from simulate()")
        run = {k: np.ascontiguousarray(np.array(v)) for k, v in keep.items()}
        run["calls"] = run["calls"].astype(np.int64)
        run.update(world=w, scenario=s, spec=spec, params=params, graph=graph, rules=rules,
                   key=keys.controller, n_float=n_float, n_int=n_int)  # fmt: skip
        runs.append(run)
    return runs


def _arrays(state: State):
    """The arrays of a state in the order of :data:`FIELDS`."""
    tg = state.targets
    return (state.observers, state.destinations, state.target_xy, tg.prev, tg.next, tg.offset,
            tg.length, tg.decisions)  # fmt: skip


def state_of(run: dict, i: int) -> State:
    """The recorded state of call ``i`` of ``run`` as a :class:`State` record (views)."""
    tg = TargetState(run["prev"][i], run["next"][i], run["offset"][i], run["length"][i],
                     run["decisions"][i])  # fmt: skip
    clock = np.array([-1, run["calls"][i]], dtype=np.int64)  # planners read neither slot
    return State(run["observers"][i], run["destinations"][i], tg, run["target_xy"][i], clock)


def time_python(runs, repeats: int = 3, as_hold: bool = False, cpu: bool = False) -> np.ndarray:
    """Nanoseconds of each call, timed from Python; shape (repeats, total calls).

    ``as_hold`` times the ``hold`` planner on the same states and arguments
    instead: the dispatch overhead. ``cpu`` reads this thread's CPU time
    (``time.thread_time_ns``) instead of the wall clock, so time spent
    preempted by other processes does not count.
    """
    total = sum(r["calls"].shape[0] for r in runs)
    ns = np.empty((repeats, total), dtype=np.int64)
    clock = time.thread_time_ns if cpu else time.perf_counter_ns
    for rep in range(repeats):
        col = 0
        for run in runs:
            work = new_work(run["n_float"], run["n_int"])
            out = np.empty_like(run["out"][0])
            params = HoldParams() if as_hold else run["params"]
            graph, rules, key = run["graph"], run["rules"], run["key"]
            calls = [(params, work, int(run["calls"][i]), key, state_of(run, i), graph, rules,
                      out) for i in range(run["calls"].shape[0])]  # fmt: skip
            # called as Simulation calls a kernel: through the entry point of the arguments'
            # layout, typed once (``_kernels.fastcall``)
            fast = FastCall(kernel_of(type(params)))
            key = layout(calls[0]) if calls else None
            for i, a in enumerate(calls):
                t0 = clock()
                fast.call(key, *a)
                t1 = clock()
                ns[rep, col] = t1 - t0
                col += 1
                if not as_hold and not np.array_equal(out, run["out"][i]):
                    raise AssertionError(f"replayed call {i} differs from the recorded one")
    return ns


@njit(cache=True)
def _replay_nb(params, work, key, calls, obs, dest, tx, prev, nxt, offset, length, decisions,
               graph, rules, outs, ticks):  # fmt: skip
    out = np.empty((obs.shape[1], 2))
    clock = np.zeros(2, dtype=np.int64)
    for i in range(calls.shape[0]):
        clock[1] = calls[i]
        # every field given: a NamedTuple's defaults are not filled in inside compiled code
        state = State(obs[i], dest[i], TargetState(prev[i], nxt[i], offset[i], length[i],
                      decisions[i]), tx[i], clock, no_traffic_nb())  # fmt: skip
        c0 = cycles_nb()
        plan(params, work, calls[i], key, state, graph, rules, out)
        c1 = cycles_nb()
        ticks[i] = c1 - c0
        for k in range(out.shape[0]):
            outs[i, k, 0] = out[k, 0]
            outs[i, k, 1] = out[k, 1]


def time_compiled(runs, hz: float, repeats: int = 3, as_hold: bool = False) -> np.ndarray:
    """Nanoseconds of each call timed inside compiled code; shape (repeats, total calls)."""
    total = sum(r["calls"].shape[0] for r in runs)
    ns = np.empty((repeats, total))
    for rep in range(repeats):
        col = 0
        for run in runs:
            n = run["calls"].shape[0]
            ticks = np.zeros(n, dtype=np.uint64)
            outs = np.empty_like(run["out"])
            _replay_nb(HoldParams() if as_hold else run["params"],
                       new_work(run["n_float"], run["n_int"]), run["key"], run["calls"],
                       *(run[k] for k in FIELDS), run["graph"], run["rules"], outs,
                       ticks)  # fmt: skip
            if not as_hold and not np.array_equal(outs, run["out"]):
                raise AssertionError("compiled replay differs from the recorded calls")
            ns[rep, col : col + n] = ticks.astype(np.float64) / hz * 1e9
            col += n
    return ns


@njit(cache=True)
def _empty_ticks_nb(n, ticks):
    for i in range(n):
        c0 = cycles_nb()
        c1 = cycles_nb()
        ticks[i] = c1 - c0


def timer_overhead_ns(hz: float, n: int = 100_000) -> float:
    """Median cost of reading the counter twice, nanoseconds."""
    ticks = np.zeros(n, dtype=np.uint64)
    _empty_ticks_nb(n, ticks)
    return float(np.median(ticks.astype(np.float64)) / hz * 1e9)


# --------------------------------------------------------------------------------------
# Stages of the hill climbers' calls


@njit(cache=True)
def predict_nb(graph, targets, distance, u_turns, max_paths, pts, weights, first, counts):
    """``hchp``'s prediction of ``targets`` (a TargetState) ``distance`` ahead, packed.

    The only call of ``_kernels.prediction.predict_packed_nb`` in the
    benchmarks, written as ``plan_hill_climb_nb`` calls it: when its signature
    changes, this is the one place to follow. ``pts`` (M * max_paths, 2),
    ``weights`` (M * max_paths,), ``first`` and ``counts`` (M,) are written;
    returns the number of points.
    """
    return predict_packed_nb(
        graph, targets, distance, u_turns, max_paths, pts, weights, first, counts
    )


@njit(cache=True)
def _stages_nb(params, key, calls, obs, dest, prev, nxt, offset, length, decisions, graph, rules,
               predict, ticks):  # fmt: skip
    n_obs = obs.shape[1]
    n_tgt = prev.shape[1]
    n_cand = params.n_candidates
    max_paths = params.max_paths
    distance = rules.target_speed * params.horizon
    cand = np.empty((n_cand, n_obs, 2))
    pts = np.empty((n_tgt * max_paths, 2))
    weights = np.empty(n_tgt * max_paths)
    counts = np.empty(n_tgt, dtype=np.int64)
    first = np.empty(n_tgt, dtype=np.int64)
    for i in range(calls.shape[0]):
        base = dest[i] if params.from_destinations else obs[i]
        c0 = cycles_nb()
        perturb_nb(base, n_cand, params.delta, params.single, key, calls[i], rules.width,
                   rules.height, cand)  # fmt: skip
        c1 = cycles_nb()
        if predict:
            tg = TargetState(prev[i], nxt[i], offset[i], length[i], decisions[i])
            predict_nb(graph, tg, distance, rules.u_turns, max_paths, pts, weights, first, counts)
        c2 = cycles_nb()
        ticks[i, 0] = c1 - c0
        ticks[i, 1] = c2 - c1


def stages(runs, hz: float, repeats: int = 3) -> dict:
    """Median time of the perturbation and the prediction stages of the hill climbers' calls.

    Calls ``_kernels.hill_climb.perturb_nb`` and (through :func:`predict_nb`)
    the packed prediction as ``plan_hill_climb_nb`` does, with the fields of
    its :class:`HillClimbParams`, on the recorded states; the rest of a call
    (scoring and selection) is the whole call minus these. Returns microseconds.
    """
    p = runs[0]["params"]
    if not isinstance(p, HillClimbParams):
        raise TypeError(f"stages: {type(p).__name__} is not a hill climber's record")
    rules = runs[0]["rules"]
    predict = p.variant == HCHP and p.horizon > 0 and rules.target_speed * p.horizon > 0.0
    perturb_t, predict_t = [], []
    for _ in range(repeats):
        for run in runs:
            ticks = np.zeros((run["calls"].shape[0], 2), dtype=np.uint64)
            _stages_nb(p, run["key"], run["calls"], run["observers"], run["destinations"],
                       run["prev"], run["next"], run["offset"], run["length"], run["decisions"],
                       run["graph"], rules, predict, ticks)  # fmt: skip
            perturb_t.append(ticks[:, 0].astype(np.float64) / hz * 1e6)
            predict_t.append(ticks[:, 1].astype(np.float64) / hz * 1e6)
    return {
        "perturb_us_median": float(np.median(np.concatenate(perturb_t))),
        "predict_us_median": float(np.median(np.concatenate(predict_t))) if predict else 0.0,
    }
