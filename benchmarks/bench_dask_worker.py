"""What a Dask worker adds to the CPU time of the same sweep chunk, and which settings remove it.

One chunk (``--runs`` kmeans runs of the base world, ``--steps`` steps each,
built and run as a sweep's worker does) is timed, ``--repeats`` times per
variant and round, with the variants alternating by round:

- ``local``: in this process;
- ``dask-default``: as a task on a one-worker, one-thread ``LocalCluster``
  with Dask's default settings;
- ``dask-no-profile``: the same with the workers' statistical profiler off;
- ``dask-quiet``: with ``bench_cluster.QUIET_WORKERS`` (profiler off, slower
  event-loop tick and monitors).

Each chunk reports the CPU time of its own thread (``time.thread_time``) and of
its whole process (``time.process_time``: the worker's other threads
included) over the chunk, and its wall time. One worker only, so the figures
do not depend on the second core being free.

Usage::

    python benchmarks/bench_dask_worker.py [--runs 500] [--steps 100] [--repeats 6] [--rounds 2]
"""

from __future__ import annotations

import argparse
import time

import _common

_common.setup_env()

from bench_cluster import QUIET_WORKERS  # noqa: E402

VARIANTS = ("local", "dask-default", "dask-no-profile", "dask-quiet")
SETTINGS = {
    "dask-default": {},
    "dask-no-profile": {"distributed.worker.profile.enabled": False},
    "dask-quiet": QUIET_WORKERS,
}


def chunk(runs: int, steps: int) -> tuple[float, float, float]:
    """(thread CPU, process CPU, wall) seconds of ``runs`` kmeans runs, as a sweep chunk runs."""
    from ctograph import ControllerSpec, Scenario, simulate
    from ctograph.world import World

    scenario, spec = Scenario(n_steps=steps), ControllerSpec("kmeans")
    t0, p0, w0 = time.thread_time(), time.process_time(), time.perf_counter()
    for seed in range(runs):
        simulate(scenario, spec, seed, world=World.build(scenario, seed))
    return time.thread_time() - t0, time.process_time() - p0, time.perf_counter() - w0


def on_dask(settings: dict, runs: int, steps: int, repeats: int) -> list:
    import dask
    from distributed import Client, LocalCluster

    with dask.config.set(settings):
        cluster = LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                               dashboard_address=":0")  # fmt: skip
        with cluster, Client(cluster) as client:
            client.submit(chunk, 20, steps, pure=False).result()  # imports, kernels loaded
            return [client.submit(chunk, runs, steps, pure=False).result() for _ in range(repeats)]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=500)
    ap.add_argument("--steps", type=int, default=100)
    ap.add_argument("--repeats", type=int, default=6)
    ap.add_argument("--rounds", type=int, default=2)
    args = ap.parse_args()
    started, load_before = time.time(), _common.load()
    chunk(20, args.steps)  # compile or load the kernels here too
    samples = {v: [] for v in VARIANTS}
    for r in range(args.rounds):
        order = VARIANTS if r % 2 == 0 else VARIANTS[::-1]
        for v in order:
            if v == "local":
                got = [chunk(args.runs, args.steps) for _ in range(args.repeats)]
            else:
                got = on_dask(SETTINGS[v], args.runs, args.steps, args.repeats)
            samples[v] += got
            print(f"round {r} {v}: process CPU {[round(g[1], 3) for g in got]}", flush=True)
    out = {}
    for v, got in samples.items():
        out[v] = {
            "thread_cpu_s": _common.summary([g[0] for g in got]),
            "process_cpu_s": _common.summary([g[1] for g in got]),
            "wall_s": _common.summary([g[2] for g in got]),
        }
    local = out["local"]["process_cpu_s"]["median"]
    for v in VARIANTS[1:]:
        out[v]["process_cpu_over_local"] = out[v]["process_cpu_s"]["median"] / local
        print(f"{v}: process CPU / local {out[v]['process_cpu_over_local']:.3f}")
    data = {"runs": args.runs, "steps": args.steps, "repeats": args.repeats,
            "rounds": args.rounds, "quiet_workers": QUIET_WORKERS, "variants": out}  # fmt: skip
    _common.write("dask_worker", data, started, load_before)


if __name__ == "__main__":
    main()
