"""Scaling of the cost with N, M, the graph size and the horizon h, one at a time around the base.

Axes (everything else at the base configuration of docs/model.md §8):

- ``n_observers`` N: 12 .. 1,000;
- ``n_targets`` M: 24 .. 100,000;
- ``n_vertices`` V: 40 .. 100,000 (Delaunay graphs; world building timed too);
- ``horizon`` h of ``hchp``: 1 .. 40 (per-call latency on recorded states).

For each point and controller: a run of T steps (T adapted so that a run
takes about ``--budget`` seconds, at most 1,500), on a prebuilt world, timed as
CPU time of this process (``time.process_time``; less sensitive to other load
than wall time) and as the loop's wall time. Reported per step, and per
planning call net of the simulation: ``(t_controller - t_hold) / plans``, with
``t_hold`` the same run with the ``hold`` controller. ``hold`` itself gives the
simulation throughput in target-steps per second. Each point is the median of
``--repeats`` runs. A power law ``cost = a * x**b`` is fitted over the upper
points of each curve (``benchmarks/plots.py`` draws them).

Usage::

    python benchmarks/bench_scaling.py [--axes N,M,V,h] [--quick]
    python benchmarks/bench_scaling.py --planners [--axes N,M,V,D,L] [--budget 0.05] [--repeats 1]

``--planners``: ``kmeans``, ``hchp`` and ``greedy-predictive`` (with ``hold``
for the net plan cost) for N = 12..500, M = 24..10,000, V = 40..20,000; (axis
``D``) the base world grown k = 1..32 times at its density
(:func:`density_axis`); then (axis ``L``) ``greedy-predictive`` on one world of
N = 100, M = 1,000, V = 5,000: the CPU time of its first plan and of the 4
after it (:func:`large_point`); written to
``benchmarks/results/scaling_planners.json`` (axes not run are kept).

Axes not run are kept from the previous ``benchmarks/results/scaling.json``.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import time

import _common

_common.setup_env()

import numpy as np  # noqa: E402

import _replay  # noqa: E402
from ctograph import ControllerSpec, Scenario  # noqa: E402
from ctograph.simulation import simulate  # noqa: E402
from ctograph.world import World  # noqa: E402

AXES = {
    "N": ("n_observers", [12, 25, 50, 100, 200, 500, 1000]),
    "M": ("n_targets", [24, 100, 300, 1000, 3000, 10_000, 30_000, 100_000]),
    "V": ("n_vertices", [40, 100, 300, 1000, 3000, 10_000, 30_000, 100_000]),
}
HORIZONS = [1, 2, 3, 5, 8, 10, 15, 20, 30, 40]
CONTROLLERS = ("hold", "kmeans", "hc", "hch", "hchp")
#: ``--planners``: the planners compared, on these axes (results in ``scaling_planners.json``).
PLANNERS = ("hold", "kmeans", "hchp", "greedy-predictive")
PLANNER_AXES = {
    "N": [12, 25, 50, 100, 200, 500],
    "M": [24, 100, 300, 1000, 3000, 10_000],
    "V": [40, 100, 300, 1000, 3000, 10_000, 20_000],
}
#: ``--planners``, axis ``D``: the base world grown k times at the base's density (N, M, V
#: times k, the field's area times k), so that the sensor disks stay small against the
#: field: the regime where no planner should cost more than O(N M) per plan.
DENSITY_SCALES = [1, 2, 4, 8, 16, 32]
#: ``--planners``: one large world, where ``greedy-predictive``'s plans are timed call by call.
LARGE = {"n_observers": 100, "n_targets": 1000, "n_vertices": 5000}
#: Plans after the first timed on the :data:`LARGE` world (their mean).
LATER_PLANS = 4
QUICK = {
    "N": [12, 100, 1000],
    "M": [24, 1000, 100_000],
    "V": [40, 1000, 100_000],
}


def _timed_run(scenario, name, world):
    c0 = time.process_time()
    r = simulate(scenario, name, seed=world.seed, world=world)
    return time.process_time() - c0, r.wall_seconds, r.n_plans


def point(scenario: Scenario, names, budget: float, repeats: int, seed: int = 0) -> dict:
    w, wall_build, cpu_build = _common.cpu_seconds(World.build, scenario, seed)
    out = {"world_build_s": wall_build, "world_build_cpu_s": cpu_build, "controllers": {}}
    # probe with a short run to choose T
    probe_steps = 8 * scenario.period
    hold_cost = None
    for name in names:
        probe = scenario.replace(n_steps=probe_steps)
        pw = dataclasses.replace(w, scenario=probe)  # the same world, another T
        simulate(probe, name, seed=seed, world=pw)  # warm-up
        cpu, _, _ = _timed_run(probe, name, pw)
        per_step = max(cpu / probe_steps, 1e-8)
        steps = int(np.clip(budget / per_step, 4 * scenario.period, 1500))
        steps -= steps % scenario.period
        s = scenario.replace(n_steps=steps)
        ws = dataclasses.replace(w, scenario=s)
        runs = [_timed_run(s, name, ws) for _ in range(repeats)]
        cpu = float(np.median([r[0] for r in runs]))
        wall = float(np.median([r[1] for r in runs]))
        plans = runs[0][2]
        d = {
            "n_steps": steps,
            "n_plans": plans,
            "cpu_per_step_us": cpu / steps * 1e6,
            "wall_per_step_us": wall / steps * 1e6,
        }
        if name == "hold":
            hold_cost = d["cpu_per_step_us"]
            d["target_steps_per_second"] = scenario.n_targets * steps / cpu
            d["target_steps_per_second_wall"] = scenario.n_targets * steps / wall
        elif hold_cost is not None and plans:
            d["net_plan_us"] = max((d["cpu_per_step_us"] - hold_cost) * steps / plans, 0.0)
        out["controllers"][name] = d
    return out


def world_parts(n_vertices: int, seed: int = 0) -> dict:
    """Seconds of the stages of building a Delaunay world of ``n_vertices``."""
    from scipy.spatial import Delaunay

    from ctograph import graph as graphs
    from ctograph import targets

    rng = np.random.default_rng(seed)
    xy = rng.uniform(0.0, 150.0, size=(n_vertices, 2))
    t0 = time.perf_counter()
    np.unique(xy, axis=0)
    t1 = time.perf_counter()
    tri = Delaunay(xy)
    t2 = time.perf_counter()
    sm = tri.simplices
    edges = np.concatenate([sm[:, [0, 1]], sm[:, [1, 2]], sm[:, [0, 2]]])
    g = graphs.from_edges(xy, edges)
    t3 = time.perf_counter()
    e = np.sort(edges, axis=1)
    np.unique(e, axis=0)
    t4 = time.perf_counter()
    np.unique(e[:, 0] * n_vertices + e[:, 1])
    t5 = time.perf_counter()
    targets.place(g, 24, rng)
    t6 = time.perf_counter()
    return {
        "n_vertices": n_vertices,
        "duplicate_check_s": t1 - t0,
        "delaunay_s": t2 - t1,
        "from_edges_s": t3 - t2,
        "unique_edges_axis0_s": t4 - t3,
        "unique_edges_int64_keys_s": t5 - t4,
        "place_s": t6 - t5,
    }


def large_point(seed: int = 0) -> dict:
    """``greedy-predictive`` on the :data:`LARGE` world: CPU time of its first plans.

    After a one-step run of the base configuration (so that compiling is not
    timed), runs of 1 step (one plan, at step 0) and of ``4 period + 1`` steps
    (five plans) on the same prebuilt world; the first plan's cost is the first
    run's, each later plan's the mean of their difference over 4 plans (with
    ``4 period`` steps of simulation, negligible beside it).
    """
    s = Scenario().replace(**LARGE)
    simulate(Scenario(n_steps=1), "greedy-predictive", seed=seed)  # compiled before timing
    w, build_s, _ = _common.cpu_seconds(World.build, s, seed)
    out = {**LARGE, "seed": seed, "world_build_s": build_s, "runs": []}
    for steps in (1, LATER_PLANS * s.period + 1):
        run = s.replace(n_steps=steps)
        r, wall, cpu = _common.cpu_seconds(
            simulate,
            run,
            "greedy-predictive",
            seed=seed,
            world=dataclasses.replace(w, scenario=run),
        )
        out["runs"].append({"n_steps": steps, "n_plans": r.n_plans, "cpu_s": cpu, "wall_s": wall})
    first, both = out["runs"][0]["cpu_s"], out["runs"][1]["cpu_s"]
    later = (both - first) / LATER_PLANS
    out["first_plan_cpu_s"], out["later_plan_cpu_s"] = first, later
    print(f"N={LARGE['n_observers']} M={LARGE['n_targets']} V={LARGE['n_vertices']}: "
          f"greedy-predictive first plan {first * 1e3:.1f} ms CPU, the next {LATER_PLANS} "
          f"{later * 1e3:.1f} ms each", flush=True)  # fmt: skip
    return out


def axis(key: str, values, names, budget, repeats) -> dict:
    field, _ = AXES[key]
    base = Scenario()
    points = []
    for v in values:
        s = base.replace(**{field: v})
        names_here = names
        p = point(s, names_here, budget, repeats)
        p["value"] = v
        points.append(p)
        line = "  ".join(
            f"{n} {d['cpu_per_step_us']:.2f}us/step"
            + (f" ({d['net_plan_us']:.1f}us/plan)" if "net_plan_us" in d else "")
            for n, d in p["controllers"].items()
        )
        print(f"{key}={v:<7d} world {p['world_build_s'] * 1e3:8.1f} ms  {line}", flush=True)
    fits = {}
    xs = [p["value"] for p in points]
    for n in names:
        per_step = [p["controllers"][n]["cpu_per_step_us"] for p in points]
        fits[n] = {"per_step": _common.fit_power(xs, per_step, tail=4)}
        if n != "hold":
            net = [p["controllers"][n].get("net_plan_us", np.nan) for p in points]
            fits[n]["net_plan"] = _common.fit_power(xs, net, tail=4)
    fits["world_build"] = _common.fit_power(xs, [p["world_build_s"] for p in points], tail=4)
    out = {"field": field, "points": points, "fits": fits}
    if key == "V":
        out["world_parts"] = world_parts(max(values))
        print("world build stages:", {k: round(v, 3) for k, v in out["world_parts"].items()})
    return out


def density_axis(scales, names, budget, repeats) -> dict:
    """Per plan and per step against k, the base world grown k times at its density.

    Fits are given against k and against N * M (= 288 k^2): an exponent in N * M of
    at most 1 is "no worse than O(N M) per plan".
    """
    base = Scenario()
    points = []
    for k in scales:
        side = 150.0 * math.sqrt(k)
        s = base.replace(n_observers=12 * k, n_targets=24 * k, n_vertices=40 * k,
                         width=side, height=side)  # fmt: skip
        p = point(s, names, budget, repeats)
        p.update(value=k, n_observers=s.n_observers, n_targets=s.n_targets, width=side)
        points.append(p)
        line = "  ".join(f"{n} {d.get('net_plan_us', d['cpu_per_step_us']):.1f}us"
                         for n, d in p["controllers"].items())  # fmt: skip
        print(f"k={k:<3d} N={s.n_observers} M={s.n_targets} V={s.n_vertices} {line}", flush=True)
    fits = {}
    ks = [p["value"] for p in points]
    nm = [p["n_observers"] * p["n_targets"] for p in points]
    for n in names:
        if n == "hold":
            continue
        net = [p["controllers"][n].get("net_plan_us", np.nan) for p in points]
        fits[n] = {"net_plan_vs_k": _common.fit_power(ks, net, tail=4),
                   "net_plan_vs_nm": _common.fit_power(nm, net, tail=4)}  # fmt: skip
    return {"field": "scale k (N, M, V x k; area x k)", "points": points, "fits": fits}


def horizon_axis(values, seeds, repeats) -> dict:
    hz = _replay.tsc_hz()
    points = []
    for h in values:
        s = Scenario()
        spec = ControllerSpec("hchp", {"horizon": h})
        runs = _replay.record(s, spec, seeds)
        _replay.time_compiled(runs[:1], hz, 1)
        ns = _replay.time_compiled(runs, hz, repeats)
        best = ns.min(axis=0)
        c0 = time.process_time()
        r = simulate(s, spec, seed=0)
        cpu = time.process_time() - c0
        points.append({
            "value": h,
            "plan_us": _common.summary(ns.ravel(), 1e-3),
            "plan_best_of_repeats_us": _common.summary(best, 1e-3),
            "run_cpu_s": cpu,
            "rho_seed0": r.rho,
        })  # fmt: skip
        b = points[-1]["plan_best_of_repeats_us"]
        print(f"h={h:<3d} hchp plan median {b['median']:8.1f} us  p99 {b['p99']:8.1f} us  "
              f"max {b['max']:8.1f} us  (run {cpu * 1e3:.0f} ms cpu)", flush=True)  # fmt: skip
    xs = [p["value"] for p in points]
    med = [p["plan_best_of_repeats_us"]["median"] for p in points]
    return {
        "field": "horizon",
        "controller": "hchp",
        "points": points,
        "fits": {"hchp": {"plan_median": _common.fit_power(xs, med, tail=4),
                          "plan_median_low": _common.fit_power(xs[:5], med[:5])}},
    }  # fmt: skip


def main(argv=None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--axes", default="N,M,V,h")
    p.add_argument("--budget", type=float, default=0.25, help="seconds per timed run")
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--seeds", type=int, default=3, help="runs recorded per horizon")
    p.add_argument("--quick", action="store_true", help="3 points per axis")
    p.add_argument("--planners", action="store_true",
                   help="kmeans, hchp and greedy-predictive on the axes N, M, V and one large "
                        "world (scaling_planners.json)")  # fmt: skip
    args = p.parse_args(argv)
    started, load_before = time.time(), _common.load()
    World.build(Scenario(), 0)  # imports scipy.spatial: not part of any point
    if args.planners:
        return planners(args, started, load_before)
    previous = _common.read("scaling") or {}
    data = {"axes": dict(previous.get("axes", {}))}  # axes not run now are kept
    for key in [a for a in args.axes.split(",") if a]:
        if key == "h":
            hs = [1, 5, 40] if args.quick else HORIZONS
            data["axes"]["h"] = horizon_axis(hs, range(args.seeds), args.repeats)
        else:
            values = QUICK[key] if args.quick else AXES[key][1]
            data["axes"][key] = axis(key, values, CONTROLLERS, args.budget, args.repeats)
        _common.write("scaling", data, started, load_before)
    return data


def planners(args, started: float, load_before) -> dict:
    """The ``--planners`` set: axes N, M, V for :data:`PLANNERS`, then :data:`LARGE`."""
    previous = _common.read("scaling_planners") or {}
    data: dict = {"controllers": list(PLANNERS), "axes": dict(previous.get("axes", {}))}
    if "large" in previous:
        data["large"] = previous["large"]
    keys = [a for a in args.axes.split(",") if a]
    # where each part was measured: the command, start and load of the run that made it
    here = {"command": _common.command(), "started": time.strftime("%Y-%m-%d %H:%M:%S"),
            "load_before": load_before}  # fmt: skip
    data["provenance"] = dict(previous.get("provenance", {}))
    if not data["provenance"] and previous.get("axes"):
        old = {k: previous.get(k) for k in ("command", "started", "load_before", "load_after")}
        data["provenance"] = {key: old for key in previous["axes"]}
    data["provenance"].update({k: here for k in keys if k in PLANNER_AXES or k == "L"})
    for key in [k for k in keys if k in PLANNER_AXES]:
        values = PLANNER_AXES[key]
        data["axes"][key] = axis(key, values, PLANNERS, args.budget, args.repeats)
        _common.write("scaling_planners", data, started, load_before)
    if "D" in keys:
        data["axes"]["D"] = density_axis(DENSITY_SCALES, PLANNERS, args.budget, args.repeats)
        data["provenance"]["D"] = here
        _common.write("scaling_planners", data, started, load_before)
    if "L" in keys:
        data["large"] = large_point()
        _common.write("scaling_planners", data, started, load_before)
    return data


if __name__ == "__main__":
    main()
