"""Speed of ``target_motion = "sumo"`` on Helsinki, and the share of it spent in SUMO.

The shipped Helsinki map is written as a SUMO network (``ctograph.sumo.write_net``:
one lane each way at 50 km/h, traffic lights guessed by netconvert) into a
temporary folder; the run's graph is read back from that ``.net.xml``. The world
is docs/helsinki.toml's (1 s a step, cars capped at 11 m/s, UAVs at 15 m/s,
a plan every 4 s) with ``kmeans``, at two sizes: 24 vehicles and 12 observers,
and 1,000 vehicles and 100 observers. For each: steps per second of a whole
run (``Simulation.run()``, compiled before timing, SUMO started outside the
timing), the share of that time spent in SUMO (its steps and the libsumo calls
that read and steer the vehicles; ``SumoFleet.sumo_seconds`` during the run,
without SUMO's start, which is outside the timing), and, as the
reference on the same graph, a compiled ``trips`` run. The variants alternate
within each repeat, one process; medians reported.

Needs the ``[traffic]`` extra. Usage::

    python benchmarks/bench_sumo.py [--repeats 3] [--steps 1800] [--steps-large 600]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import _common

_common.setup_env()

import numpy as np  # noqa: E402

from ctograph import Simulation, roads  # noqa: E402
from ctograph.runconfig import build_run  # noqa: E402
from ctograph.sumo import write_net  # noqa: E402


def timed(scenario) -> dict:
    sim = Simulation(scenario, "kmeans", 0)
    sim.compile()
    fleet = sim.sumo_fleet
    # SUMO started (network loaded, vehicles added) in the constructor, outside the timing
    started_in_sumo = fleet.sumo_seconds if fleet is not None else 0.0
    start = time.perf_counter()
    r = sim.run()
    seconds = time.perf_counter() - start
    out = {"steps_per_s": scenario.n_steps / seconds, "rho": r.rho}
    if fleet is not None:
        out["sumo_share"] = (fleet.sumo_seconds - started_in_sumo) / seconds
        out["sumo_start_seconds"] = started_in_sumo
        out["reroutes"] = fleet.reroutes
        out["on_road"] = fleet.on_road
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--steps", type=int, default=1800, help="steps of the 24-vehicle runs")
    ap.add_argument("--steps-large", type=int, default=600, help="steps of the 1,000-vehicle runs")
    args = ap.parse_args()
    started, load = time.time(), _common.load()
    base, _ = build_run(_common.DOCS / "helsinki.toml", {}, None, {})
    results = {}
    with tempfile.TemporaryDirectory() as tmp:
        net = write_net(roads.load("helsinki"), Path(tmp) / "helsinki.net.xml")
        for m, n, steps in ((24, 12, args.steps), (1000, 100, args.steps_large)):
            sumo = base.replace(graph=str(net), target_motion="sumo", n_targets=m,
                                n_observers=n, n_steps=steps)  # fmt: skip
            variants = {"kmeans, sumo": sumo, "kmeans, trips": sumo.replace(target_motion="trips")}
            for s in variants.values():  # compile and warm
                timed(s.replace(n_steps=20))
            runs = {label: [] for label in variants}
            for _ in range(args.repeats):
                for label, s in variants.items():
                    runs[label].append(timed(s))
            row = {}
            for label, got in runs.items():
                row[label] = {
                    key: _common.summary([g[key] for g in got]) for key in got[0] if key != "rho"
                }
                row[label]["rho"] = got[0]["rho"]
                share = np.median([g.get("sumo_share", np.nan) for g in got])
                print(
                    f"M={m:5d} N={n:4d} {label:14s} "
                    f"{np.median([g['steps_per_s'] for g in got]):10.0f} steps/s"
                    + (
                        f", {100 * share:.0f} % in SUMO, {got[0]['on_road']} on the road at the end"
                        if np.isfinite(share)
                        else ""
                    ),
                    flush=True,
                )
            results[f"M={m}, N={n}"] = row
        graph = roads.load(str(net))
        results["graph"] = {"vertices": graph.n_vertices, "edges": graph.n_edges}
    data = {"results": results, "steps": args.steps, "steps_large": args.steps_large}
    _common.write("sumo_speed", data, started, load)


if __name__ == "__main__":
    main()
