"""Planning-cycle latency per controller, measured per call on the states of real runs.

For each compiled controller: run the base configuration (docs/model.md §8) for
some seeds, record the state at every update step (``_replay.record``), then
time each planning call on those states three ways:

- ``python_raw``: ``time.perf_counter_ns()`` around a call of the planner's
  kernel ``(params, work, call, key, state, graph, rules, out)`` from Python,
  made as ``Simulation`` makes it (the entry point of the arguments' layout,
  ``_kernels.fastcall``): the unboxing of its 8 arguments (records of arrays)
  included;
- ``python_net``: ``python_raw`` minus the median ``python_raw`` of the ``hold``
  planner (which copies N points) on the same states: the dispatch overhead
  taken out;
- ``python_cpu``: as ``python_raw`` but reading this thread's CPU time
  (``time.thread_time_ns``), so that time spent preempted by other processes
  on a busy machine does not count (the clock itself costs ~0.3 us more);
- ``compiled``: the time-stamp counter read around ``plan(...)`` inside compiled
  code (a replay loop compiled per controller, so no dispatch), what a call
  costs inside the whole-run loop.

For ``hc``, ``hch`` and ``hchp`` the perturbation and prediction stages are
also timed apart on the same states (``_replay.stages``); scoring and
selection are the rest of the call. Each is replayed ``--repeats`` times;
figures pool every call of every repeat (so other load on the machine shows
in the tail), and ``best_of_repeats`` takes, per call, the fastest of the
repeats (interference filtered out).

Usage::

    python benchmarks/bench_plan.py [--seeds 10] [--repeats 3] [--controllers hch,hchp]
    python benchmarks/bench_plan.py --controllers greedy-predictive --name plan_latency_greedy
"""

from __future__ import annotations

import argparse
import time

import _common

_common.setup_env()

import numpy as np  # noqa: E402

import _replay  # noqa: E402
from ctograph import Scenario  # noqa: E402
from ctograph.controllers import available, make  # noqa: E402
from ctograph.controllers.compiled import CompiledController  # noqa: E402

PCTS = np.concatenate([np.arange(0, 99), [99, 99.5, 99.9, 100]])


def compiled_controllers() -> list[str]:
    return [n for n in available() if isinstance(make(n), CompiledController)]


def measure(name: str, scenario: Scenario, seeds, repeats: int, hz: float) -> dict:
    t0 = time.perf_counter()
    runs = _replay.record(scenario, name, seeds)
    record_s = time.perf_counter() - t0
    # warm up both paths (compilation is reported by bench_compile.py)
    _replay.time_python(runs[:1], 1)
    _replay.time_compiled(runs[:1], hz, 1)
    _replay.time_python(runs[:1], 1, as_hold=True)
    raw = _replay.time_python(runs, repeats)
    hold = _replay.time_python(runs, repeats, as_hold=True)
    comp = _replay.time_compiled(runs, hz, repeats)
    cpu = _replay.time_python(runs, repeats, cpu=True)
    cpu_hold = _replay.time_python(runs, repeats, as_hold=True, cpu=True)
    overhead = float(np.median(hold))
    stage = None
    if name in ("hc", "hch", "hchp"):
        try:
            stage = _replay.stages(runs, hz, repeats)
            stage["score_select_us_median"] = max(
                float(np.median(comp.min(axis=0))) * 1e-3
                - stage["perturb_us_median"] - stage["predict_us_median"], 0.0
            )  # fmt: skip
        except Exception as exc:  # the planners' kernels are others' and may change
            stage = {"error": f"{type(exc).__name__}: {exc}"}
    return {
        "stages": stage,
        "controller": name,
        "params": dict(runs[0]["spec"].params),
        "n_calls": int(raw.shape[1]),
        "seeds": list(seeds),
        "record_seconds": round(record_s, 3),
        "python_raw_us": _common.summary(raw.ravel(), 1e-3),
        "python_raw_best_of_repeats_us": _common.summary(raw.min(axis=0), 1e-3),
        "python_hold_overhead_us": _common.summary(hold.ravel(), 1e-3),
        "python_net_us": _common.summary(raw.ravel() - overhead, 1e-3),
        "python_cpu_us": _common.summary(cpu.ravel(), 1e-3),
        "python_cpu_hold_us": _common.summary(cpu_hold.ravel(), 1e-3),
        "python_cpu_net_us": _common.summary(cpu.ravel() - float(np.median(cpu_hold)), 1e-3),
        "compiled_us": _common.summary(comp.ravel(), 1e-3),
        "compiled_best_of_repeats_us": _common.summary(comp.min(axis=0), 1e-3),
        # for the latency plot: percentiles 0, 1, ..., 100 of each distribution
        "quantiles_us": {
            "compiled_best_of_repeats": np.percentile(comp.min(axis=0), PCTS) * 1e-3,
            "python_raw": np.percentile(raw.ravel(), PCTS) * 1e-3,
        },
    }


def main(argv=None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, default=10, help="runs of the base configuration")
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--controllers", default="", help="comma-separated; default all compiled")
    p.add_argument("--name", default="plan_latency", help="name of the result file")
    args = p.parse_args(argv)
    started, load_before = time.time(), _common.load()
    names = [c for c in args.controllers.split(",") if c] or compiled_controllers()
    scenario = Scenario()
    hz = _replay.tsc_hz()
    timer_ns = _replay.timer_overhead_ns(hz)
    results = []
    for name in names:
        try:
            r = measure(name, scenario, range(args.seeds), args.repeats, hz)
        except AssertionError as exc:  # e.g. a kernel edited while this ran
            print(f"{name}: {exc}", flush=True)
            results.append({"controller": name, "error": str(exc)})
            continue
        results.append(r)
        c, py, net = r["compiled_us"], r["python_raw_us"], r["python_net_us"]
        print(f"{name:18s} compiled median {c['median']:8.2f} us  p99 {c['p99']:8.2f}  "
              f"max {c['max']:8.1f} | python raw median {py['median']:8.2f} p99 {py['p99']:8.2f}"
              f" | net median {net['median']:8.2f} p99 {net['p99']:8.2f}", flush=True)  # fmt: skip
    data = {
        "scenario": scenario.to_dict(),
        "python_call": "plan(params, work, call, key, state, graph, rules, out)",
        "python_call_arguments": "8 arguments, records of arrays",
        "tsc_hz": hz,
        "timer_overhead_ns": timer_ns,
        "repeats": args.repeats,
        "controllers": results,
    }
    _common.write(args.name, data, started, load_before)
    return data


if __name__ == "__main__":
    main()
