"""Peak memory of one run without trajectories, against N, M and the graph size.

Each point runs in a fresh Python process: it imports ctograph and runs a tiny
simulation with the controller (so the compiled code is loaded), reads its
resident memory, then builds the world and runs the full scenario, and reports
the growth of its peak resident memory (``ru_maxrss``). That growth is what
the run holds: world, state, scratch and the controller's workspace. The
workspace each controller reserves (``Controller.workspace``, zero-filled
lazily by the OS, so resident only where a kernel writes) is reported too.

Usage::

    python benchmarks/bench_memory.py [--quick]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time

import _common

CHILD = r"""
import json, resource, sys
import psutil
from ctograph import Scenario
from ctograph.controllers import make
from ctograph.simulation import simulate
from ctograph.world import World
field, value, name, steps = sys.argv[1], int(sys.argv[2]), sys.argv[3], int(sys.argv[4])
simulate(Scenario(n_steps=8), name, seed=0)
World.build(Scenario(n_vertices=100), 0)
proc = psutil.Process()
base_rss = proc.memory_info().rss
s = Scenario(n_steps=steps, **{field: value})
w = World.build(s, 0)
after_world = proc.memory_info().rss
r = simulate(s, name, seed=0, world=w)
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
nf, ni = make(name).workspace(s)
g = w.graph
graph_bytes = sum(a.nbytes for a in (g.xy, g.indptr, g.indices, g.lengths, g.edges))
print(json.dumps({"base_rss_mb": base_rss / 2**20,
                  "world_rss_growth_mb": (after_world - base_rss) / 2**20,
                  "peak_growth_mb": (peak - base_rss) / 2**20, "peak_rss_mb": peak / 2**20,
                  "workspace_mb": (8 * nf + 8 * ni) / 2**20, "graph_mb": graph_bytes / 2**20,
                  "rho": r.rho}))
"""

POINTS = {
    "n_targets": ([24, 1000, 10_000, 100_000], ("hold", "hch", "hchp")),
    "n_observers": ([12, 100, 1000], ("hold", "hch")),
    "n_vertices": ([40, 1000, 10_000, 100_000], ("hold", "hchp")),
}
QUICK = {
    "n_targets": ([24, 100_000], ("hold", "hchp")),
    "n_observers": ([12, 1000], ("hold",)),
    "n_vertices": ([40, 100_000], ("hold",)),
}


def child(field, value, name, steps) -> dict:
    env = _common.subprocess_env()
    p = subprocess.run([sys.executable, "-c", CHILD, field, str(value), name, str(steps)],
                       env=env, capture_output=True, text=True, cwd=_common.ROOT)  # fmt: skip
    if p.returncode != 0:
        err = _common.scrub(p.stderr).strip()
        return {"error": err.splitlines()[-1] if err else "failed"}
    return json.loads(p.stdout.strip().splitlines()[-1])


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--steps", type=int, default=40, help="steps per run (memory does not grow)")
    args = ap.parse_args(argv)
    started, load_before = time.time(), _common.load()
    spec = QUICK if args.quick else POINTS
    out = {}
    for field, (values, names) in spec.items():
        rows = []
        for v in values:
            for name in names:
                d = child(field, v, name, args.steps)
                d.update(field=field, value=v, controller=name)
                rows.append(d)
                if "error" in d:
                    print(f"{field}={v} {name}: {d['error']}", flush=True)
                    continue
                print(f"{field}={v:<7d} {name:6s} peak growth {d['peak_growth_mb']:8.1f} MB "
                      f"(workspace {d['workspace_mb']:8.1f} MB, graph {d['graph_mb']:6.2f} MB, "
                      f"process peak {d['peak_rss_mb']:6.0f} MB)", flush=True)  # fmt: skip
        out[field] = rows
    _common.write("memory", {"steps": args.steps, "axes": out}, started, load_before)
    return out


if __name__ == "__main__":
    main()
