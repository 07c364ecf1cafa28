"""Where an ``hchp`` plan spends its time at large N and M: perturbation, prediction, scoring, ties.

For each (N, M) of ``--sizes`` (everything else at the base configuration of
docs/model.md §8), the states of the planning calls of a run of ``--steps``
steps are recorded (``_replay.record``); on each state the stages of a call
are then run one by one from Python as ``plan_hill_climb_nb`` runs them, each
timed as this thread's CPU time, best of ``--repeats``:

- ``perturb``: drawing the C candidates (``perturb_nb``);
- ``predict``: the exact graph prediction of every target (``predict_packed_turns_nb``);
- ``score``: ``select_nb`` without the tie-break (the ``hc`` rule on the same points);
- ``select``: ``select_nb`` as ``hchp`` calls it, the tie-break included;

so the tie-break costs ``select - score``. Reported as medians over the calls,
with the number of predicted points per target and the tie counters.

Usage::

    python benchmarks/profile_hchp.py [--sizes 12x1000,...,500x3000] [--steps 40] [--repeats 3]

Results: ``benchmarks/results/profile_hchp.json``.
"""

from __future__ import annotations

import argparse
import time

import _common

_common.setup_env()

import numpy as np  # noqa: E402

import _replay  # noqa: E402
from ctograph import ControllerSpec, Scenario  # noqa: E402
from ctograph._kernels.hill_climb import n_points, perturb_nb  # noqa: E402
from ctograph._kernels.prediction import effective_kind, predict_packed_turns_nb  # noqa: E402
from ctograph._kernels.score import select_nb, select_workspace, tie_counters  # noqa: E402

SIZES = "12x1000,12x3000,12x10000,12x30000,12x100000,100x3000,500x24,500x3000"


def _timed(fn, *args):
    t0 = time.thread_time_ns()
    out = fn(*args)
    return time.thread_time_ns() - t0, out


def profile(n: int, m: int, steps: int, repeats: int) -> dict:
    s = Scenario(n_observers=n, n_targets=m, n_steps=steps)
    (run,) = _replay.record(s, ControllerSpec("hchp"), [0])
    p, rules, graph = run["params"], run["rules"], run["graph"]
    rows = n_points(p.variant, m, p.horizon, p.max_paths)
    cand = np.empty((p.n_candidates, n, 2))
    pts, weights = np.empty((rows, 2)), np.empty(rows)
    first, counts = np.empty(m, dtype=np.int64), np.empty(m, dtype=np.int64)
    n_f, n_i = select_workspace(n, m, rows)
    work_f, work_i = np.empty(n_f), np.empty(n_i, dtype=np.int64)
    distance = rules.target_speed * p.horizon
    stages = {k: [] for k in ("perturb", "predict", "score", "select")}
    points, ties = [], {}
    for i in range(run["calls"].shape[0]):
        state = _replay.state_of(run, i)
        base = state.destinations if p.from_destinations else state.observers
        best = dict.fromkeys(stages, np.inf)
        for rep in range(repeats):
            t, _ = _timed(perturb_nb, base, p.n_candidates, p.delta, p.single, run["key"],
                          int(run["calls"][i]), rules.width, rules.height, cand)  # fmt: skip
            best["perturb"] = min(best["perturb"], t)
            kind = effective_kind(p.predictor, state.traffic)
            t, used = _timed(predict_packed_turns_nb, graph, state.targets, distance,
                             rules.u_turns, p.max_paths, pts, weights, first, counts, kind,
                             state.traffic)  # fmt: skip
            best["predict"] = min(best["predict"], t)
            args = (cand, base, pts[:used], weights[:used], first, counts, rules.sensor_range)
            t, _ = _timed(select_nb, *args, False, False, work_f, work_i)
            best["score"] = min(best["score"], t)
            t, choice = _timed(select_nb, *args, True, False, work_f, work_i)
            best["select"] = min(best["select"], t)
            if rep == 0:
                points.append(used / m)
                for k, v in tie_counters(work_i).items():
                    ties[k] = ties.get(k, 0) + v
        for k in stages:
            stages[k].append(best[k])
    d = {k: float(np.median(v)) / 1e3 for k, v in stages.items()}
    d["tie_break"] = d["select"] - d["score"]
    d["points_per_target"] = float(np.mean(points))
    d["plans"] = len(points)
    d["ties"] = ties
    line = "  ".join(f"{k} {d[k]:8.1f}" for k in ("perturb", "predict", "score", "tie_break"))
    print(f"N={n:<4d} M={m:<6d} us: {line}  points/target {d['points_per_target']:.1f}  {ties}",
          flush=True)  # fmt: skip
    return d


def main(argv=None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--sizes", default=SIZES, help="NxM,NxM,...")
    p.add_argument("--steps", type=int, default=40)
    p.add_argument("--repeats", type=int, default=3)
    args = p.parse_args(argv)
    started, load_before = time.time(), _common.load()
    out = {}
    for size in args.sizes.split(","):
        n, m = (int(x) for x in size.split("x"))
        out[size] = profile(n, m, args.steps, args.repeats)
    _common.write("profile_hchp", {"sizes": out}, started, load_before)
    return out


if __name__ == "__main__":
    main()
