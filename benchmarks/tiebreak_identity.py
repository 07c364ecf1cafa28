"""Digests of ``hch``/``hchp`` runs that take every path of the spread tie-break, to compare trees.

Table 1 runs N = 12, where every tie takes the fixed-order sum; this covers
N = 33 .. 200 (the O(N) bounds, the fast sums and the exact sums), both
``perturb`` modes, both ``origin`` modes (at N = 40 and 100), fields of
150 and 1,500, seeds 0 and 1: 112 runs of 200 steps. For each it records a
digest of the per-step count series and rho. Run it on two trees and compare
the files::

    python benchmarks/tiebreak_identity.py --out ours.json
    python benchmarks/tiebreak_identity.py --out base.json --source <export of ababe40>
    python benchmarks/tiebreak_identity.py --compare ours.json base.json
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from pathlib import Path

import _common

_common.setup_env()
if "--source" in sys.argv:  # before ctograph is imported: the other tree's package
    sys.path.insert(0, str(Path(sys.argv[sys.argv.index("--source") + 1]) / "src"))

import numpy as np  # noqa: E402

from ctograph import ControllerSpec, Scenario  # noqa: E402
from ctograph.simulation import simulate  # noqa: E402


def digests() -> dict[str, str]:
    out = {}
    for n in (33, 40, 60, 100, 200):
        for width in (150.0, 1500.0):
            for name in ("hch", "hchp"):
                for perturb in ("joint", "single"):
                    for origin in ("positions", "destinations"):
                        if origin == "destinations" and n not in (40, 100):
                            continue
                        for seed in (0, 1):
                            s = Scenario(n_observers=n, n_steps=200, width=width, height=width)
                            spec = ControllerSpec(name, {"perturb": perturb, "origin": origin})
                            r = simulate(s, spec, seed=seed)
                            counts = np.ascontiguousarray(r.counts).tobytes()
                            digest = hashlib.sha256(counts).hexdigest()[:16]
                            out[f"{n}/{width:g}/{name}/{perturb}/{origin}/{seed}"] = (
                                f"{digest} {r.rho!r}"
                            )
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--out", help="write the digests to this JSON file")
    p.add_argument("--source", default="", help="a checkout whose src/ is run instead")
    p.add_argument("--compare", nargs=2, metavar=("A", "B"), help="compare two digest files")
    args = p.parse_args(argv)
    if args.compare:
        a, b = (json.loads(Path(f).read_text()) for f in args.compare)
        differ = sorted(k for k in a.keys() | b.keys() if a.get(k) != b.get(k))
        print(f"{len(a)} and {len(b)} runs; {len(differ)} differ", *differ[:20], sep="\n")
        return 1 if differ else 0
    d = digests()
    Path(args.out).write_text(json.dumps(d, indent=0) + "\n")
    print(f"{len(d)} runs")
    return 0


if __name__ == "__main__":
    sys.exit(main())
