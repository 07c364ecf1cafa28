"""Why ``hchp`` loses with the ``oracle`` predictor on Helsinki trips: reach against horizon.

hchp moves each observer at most ``delta`` per coordinate from where it is and
scores candidates on the targets' predicted points ``horizon`` steps ahead.
If the loss with a sharp (oracle) forecast comes from forecasts beyond an
observer's reach, it must shrink as ``delta`` grows or ``horizon`` shrinks.
For each variant: rho of hchp with ``uniform`` and with ``oracle`` on the same
seeds (paired: the same worlds and trips), the paired difference and its 95 %
Student-t interval. World: docs/helsinki.toml with ``target_motion = "trips"``.

Usage::

    python benchmarks/hchp_oracle_reach.py [--seeds 20]

Writes ``benchmarks/results/hchp_oracle_reach.json``; docs/traffic.md quotes it.
"""

from __future__ import annotations

import argparse
import time

import _common

_common.setup_env()

import numpy as np  # noqa: E402

from ctograph import ControllerSpec, simulate  # noqa: E402
from ctograph.world import World  # noqa: E402
from traffic_compare import interval, worlds  # noqa: E402

VARIANTS = {
    "default (delta 10 m, horizon 10 steps)": {},
    "horizon 4": {"horizon": 4},
    "horizon 1": {"horizon": 1},
    "delta 30 m": {"delta": 30.0},
    "delta 60 m": {"delta": 60.0},
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=20)
    args = ap.parse_args()
    started, load_before = time.time(), _common.load()
    scenario = worlds()["helsinki"].replace(target_motion="trips")
    out = {}
    for label, extra in VARIANTS.items():
        rho = {p: [] for p in ("uniform", "oracle")}
        for seed in range(args.seeds):
            world = World.build(scenario, seed)
            for p in rho:
                spec = ControllerSpec("hchp", {"predictor": p, **extra})
                rho[p].append(simulate(scenario, spec, seed, world=world).rho)
        diff, half = interval(np.subtract(rho["oracle"], rho["uniform"]))
        means = {p: float(np.mean(v)) for p, v in rho.items()}
        out[label] = {"params": extra, **means, "diff": diff, "half": half}
        print(f"{label}: uniform {out[label]['uniform']:.4f}, oracle {out[label]['oracle']:.4f}, "
              f"oracle - uniform {diff:+.4f} ± {half:.4f}", flush=True)  # fmt: skip
    _common.write("hchp_oracle_reach", {"seeds": args.seeds, "variants": out}, started,
                  load_before)  # fmt: skip


if __name__ == "__main__":
    main()
