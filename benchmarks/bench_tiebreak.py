"""``hch`` and ``hchp`` per planning call against N, and what the spread tie-break does in them.

For N = 12 .. 500 (everything else at the base configuration of docs/model.md
§8, runs of ``--steps`` steps, seeds ``0 .. --seeds - 1``) the states of every
planning call are recorded (``_replay.record``) and replayed from Python,
each call timed as this thread's CPU time; per call the fastest of
``--repeats`` replays counts (interference filtered out), and the figure is
the median over the calls. The same states are replayed once more with the
tie-break off (``hch``'s parameters with the variant of ``hc``: the same
candidates and points, scored without ties), so ``1 - hc / hch`` is the
tie-break's share of an ``hch`` plan (the spread comparisons, and the scoring
that ties force: a candidate that can at best tie is no longer pruned). Where the package has them
(``_kernels.score.tie_counters``), the counts of the tie-break's paths over all
calls are reported too: tied candidates, those decided by the O(N) bounds,
fast and exact O(N^2) sums.

``--perturb single`` moves one observer per candidate (``hch``'s option):
the O(N) row update then decides the ties. ``--sparse`` scales the field with
N (``width = height = 150 sqrt(N / 12)``), so that the observers keep the base
configuration's density: the sensor disks and the moves stay small against
the field.

The script only uses what both sides have, so an older revision runs it too,
for a before/after pair in alternating processes::

    python benchmarks/bench_tiebreak.py --label after
    python benchmarks/bench_tiebreak.py --label before --source <export of ababe40>

(``--source DIR``: import the package from ``DIR/src`` instead of this tree's.)

Results: ``benchmarks/results/tiebreak-<label>.json``, with power laws fitted
over the upper 4 points.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import _common

_common.setup_env()
if "--source" in sys.argv:  # before ctograph is imported: the other tree's package
    sys.path.insert(0, str(Path(sys.argv[sys.argv.index("--source") + 1]) / "src"))

import numpy as np  # noqa: E402

import _replay  # noqa: E402
from ctograph import ControllerSpec, Scenario  # noqa: E402
from ctograph._kernels.fastcall import FastCall, layout  # noqa: E402
from ctograph._kernels.hill_climb import HC  # noqa: E402
from ctograph._kernels.planner import kernel_of  # noqa: E402
from ctograph._kernels.state import new_work  # noqa: E402

try:  # absent before the bounded tie-break
    from ctograph._kernels.score import tie_counters
except ImportError:
    tie_counters = None

NS = [12, 25, 50, 100, 200, 500]
CONTROLLERS = ("hch", "hchp")


def replay(runs, repeats: int, variant=None) -> tuple[np.ndarray, dict]:
    """Best-of-``repeats`` CPU nanoseconds per call, and the summed tie counters.

    ``variant`` replaces the planner's variant (``HC``: the tie-break off);
    the outputs are then not checked against the recorded ones.
    """
    best = None
    counts: dict[str, int] = {}
    for rep in range(repeats):
        ns = []
        for run in runs:
            params = run["params"] if variant is None else run["params"]._replace(variant=variant)
            work = new_work(run["n_float"], run["n_int"])
            out = np.empty_like(run["out"][0])
            calls = [
                (params, work, int(run["calls"][i]), run["key"], _replay.state_of(run, i),
                 run["graph"], run["rules"], out)
                for i in range(run["calls"].shape[0])
            ]  # fmt: skip
            fast = FastCall(kernel_of(type(params)))
            key = layout(calls[0])
            for i, a in enumerate(calls):
                t0 = time.thread_time_ns()
                fast.call(key, *a)
                ns.append(time.thread_time_ns() - t0)
                if variant is None and not np.array_equal(out, run["out"][i]):
                    raise AssertionError(f"replayed call {i} differs from the recorded one")
                if rep == 0 and variant is None and tie_counters is not None:
                    # the scorer's scratch follows the planner's two per-target int columns
                    m = run["scenario"].n_targets
                    for k, v in tie_counters(work.i[2 * m :]).items():
                        counts[k] = counts.get(k, 0) + v
        ns = np.array(ns)
        best = ns if best is None else np.minimum(best, ns)
    return best, counts


def point(n: int, steps: int, seeds: int, repeats: int, sparse: bool, perturb: str) -> dict:
    s = Scenario(n_observers=n, n_steps=steps)
    if sparse:
        side = 150.0 * (n / 12) ** 0.5
        s = s.replace(width=side, height=side)
    out = {}
    for name in CONTROLLERS:
        runs = _replay.record(s, ControllerSpec(name, {"perturb": perturb}), range(seeds))
        ns, counts = replay(runs, repeats)
        d = {"plans": int(ns.size), "plan_us": float(np.median(ns)) / 1e3}
        if name == "hch":
            off, _ = replay(runs, repeats, variant=HC)
            d["ties_off_us"] = float(np.median(off)) / 1e3
            d["tie_share"] = 1.0 - d["ties_off_us"] / d["plan_us"]
        if counts:
            d["ties"] = counts
        out[name] = d
        share = f"  tie-break share {d['tie_share']:.0%}" if "tie_share" in d else ""
        print(f"N={n:<4d} {name:5s} {d['plan_us']:10.1f} us/plan{share}  {counts or ''}",
              flush=True)  # fmt: skip
    return out


def main(argv=None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--label", default="after")
    p.add_argument("--ns", default=",".join(map(str, NS)))
    p.add_argument("--steps", type=int, default=200)
    p.add_argument("--seeds", type=int, default=1)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--source", default="", help="a checkout whose src/ is measured instead")
    p.add_argument("--sparse", action="store_true", help="field scaled with N (constant density)")
    p.add_argument("--perturb", default="joint", choices=["joint", "single"])
    args = p.parse_args(argv)
    started, load_before = time.time(), _common.load()
    ns = [int(x) for x in args.ns.split(",")]
    points = {n: point(n, args.steps, args.seeds, args.repeats, args.sparse, args.perturb)
              for n in ns}  # fmt: skip
    fits = {}
    for name in CONTROLLERS:
        y = [points[n][name]["plan_us"] for n in ns]
        fits[name] = _common.fit_power(ns, y, tail=4)
    exponents = {k: round(v["exponent"], 2) for k, v in fits.items()}
    print("fitted exponents (upper 4 points):", exponents)
    source = _common.describe_source(args.source)
    data = {"label": args.label, "sparse": args.sparse, "perturb": args.perturb,
            "source": source, "ns": ns, "points": points, "fits": fits}  # fmt: skip
    _common.write(f"tiebreak-{args.label}", data, started, load_before)
    return data


if __name__ == "__main__":
    main()
