"""Where a ``greedy-predictive`` plan's time goes, stage by stage, inside compiled code.

The states of real runs of the base configuration are recorded
(``_replay.record``); then a compiled replay makes every plan again, stage by
stage, as ``_kernels.greedy.plan_points_nb`` does (the stages are its own
kernels, called in its order), reading the time-stamp counter between
stages: the prediction and points (``collect_points_nb``), the grid, the
goals (fixed points and anchors, with their close pairs), the cover lists
(``covers_nb``), the greedy pass, the local search, and the idle observers
(seek). Every replayed plan must equal the recorded one bit for bit, so the
stages are those of the real kernel. Figures: microseconds per plan, each
stage's share, per repeat and the fastest repeat.

Usage::

    python benchmarks/profile_greedy.py [--seeds 3] [--repeats 5]
    python benchmarks/profile_greedy.py --set n_observers=100 --set n_targets=1000 \
        --set n_vertices=5000 --set n_steps=9 --seeds 1 --repeats 3 --name greedy_profile_large

``--set KEY=VALUE`` changes the base configuration (values read as JSON, else
as text), ``--name`` the result file.
"""

from __future__ import annotations

import argparse
import time

import _common

_common.setup_env()

import numpy as np  # noqa: E402
from numba import njit  # noqa: E402

import _replay  # noqa: E402
from _replay import cycles_nb  # noqa: E402
from ctograph import Scenario  # noqa: E402
from ctograph._kernels import greedy as K  # noqa: E402
from ctograph._kernels.state import TargetState, no_traffic  # noqa: E402

STAGES = ("prediction", "grid", "goals", "covers", "greedy", "local_search", "idle_seek")


@njit(cache=True)
def _idle_nb(params, observers, destinations, goals, pts, grid, r2, chosen, count, parts, out):
    mstart, mpts, ostart, considered = parts
    n_obs = observers.shape[0]
    width = goals.first.shape[0] + goals.cx.shape[0] + 2
    n_windows = params.window_blocks.shape[0]
    idle = np.zeros(n_obs, dtype=np.bool_)
    gx = np.empty(n_windows)
    gy = np.empty(n_windows)
    for k in range(n_obs):
        c = chosen[k]
        at = K.move_index_nb(ostart, considered, width, k, c)
        if c < 0 or not K.contributes_nb(mstart, mpts, pts.pw, count, at):
            idle[k] = True
            if c >= 0:
                K.add_nb(mstart, mpts, pts.pw, count, at, -1)
            src = observers if params.idle == K.STAY else destinations
            out[k, 0] = src[k, 0]
            out[k, 1] = src[k, 1]
        else:
            K.move_goals_nb(k, c, observers, destinations, goals, params.window_blocks, gx, gy)
            out[k, 0] = gx[0]
            out[k, 1] = gy[0]
    if params.idle == K.SEEK:
        n_blocks = params.steps.shape[0]
        K.seek_nb(observers, idle, goals, n_blocks, params.horizon, pts, count, r2, grid, out)


@njit(cache=True)
def _stages_nb(params, obs, dest, prev, nxt, offset, length, decisions, graph, rules, traffic,
               result):  # fmt: skip
    ticks, outs = result
    m = prev.shape[1]
    n_blocks = params.steps.shape[0]
    sensor_range = rules.sensor_range
    r2 = sensor_range * sensor_range
    cap = n_blocks * m * params.max_paths
    for i in range(obs.shape[0]):
        tg = TargetState(prev[i], nxt[i], offset[i], length[i], decisions[i])
        observers = obs[i]
        destinations = dest[i]
        c0 = cycles_nb()
        pts = K.Points(np.empty(cap), np.empty(cap), np.empty(cap, dtype=np.int64),
                       np.empty(cap, dtype=np.int64), np.empty(cap, dtype=np.int64),
                       np.empty(cap, dtype=np.int64))  # fmt: skip
        ax = np.empty(n_blocks * m)
        ay = np.empty(n_blocks * m)
        n = K.collect_points_nb(params, tg, graph, rules, pts, ax, ay, traffic)
        pts = K.head_nb(pts, n)
        c1 = cycles_nb()
        grid = K.grid_nb(pts, n_blocks, rules.width, rules.height, sensor_range)
        c2 = cycles_nb()
        cx, cy = K.fixed_points_nb(pts, n_blocks, m, params.pairs, r2)
        first = np.empty(0, dtype=np.int64)
        second = np.empty(0, dtype=np.int64)
        if params.track:
            first, second = K.anchors_nb(ax, ay, m, params.window_blocks[0], params.pairs, r2)
        goals = K.Goals(ax, ay, m, first, second, cx, cy)
        c3 = cycles_nb()
        mstart, mpts, bonus, ostart, considered = K.covers_nb(
            observers, destinations, goals, params, pts, grid, sensor_range
        )
        c4 = cycles_nb()
        n_goal = first.shape[0] + cx.shape[0]
        chosen = np.empty(observers.shape[0], dtype=np.int64)
        total = K.greedy_nb(mstart, mpts, bonus, pts.pw, n_goal + 2, ostart, considered, chosen)
        c5 = cycles_nb()
        count = K.local_search_nb(mstart, mpts, bonus, pts.pw, n_goal + 2, n_goal, ostart,
                                  considered, params.local_sweeps, params.swap_sweeps,
                                  chosen, total)  # fmt: skip
        c6 = cycles_nb()
        _idle_nb(params, observers, destinations, goals, pts, grid, r2, chosen, count,
                 (mstart, mpts, ostart, considered), outs[i])  # fmt: skip
        c7 = cycles_nb()
        ticks[i, 0] = c1 - c0
        ticks[i, 1] = c2 - c1
        ticks[i, 2] = c3 - c2
        ticks[i, 3] = c4 - c3
        ticks[i, 4] = c5 - c4
        ticks[i, 5] = c6 - c5
        ticks[i, 6] = c7 - c6


def main(argv=None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, default=3, help="runs of the base configuration")
    p.add_argument("--repeats", type=int, default=5)
    _common.add_set_option(p)
    p.add_argument("--name", default="greedy_profile", help="name of the result file")
    args = p.parse_args(argv)
    changes = _common.settings(args.set)
    started, load_before = time.time(), _common.load()
    scenario = Scenario(**changes)
    runs = _replay.record(scenario, "greedy-predictive", range(args.seeds))
    hz = _replay.tsc_hz()
    fields = ("observers", "destinations", "prev", "next", "offset", "length", "decisions")
    per_repeat = []
    for _ in range(args.repeats):
        total = np.zeros(len(STAGES))
        calls = 0
        for run in runs:
            n = run["calls"].shape[0]
            ticks = np.zeros((n, len(STAGES)), dtype=np.uint64)
            outs = np.empty_like(run["out"])
            _stages_nb(run["params"], *(run[k] for k in fields), run["graph"], run["rules"],
                       no_traffic(), (ticks, outs))  # fmt: skip
            if not np.array_equal(outs, run["out"]):
                raise AssertionError("the staged replay differs from the recorded plans")
            total += ticks.sum(axis=0).astype(np.float64)
            calls += n
        per_repeat.append(total / hz * 1e6 / calls)
    per_repeat = np.array(per_repeat)
    best = per_repeat[per_repeat.sum(axis=1).argmin()]
    for row in per_repeat:
        print("  ".join(f"{s} {u:6.1f}" for s, u in zip(STAGES, row, strict=True))
              + f"  | total {row.sum():6.1f} us/plan", flush=True)  # fmt: skip
    data = {
        "scenario": scenario.to_dict(),
        "changes": changes,
        "controller": "greedy-predictive",
        "seeds": args.seeds,
        "calls_per_repeat": calls,
        "stages": list(STAGES),
        "us_per_plan_per_repeat": per_repeat,
        "fastest_repeat_us": dict(zip(STAGES, best.tolist(), strict=True)),
        "fastest_repeat_total_us": float(best.sum()),
        "fastest_repeat_share": dict(zip(STAGES, (best / best.sum()).tolist(), strict=True)),
    }
    _common.write(args.name, data, started, load_before)
    return data


if __name__ == "__main__":
    main()
