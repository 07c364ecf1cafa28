"""The prediction of ``greedy-predictive``'s plans side by side with a pinned revision's.

Runs of the configuration are recorded (``_replay.record``); then every
recorded plan's prediction (each target at each of the plan's sample
distances, ``_kernels.prediction.predict_turns_nb`` as ``collect_points_nb``
calls it) is made by this checkout's kernel and by the kernel of ``--base``,
exported with ``git archive`` and imported under another name
(``bench_greedy_pair.base_package``), both compiled in this process. Every
output array (points, probabilities, counts, edge states, mass, exactness) of
both sides must be equal, bit for bit; the repeats alternate which side goes
first. Figures: microseconds of prediction a plan (time-stamp counter around
each call), per repeat, and the ratio base / ours of the fastest repeats.

``--max-paths K`` predicts with K points per target and the default frontier
and budget for it (``default_limits``) instead of the planner's settings: the
sorted run of the frontier against the heap at other frontier sizes.

Usage::

    python benchmarks/bench_prediction_pair.py [--base 74847ee] [--seeds 3] [--repeats 5]
    python benchmarks/bench_prediction_pair.py --set n_observers=100 --set n_targets=1000 \
        --set n_vertices=5000 --set n_steps=9 --seeds 1 --name prediction_pair_large

The base's kernel must take today's arguments (it does from ``04f43cd`` on).
"""

from __future__ import annotations

import argparse
import importlib
import sys
import tempfile
import time
from pathlib import Path

import _common

_common.setup_env()

import numpy as np  # noqa: E402
from numba import njit  # noqa: E402

import _replay  # noqa: E402
from _replay import cycles_nb  # noqa: E402
from bench_greedy_pair import base_package  # noqa: E402
from ctograph import Scenario  # noqa: E402
from ctograph._kernels import prediction as ours_prediction  # noqa: E402
from ctograph._kernels.greedy import prediction_limits_nb  # noqa: E402
from ctograph._kernels.state import TargetState, no_traffic  # noqa: E402

#: The last revision whose prediction frontier was a min-max heap at every size.
BASE = "74847ee"
FIELDS = ("prev", "next", "offset", "length", "decisions")
OUTPUTS = ("xy", "prob", "count", "prev", "next", "offset", "mass", "exact")


def _loop(module):
    """A compiled loop making every recorded plan's prediction with ``module``'s kernel."""
    predict = module.predict_turns_nb
    empty = module.empty_predicted
    limits_of = ours_prediction.default_limits  # one Limits type on both sides

    @njit
    def loop(params, max_paths, prev, nxt, offset, length, decisions, graph, rules, traffic,
             ticks, outs):  # fmt: skip
        limits = prediction_limits_nb(params)
        if max_paths > 0:
            limits = limits_of(max_paths)
        steps = params.steps
        pred = empty(prev.shape[1], limits.max_paths)
        xy, prob, count, p_prev, p_next, p_offset, mass, exact = outs
        for i in range(prev.shape[0]):
            targets = TargetState(prev[i], nxt[i], offset[i], length[i], decisions[i])
            for b in range(steps.shape[0]):
                distance = rules.target_speed * steps[b]
                c0 = cycles_nb()
                predict(graph, targets, distance, rules.u_turns, limits, pred, 0, traffic, 0)
                ticks[i] += cycles_nb() - c0
                xy[i, b] = pred.xy
                prob[i, b] = pred.prob
                count[i, b] = pred.count
                p_prev[i, b] = pred.prev
                p_next[i, b] = pred.next
                p_offset[i, b] = pred.offset
                mass[i, b] = pred.mass
                exact[i, b] = pred.exact

    return loop


def _outputs(n_plans, n_blocks, n_targets, max_paths):
    rows = n_targets * max_paths
    shape = (n_plans, n_blocks)
    return (np.empty((*shape, rows, 2)), np.empty((*shape, rows)),
            np.empty((*shape, n_targets), np.int64), np.empty((*shape, rows), np.int64),
            np.empty((*shape, rows), np.int64), np.empty((*shape, rows)),
            np.empty((*shape, n_targets)), np.empty((*shape, n_targets), np.bool_))  # fmt: skip


def main(argv=None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--base", default=BASE, help="git revision to compare with")
    p.add_argument("--seeds", type=int, default=3, help="recorded runs (seeds 0 ..)")
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument(
        "--max-paths", type=int, default=0,
        help="points per target, with the default frontier (0: the planner's)",
    )  # fmt: skip
    _common.add_set_option(p)
    p.add_argument("--name", default="prediction_pair", help="name of the result file")
    args = p.parse_args(argv)
    for name in ("seeds", "repeats"):
        if getattr(args, name) < 1:
            p.error(f"--{name}: an integer >= 1, not {getattr(args, name)}")
    if not 0 <= args.max_paths <= 4096:
        p.error(f"--max-paths: an integer in [0, 4096] (0: the planner's), not {args.max_paths}")
    changes = _common.settings(args.set)
    started, load_before = time.time(), _common.load()
    scenario = Scenario(**changes)
    runs = _replay.record(scenario, "greedy-predictive", range(args.seeds))
    hz = _replay.tsc_hz()
    with tempfile.TemporaryDirectory(prefix="prediction-base-") as tmp:
        sys.path.insert(0, tmp)
        base_module = importlib.import_module(f"{base_package(args.base, Path(tmp))}"
                                              "._kernels.prediction")  # fmt: skip
        loops = {"base": _loop(base_module), "ours": _loop(ours_prediction)}
        us = {k: [] for k in loops}
        loads = []
        for r in range(args.repeats):
            loads.append(_common.load())
            results = {}
            for side in ("base", "ours") if r % 2 == 0 else ("ours", "base"):
                ticks_total, plans, results[side] = 0, 0, []
                for run in runs:
                    n = run["calls"].shape[0]
                    max_paths = args.max_paths or run["params"].max_paths
                    outs = _outputs(n, run["params"].steps.shape[0], run["prev"].shape[1],
                                    max_paths)  # fmt: skip
                    ticks = np.zeros(n, dtype=np.uint64)
                    loops[side](run["params"], args.max_paths, *(run[k] for k in FIELDS),
                                run["graph"], run["rules"], no_traffic(), ticks, outs)  # fmt: skip
                    ticks_total += int(ticks.sum())
                    plans += n
                    results[side].append(outs)
                us[side].append(ticks_total / hz * 1e6 / plans)
            for a, b in zip(results["base"], results["ours"], strict=True):
                for name, x, y in zip(OUTPUTS, a, b, strict=True):
                    if not np.array_equal(x, y, equal_nan=True):
                        raise AssertionError(f"the predictions differ ({name}): not bit-identical")
            print(f"repeat {r + 1}/{args.repeats}: base {us['base'][-1]:10.1f} us a plan, "
                  f"ours {us['ours'][-1]:10.1f} us  load {loads[-1]}", flush=True)  # fmt: skip
        sys.path.remove(tmp)
    paired = np.array(us["base"]) / np.array(us["ours"])
    data = {
        "base_revision": _common.describe_source(args.base),
        "ours_revision": _common.describe_source("."),
        "scenario": scenario.to_dict(),
        "changes": changes,
        "max_paths": args.max_paths or int(runs[0]["params"].max_paths),
        "plans": int(sum(run["calls"].shape[0] for run in runs)),
        "repeats": args.repeats,
        "bit_identical": True,
        "us_per_plan": us,
        "fastest_us_per_plan": {k: min(v) for k, v in us.items()},
        "speedup_fastest": min(us["base"]) / min(us["ours"]),
        "speedup_per_repeat": paired.tolist(),
        "load_per_repeat": loads,
    }
    print(f"prediction a plan, fastest repeat: base {min(us['base']):.1f} us, ours "
          f"{min(us['ours']):.1f} us, x{data['speedup_fastest']:.2f} (repeats "
          f"{paired.min():.2f}-{paired.max():.2f}), bit-identical")  # fmt: skip
    _common.write(args.name, data, started, load_before)
    return data


if __name__ == "__main__":
    main()
