"""What a 5x faster ``greedy-predictive`` costs in rho, if it is bought with coarser settings.

The kernel's exact work per plan at the base configuration is bounded by the
prediction and the cover lists (docs/performance.md section 14). The other
road to speed is to do less: fewer sample blocks of the horizon
(``n_samples``), fewer predicted points per target (``max_paths``), fewer
moves per observer (``max_moves``), fewer local-search sweeps. For each
variant, on the 15 columns of Table 1 (docs/model.md §8), seeds 0..``--seeds``-1,
this gives the paired rho difference against the defaults with its 95 %
Student-t interval, whether every column stays inside +-0.005 (the issue's
bar for an approximation), and the CPU time of a whole run against the
defaults' (the same runs, summed; ``time.process_time``).

Usage::

    python benchmarks/greedy_fast_settings.py [--seeds 20]

Writes ``benchmarks/results/greedy_fast_settings.json``.
"""

from __future__ import annotations

import argparse
import time

import _common

_common.setup_env()

import numpy as np  # noqa: E402

from ctograph import ControllerSpec, Scenario, simulate  # noqa: E402
from planner_ablation import _cell, columns, paired  # noqa: E402

VARIANTS = {
    "defaults": {},
    "n_samples=3": {"n_samples": 3},
    "max_paths=8": {"max_paths": 8},
    "n_samples=3, max_paths=8": {"n_samples": 3, "max_paths": 8},
    "n_samples=2, max_paths=4, max_moves=8": {"n_samples": 2, "max_paths": 4, "max_moves": 8},
    "+ local_sweeps=1, swap_sweeps=0": {
        "n_samples": 2,
        "max_paths": 4,
        "max_moves": 8,
        "local_sweeps": 1,
        "swap_sweeps": 0,
    },  # fmt: skip
}
BAR = 0.005


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=20)
    args = ap.parse_args()
    started, load_before = time.time(), _common.load()
    keys = sorted({key for *_, key in columns()})
    simulate(Scenario(n_steps=20), ControllerSpec("greedy-predictive"), 0)  # compile
    rho = {v: {k: [] for k in keys} for v in VARIANTS}
    cpu = {v: 0.0 for v in VARIANTS}
    for key in keys:
        scenario = Scenario(**_cell(key))
        for seed in range(args.seeds):
            for v, params in VARIANTS.items():
                t = time.process_time()
                r = simulate(scenario, ControllerSpec("greedy-predictive", params), seed)
                cpu[v] += time.process_time() - t
                rho[v][key].append(r.rho)
    out = {}
    for v in VARIANTS:
        cols = {}
        for _sweep, field, value, key in columns():
            mean, half, _ = paired(rho[v][key], rho["defaults"][key])
            cols[f"{field}={value:g}"] = {"diff": mean, "half": half}
        worst = max(
            max(abs(c["diff"] - c["half"]), abs(c["diff"] + c["half"])) for c in cols.values()
        )
        out[v] = {
            "params": VARIANTS[v],
            "cpu_seconds": cpu[v],
            "speedup": cpu["defaults"] / cpu[v],
            "mean_rho": float(np.mean([np.mean(x) for x in rho[v].values()])),
            "columns": cols,
            "worst_interval_end": worst,
            "inside_bar": worst <= BAR,
        }
        print(f"{v}: x{out[v]['speedup']:.2f}, worst interval end {worst:.4f}, "
              f"{'inside' if worst <= BAR else 'outside'} +-{BAR}", flush=True)  # fmt: skip
    _common.write("greedy_fast_settings", {"seeds": args.seeds, "bar": BAR, "variants": out},
                  started, load_before)  # fmt: skip


if __name__ == "__main__":
    main()
