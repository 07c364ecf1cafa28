"""What recording costs, and that an unrecorded run costs what it did before recording grew.

Recording keeps, besides the positions, each step's destinations, target edges
and observer counts per target (``Tracks``). The run loop writes them only when
``tracks.record``; an unrecorded run must be exactly as fast as with the
earlier two-array tracks. This script compiles, in one process, the run loop
as it was before (:func:`_run_steps_before`: the same body, the earlier
``Tracks`` of two arrays) and the package's loop, both uncached, and times
them on the same ``hold`` state alternately (paired: load on the machine hits
both alike). It also times the recorded loop, per step.

Usage::

    python benchmarks/bench_record.py [--steps 200000] [--repeats 15]
"""

from __future__ import annotations

import argparse
import time
from typing import NamedTuple

import _common

_common.setup_env()

import numpy as np  # noqa: E402
from numba import njit  # noqa: E402

from ctograph import Scenario, Simulation  # noqa: E402
from ctograph._kernels import JIT_OPTIONS  # noqa: E402
from ctograph._kernels.coverage import counter_nb  # noqa: E402
from ctograph._kernels.loop import _run_steps, command_nb, is_update_nb, physics_nb  # noqa: E402
from ctograph._kernels.planner import plan  # noqa: E402
from ctograph._kernels.state import COMMANDS, STEP, new_tracks  # noqa: E402


class TracksBefore(NamedTuple):
    """The tracks before this change: positions only."""

    record: bool
    observers: np.ndarray
    targets: np.ndarray


def _loop_before(params, work, state, graph, rules, keys, n_steps, counts, tracks, stop):
    # the run loop as it was, verbatim but for the recording lines' record type
    n_obs = state.observers.shape[0]
    counter = counter_nb(
        n_obs, state.target_xy.shape[0], rules.width, rules.height, rules.sensor_range
    )
    new = np.empty((n_obs, 2))
    clock = state.clock
    for _ in range(n_steps):
        if stop[0] != 0:
            break
        t = clock[STEP]
        if is_update_nb(t, rules):
            plan(params, work, clock[COMMANDS], keys.controller, state, graph, rules, new)
            clock[COMMANDS] += 1
            command_nb(new, state.destinations, t, rules, keys.losses)
        counts[t] = physics_nb(state, graph, rules, keys.branches, counter)
        if tracks.record:
            tracks.observers[t + 1] = state.observers
            tracks.targets[t + 1] = state.target_xy


UNCACHED = {**JIT_OPTIONS, "cache": False}
run_before = njit(**UNCACHED)(_loop_before)
run_now = njit(**UNCACHED)(_run_steps)


def _time(fn, sim, tracks, n_steps) -> float:
    state = sim._state.copy()
    counts = np.zeros(n_steps, dtype=np.int64)
    stop = np.zeros(1, dtype=np.int64)
    args = (sim._params, sim._work, state, sim._graph, sim._rules, sim._keys, n_steps, counts,
            tracks, stop)  # fmt: skip
    start = time.perf_counter()
    fn(*args)
    return time.perf_counter() - start


def main(argv=None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=200_000)
    p.add_argument("--repeats", type=int, default=15)
    p.add_argument("--recorded-steps", type=int, default=20_000)
    args = p.parse_args(argv)
    started, load_before = time.time(), _common.load()
    scenario = Scenario(n_steps=args.steps)
    sim = Simulation(scenario, "hold", seed=0)
    n, m = scenario.n_observers, scenario.n_targets
    off_before = TracksBefore(False, np.zeros((1, n, 2)), np.zeros((1, m, 2)))
    off_now = new_tracks(False, args.steps, n, m)
    for fn, tr in ((run_before, off_before), (run_now, off_now)):
        _time(fn, sim, tr, 100)  # compile
    before, now = [], []
    for i in range(args.repeats):
        pair = [(run_before, off_before, before), (run_now, off_now, now)]
        for fn, tr, out in pair if i % 2 == 0 else pair[::-1]:
            out.append(_time(fn, sim, tr, args.steps) / args.steps * 1e9)
    ratio = np.array(now) / np.array(before)
    k = args.recorded_steps
    rec_sim = Simulation(scenario.replace(n_steps=k), "hold", seed=0)
    on_now = new_tracks(True, k, n, m)
    on_before = TracksBefore(True, np.zeros((k + 1, n, 2)), np.zeros((k + 1, m, 2)))
    _time(run_now, rec_sim, on_now, 10)
    _time(run_before, rec_sim, on_before, 10)
    rec_now = [_time(run_now, rec_sim, on_now, k) / k * 1e9 for _ in range(args.repeats)]
    rec_before = [_time(run_before, rec_sim, on_before, k) / k * 1e9 for _ in range(args.repeats)]
    data = {
        "scenario": scenario.to_dict(),
        "controller": "hold",
        "unrecorded_ns_per_step_before": _common.summary(before),
        "unrecorded_ns_per_step_now": _common.summary(now),
        "unrecorded_ratio_now_over_before": _common.summary(ratio),
        "recorded_steps": k,
        "recorded_ns_per_step_before": _common.summary(rec_before),
        "recorded_ns_per_step_now": _common.summary(rec_now),
    }
    print(f"unrecorded hold loop, ns/step: before {np.median(before):.1f}  now "
          f"{np.median(now):.1f}  ratio now/before median {np.median(ratio):.3f} "
          f"(min {ratio.min():.3f}, max {ratio.max():.3f}, {args.repeats} pairs)")  # fmt: skip
    print(
        f"recorded hold loop, ns/step: positions only (before) {np.median(rec_before):.1f}  "
        f"now (+ destinations, edges, observers per target) {np.median(rec_now):.1f}"
    )
    _common.write("record", data, started, load_before)
    return data


if __name__ == "__main__":
    main()
