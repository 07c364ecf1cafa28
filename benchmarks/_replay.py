"""Record the states a controller sees in real runs, then time each planning call on them.

:func:`record` runs a simulation step by step with the compiled step kernels
(the same kernels, in the same order, as the compiled whole-run loop) and keeps
a copy of every state handed to the planner, with the planner's output. The
run's counts are checked against ``ctograph.simulate``, so the states are
exactly those of a real run.

:func:`time_python` replays the calls one by one from Python, timed with
``time.perf_counter_ns()`` around a direct ``plan_nb(...)`` call: this includes
numba's dispatch and argument unboxing (23 arguments), a few microseconds,
which the ``hold`` planner (kind 0, which only copies N points) measures.

:func:`time_compiled` replays them inside compiled code, timed with the CPU's
time-stamp counter read just before and after each ``plan_nb`` call: no
dispatch overhead, the cost a call has inside the whole-run loop.

Both replays start from fresh scratch buffers and call in the run's order, and
check that every output equals the recorded one bit for bit.
"""

from __future__ import annotations

import time

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic

from ctograph import Scenario
from ctograph._kernels.coverage import count_nb
from ctograph._kernels.dispatch import HOLD, plan_nb
from ctograph._kernels.hill_climb import HCHP, perturb_nb
from ctograph._kernels.observers import clip_nb, move_nb
from ctograph._kernels.prediction import predict_packed_nb
from ctograph._kernels.random import uniform_nb
from ctograph._kernels.targets import advance_nb, positions_nb
from ctograph.controllers import make
from ctograph.controllers.compiled import CompiledController
from ctograph.simulation import simulate
from ctograph.world import World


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


class States:
    """Planner inputs at every update step of some runs (stacked arrays, one row per call)."""

    def __init__(self, scenario, name, kind, params, key, n_float, n_int, graph):
        self.scenario = scenario
        self.name = name
        self.kind = kind
        self.params = params
        self.n_float = n_float
        self.n_int = n_int
        self.graph = graph
        self.runs = []  # one dict of stacked arrays per run

    @property
    def n_calls(self) -> int:
        return sum(r["calls"].shape[0] for r in self.runs)


def _controller(scenario, name):
    ctrl = make(name, **(scenario.params if scenario.algorithm == name else {}))
    if not isinstance(ctrl, CompiledController):
        raise TypeError(f"{name!r} has no compiled planner")
    return ctrl


def record(scenario: Scenario, name: str, seeds) -> list[dict]:
    """States and outputs of every planning call of ``name`` in runs of ``seeds``.

    Returns one dict per seed with stacked arrays ``calls`` (S,), ``observers``,
    ``destinations``, ``out`` (S, N, 2), ``targets`` (S, M, 2), ``prev``,
    ``next`` (S, M) int64, ``offset``, ``length`` (S, M), plus ``world``,
    ``params``, ``kind``, ``key`` and the workspace sizes.
    """
    s = scenario.replace(algorithm=name)
    ctrl = _controller(s, name)
    runs = []
    for seed in seeds:
        w = World.build(s, seed)
        g = w.graph
        st = w.streams
        ts = w.targets.copy()
        obs = np.array(w.observers, dtype=np.float64)
        dest = obs.copy()
        n_float, n_int = ctrl.workspace(s)
        work_f = np.zeros(max(1, n_float))
        work_i = np.zeros(max(1, n_int), dtype=np.int64)
        params = np.ascontiguousarray(ctrl.kernel_params(s), dtype=np.float64)
        key = np.uint64(st.controller_key)
        tx = np.empty((s.n_targets, 2))
        new = np.empty((s.n_observers, 2))
        positions_nb(g.xy, ts.prev, ts.next, ts.offset, ts.length, tx)
        keep = {k: [] for k in ("calls", "observers", "destinations", "targets", "prev", "next",
                                "offset", "length", "out")}  # fmt: skip
        counts = np.zeros(s.n_steps, dtype=np.int64)
        lossy = s.update == "lossy"
        calls = 0
        for t in range(s.n_steps):
            if lossy or t % s.period == 0:
                keep["calls"].append(calls)
                keep["observers"].append(obs.copy())
                keep["destinations"].append(dest.copy())
                keep["targets"].append(tx.copy())
                keep["prev"].append(ts.prev.copy())
                keep["next"].append(ts.next.copy())
                keep["offset"].append(ts.offset.copy())
                keep["length"].append(ts.length.copy())
                plan_nb(ctrl.kernel_id, params, calls, key, obs, dest, tx, ts.prev, ts.next,
                        ts.offset, ts.length, g.xy, g.indptr, g.indices, g.lengths,
                        float(s.width), float(s.height), float(s.sensor_range),
                        float(s.target_speed), bool(s.u_turns), work_f, work_i, new)  # fmt: skip
                keep["out"].append(new.copy())
                calls += 1
                clip_nb(new, float(s.width), float(s.height))
                for k in range(s.n_observers):
                    if not lossy or uniform_nb(np.uint64(st.losses_key), t, k) < s.update_rate:
                        dest[k] = new[k]
            move_nb(obs, dest, float(s.observer_speed))
            advance_nb(g.indptr, g.indices, g.lengths, ts.prev, ts.next, ts.offset, ts.length,
                       ts.decisions, float(s.target_speed), bool(s.u_turns),
                       np.uint64(st.branches_key))  # fmt: skip
            positions_nb(g.xy, ts.prev, ts.next, ts.offset, ts.length, tx)
            counts[t] = count_nb(obs, tx, float(s.sensor_range))
        real = simulate(s, name, seed=seed, world=w)
        if not np.array_equal(real.counts, counts):
            raise AssertionError(f"{name} seed {seed}: recorded run differs from simulate()")
        run = {k: np.ascontiguousarray(np.array(v)) for k, v in keep.items()}
        run.update(world=w, params=params, kind=ctrl.kernel_id, key=key,
                   n_float=n_float, n_int=n_int, scenario=s)  # fmt: skip
        runs.append(run)
    return runs


def _args(run, i, work_f, work_i, out, kind=None, params=None):
    s = run["scenario"]
    g = run["world"].graph
    return (
        run["kind"] if kind is None else kind,
        run["params"] if params is None else params,
        int(run["calls"][i]), run["key"],
        run["observers"][i], run["destinations"][i], run["targets"][i],
        run["prev"][i], run["next"][i], run["offset"][i], run["length"][i],
        g.xy, g.indptr, g.indices, g.lengths,
        float(s.width), float(s.height), float(s.sensor_range), float(s.target_speed),
        bool(s.u_turns), work_f, work_i, out,
    )  # fmt: skip


def time_python(runs, repeats: int = 3, as_hold: bool = False, cpu: bool = False) -> np.ndarray:
    """Nanoseconds of each call, timed from Python; shape (repeats, total calls).

    ``as_hold`` times the ``hold`` planner (kind 0) on the same states and
    arguments instead: the dispatch overhead. ``cpu`` reads this thread's CPU
    time (``time.thread_time_ns``) instead of the wall clock, so time spent
    preempted by other processes does not count.
    """
    total = sum(r["calls"].shape[0] for r in runs)
    ns = np.empty((repeats, total), dtype=np.int64)
    clock = time.thread_time_ns if cpu else time.perf_counter_ns
    for rep in range(repeats):
        col = 0
        for run in runs:
            work_f = np.zeros(max(1, run["n_float"]))
            work_i = np.zeros(max(1, run["n_int"]), dtype=np.int64)
            out = np.empty_like(run["out"][0])
            kind = HOLD if as_hold else None
            calls = [_args(run, i, work_f, work_i, out, kind) for i in range(run["calls"].shape[0])]
            for i, a in enumerate(calls):
                t0 = clock()
                plan_nb(*a)
                t1 = clock()
                ns[rep, col] = t1 - t0
                col += 1
                if not as_hold and not np.array_equal(out, run["out"][i]):
                    raise AssertionError(f"replayed call {i} differs from the recorded one")
    return ns


@njit(cache=True)
def _replay_nb(kind, params, key, calls, obs, dest, tx, prev, nxt, offset, length, xy, indptr,
               indices, lengths, width, height, sensor_range, target_speed, u_turns, work_f,
               work_i, outs, ticks):  # fmt: skip
    out = np.empty((obs.shape[1], 2))
    for i in range(calls.shape[0]):
        c0 = cycles_nb()
        plan_nb(kind, params, calls[i], key, obs[i], dest[i], tx[i], prev[i], nxt[i], offset[i],
                length[i], xy, indptr, indices, lengths, width, height, sensor_range,
                target_speed, u_turns, work_f, work_i, out)  # fmt: skip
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
            s = run["scenario"]
            g = run["world"].graph
            n = run["calls"].shape[0]
            ticks = np.zeros(n, dtype=np.uint64)
            outs = np.empty_like(run["out"])
            _replay_nb(HOLD if as_hold else run["kind"], run["params"], run["key"],
                       run["calls"], run["observers"], run["destinations"], run["targets"],
                       run["prev"], run["next"], run["offset"], run["length"],
                       g.xy, g.indptr, g.indices, g.lengths, float(s.width), float(s.height),
                       float(s.sensor_range), float(s.target_speed), bool(s.u_turns),
                       np.zeros(max(1, run["n_float"])),
                       np.zeros(max(1, run["n_int"]), dtype=np.int64), outs, ticks)  # fmt: skip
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


def stages(runs, hz: float, repeats: int = 3) -> dict:
    """Median time of the perturbation and the prediction stages of the hill climbers' calls.

    Calls ``_kernels.hill_climb.perturb_nb`` and ``_kernels.prediction.predict_packed_nb``
    as ``plan_hill_climb_nb`` does (parameter vector layout of
    ``_kernels.hill_climb``), on the recorded states; the rest of a call
    (scoring and selection) is the whole call minus these. Returns microseconds.
    """
    run0 = runs[0]
    p = run0["params"]
    variant, n_cand, max_paths = int(p[0]), int(p[1]), int(p[6])
    s = run0["scenario"]
    distance = float(s.target_speed) * float(p[5])
    predict = variant == HCHP and distance > 0.0
    perturb_t, predict_t = [], []
    for _ in range(repeats):
        for run in runs:
            g = run["world"].graph
            ticks = np.zeros((run["calls"].shape[0], 2), dtype=np.uint64)
            _stages_nb(run["observers"], run["prev"], run["next"], run["offset"], run["length"],
                       run["calls"], run["key"], n_cand, float(p[2]), p[3] != 0.0,
                       float(s.width), float(s.height), g.xy, g.indptr, g.indices, g.lengths,
                       distance, bool(s.u_turns), max_paths, predict, ticks)  # fmt: skip
            perturb_t.append(ticks[:, 0].astype(np.float64) / hz * 1e6)
            predict_t.append(ticks[:, 1].astype(np.float64) / hz * 1e6)
    return {
        "perturb_us_median": float(np.median(np.concatenate(perturb_t))),
        "predict_us_median": float(np.median(np.concatenate(predict_t))) if predict else 0.0,
    }


@njit(cache=True)
def _stages_nb(obs, prev, nxt, offset, length, calls, key, n_cand, delta, single, width, height,
               xy, indptr, indices, lengths, distance, u_turns, max_paths, predict,
               ticks):  # fmt: skip
    n_obs = obs.shape[1]
    n_tgt = prev.shape[1]
    cand = np.empty((n_cand, n_obs, 2))
    pts = np.empty((n_tgt * max_paths, 2))
    weights = np.empty(n_tgt * max_paths)
    counts = np.empty(n_tgt, dtype=np.int64)
    first = np.empty(n_tgt, dtype=np.int64)
    for i in range(calls.shape[0]):
        c0 = cycles_nb()
        perturb_nb(obs[i], n_cand, delta, single, key, calls[i], width, height, cand)
        c1 = cycles_nb()
        if predict:
            predict_packed_nb(xy, indptr, indices, lengths, prev[i], nxt[i], offset[i], length[i],
                              distance, u_turns, max_paths, pts, weights, first,
                              counts)  # fmt: skip
        c2 = cycles_nb()
        ticks[i, 0] = c1 - c0
        ticks[i, 1] = c2 - c1
