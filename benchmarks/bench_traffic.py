"""Speed of the target motion models and of turn learning (docs/traffic.md).

Steps per second of whole compiled runs on the shipped Helsinki map
(docs/helsinki.toml's world), ``kmeans`` planning, for: ``random-walk``,
``trips``, and ``trips`` with the turn counting of the ``learned`` predictor
(``hchp`` with ``predictor = learned`` against ``hchp`` uniform, the only
difference being the counting and the learned prediction); and ``trips`` on
the map's road speeds (``road_speeds = "map"``: each road at min(RV, its
speed), routes by time) for ``kmeans`` and for ``hchp`` with the ``oracle``
(time-budget prediction) and ``learned`` (turns and speeds learned)
predictors, against the same without speeds. Two sizes: 24
targets and 12 observers, and 1,000 targets and 100 observers. The variants
alternate within each repeat, same seed, one process (each compiled before
timing); medians reported. Also the route table's build time for the map.

Usage::

    python benchmarks/bench_traffic.py [--repeats 5] [--steps 2000]
"""

from __future__ import annotations

import argparse
import time

import _common

_common.setup_env()

import numpy as np  # noqa: E402

from ctograph import ControllerSpec, Simulation  # noqa: E402
from ctograph.runconfig import build_run  # noqa: E402
from ctograph.traffic import route_table  # noqa: E402
from ctograph.world import World  # noqa: E402

VARIANTS = {
    "kmeans, random-walk": ("random-walk", ControllerSpec("kmeans")),
    "kmeans, trips": ("trips", ControllerSpec("kmeans")),
    "hchp uniform, trips": ("trips", ControllerSpec("hchp")),
    "hchp learned, trips": ("trips", ControllerSpec("hchp", {"predictor": "learned"})),
    "hchp oracle, trips": ("trips", ControllerSpec("hchp", {"predictor": "oracle"})),
    "kmeans, trips+speeds": ("trips+speeds", ControllerSpec("kmeans")),
    "hchp learned, trips+speeds": (
        "trips+speeds",
        ControllerSpec("hchp", {"predictor": "learned"}),
    ),
    "hchp oracle, trips+speeds": ("trips+speeds", ControllerSpec("hchp", {"predictor": "oracle"})),
}
SIZES = ((24, 12), (1000, 100))


def steps_per_second(scenario, spec, world) -> float:
    sim = Simulation(scenario, spec, 0, world=world)
    sim.compile()
    start = time.perf_counter()
    sim.run()
    return scenario.n_steps / (time.perf_counter() - start)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--steps", type=int, default=2000)
    args = ap.parse_args()
    started, load = time.time(), _common.load()
    base, _ = build_run(_common.DOCS / "helsinki.toml", {}, None, {})
    results = {}
    for m, n in SIZES:
        worlds = {}
        for motion in ("random-walk", "trips", "trips+speeds"):
            speeds = "map" if motion.endswith("+speeds") else "ignore"
            s = base.replace(n_targets=m, n_observers=n, n_steps=args.steps,
                             target_motion=motion.removesuffix("+speeds"),
                             road_speeds=speeds)  # fmt: skip
            worlds[motion] = (s, World.build(s, 0))
        times = {label: [] for label in VARIANTS}
        for motion, spec in VARIANTS.values():  # compile and warm every variant first
            s = worlds[motion][0]
            steps_per_second(s.replace(n_steps=10), spec, World.build(s.replace(n_steps=10), 0))
        for _ in range(args.repeats):
            for label, (motion, spec) in VARIANTS.items():
                s, w = worlds[motion]
                times[label].append(steps_per_second(s, spec, w))
        results[f"M={m}, N={n}"] = {k: _common.summary(v) for k, v in times.items()}
        for label, v in times.items():
            print(f"M={m:5d} N={n:4d} {label:27s} {np.median(v):10.0f} steps/s", flush=True)
    graph = worlds["trips"][1].graph
    build = []
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        route_table(graph)
        build.append(time.perf_counter() - t0)
    results["route_table_seconds"] = _common.summary(build)
    print(f"route table of {graph.n_vertices} vertices: {np.median(build):.3f} s (median)")
    timed_world = worlds["trips+speeds"][1]
    timed = []
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        route_table(graph, timed_world.pace)
        timed.append(time.perf_counter() - t0)
    results["route_table_by_time_seconds"] = _common.summary(timed)
    print(f"route table by travel time: {np.median(timed):.3f} s (median)")
    _common.write("traffic_speed", {"results": results, "steps": args.steps}, started, load)


if __name__ == "__main__":
    main()
