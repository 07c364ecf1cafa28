"""A sweep on a Dask ``LocalCluster`` against the same sweep on the local backend.

A sweep file of ``--runs`` runs (the base world of docs/model.md §8 with
``--steps`` steps, one controller, ``--runs`` seeds) is written to a
temporary folder and run through ``ctograph.experiments.runner.run_sweep``
in a child Python, once per backend and round:

- ``local``: ``backend="local"``, ``jobs=2`` (workers forked from the child,
  sharing the kernels it loaded);
- ``dask-cold``: ``backend="dask"`` on a ``distributed.LocalCluster`` this
  script starts (2 worker processes, 1 thread each), its workers restarted
  first (``client.restart()``), so that each imports ctograph and loads the
  compiled kernels itself during the sweep;
- ``dask-warm``: the same cluster again, its workers as the cold sweep left
  them (ctograph imported, kernels loaded).

The order of the three alternates by round. Each sweep writes a fresh store.
Figures per sweep: the sweep's own wall time (``SweepRun.wall_seconds``: from
opening the store to the last part written) and runs per second over it, and
per round the Dask sweep's wall time over the local one's (a paired ratio:
both ran under nearly the same load); the child's wall time (Python start and
imports included); the chunks (= Dask tasks; the same for every backend, 2
workers either way); CPU time (less sensitive to other load than wall time):
the child's own and its forked workers' (``getrusage``), the Dask workers'
and this process's (``psutil``, before and after). The runs' own compute
time ``C`` is the CPU time of the local sweeps' forked workers (they do
nothing but run the chunks), median over the rounds; the overhead per task of
a sweep is ``(CPU - C) / tasks`` (its CPU time in all processes beyond the
runs', per chunk: start-up, imports, kernel loading, scheduling,
serialisation, storing), and ``(2 W - C) / tasks`` in wall time (``W`` the
sweep's wall time on 2 workers; idle tails and other load included). The
scheduler's task stream (``distributed.get_task_stream``) gives each Dask
task's compute time on its worker too.

Memory: the ``LocalCluster``'s scheduler runs in this process (its workers
are separate processes; checked with ``client.run_on_scheduler(os.getpid)``),
and the sweep's client in the child, so the scheduler's memory is this
process's resident set size (``psutil``), sampled every 50 ms during each Dask
sweep: before, peak, and the growth; the workers' RSS at the end of each sweep
too. Finally the stores of every sweep must hold the same rows: the same run
keys, and the same ``rho`` for each key (exactly).

Usage::

    python benchmarks/bench_cluster.py [--runs 20000] [--steps 100] [--controller kmeans]
        [--rounds 2] [--chunk-size N] [--worker-config quiet|default]

The cluster's workers get ``QUIET_WORKERS`` by default (``--worker-config
default``: Dask's own settings); ``bench_dask_worker.py`` measures what each
setting costs on one worker.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import _common

_common.setup_env()

WORKERS = 2
#: Seconds between two samples of the scheduler's memory.
SAMPLE_SECONDS = 0.05


def sweep_text(runs: int, steps: int, controller: str) -> str:
    """A sweep file: the base world with ``steps`` steps, one controller, ``runs`` seeds."""
    return (
        'name = "cluster-bench"\n'
        f'description = "{runs} runs of {controller}, {steps} steps each"\n'
        f"seeds = {{ start = 0, count = {runs} }}\n\n"
        f"[base]\nn_steps = {steps}\n\n"
        f'[[controllers]]\nname = "{controller}"\n'
    )


def child(sweep_path: str, out: str, backend: str, scheduler: str, chunk_size: int) -> None:
    """Run the sweep (in the child Python); print what ``run_sweep`` did as one JSON line."""
    from ctograph.experiments.runner import run_sweep
    from ctograph.experiments.sweep import load_sweep

    done = run_sweep(
        load_sweep(sweep_path),
        out,
        jobs=WORKERS,
        backend=backend,
        scheduler=scheduler or None,
        chunk_size=chunk_size or None,
    )
    import resource

    def cpu(who):
        r = resource.getrusage(who)
        return r.ru_utime + r.ru_stime

    # the forked local workers are reaped by now: their CPU time is the children's
    print(json.dumps({"wall_seconds": done.wall_seconds, "n_done": done.n_done,
                      "workers": done.workers, "child_cpu_seconds": cpu(resource.RUSAGE_SELF),
                      "local_workers_cpu_seconds": cpu(resource.RUSAGE_CHILDREN)}))  # fmt: skip


class RssSampler:
    """This process's resident set size, sampled in a thread while entered (bytes)."""

    def __init__(self):
        import psutil

        self.process = psutil.Process()
        self.samples: list[int] = []

    def __enter__(self):
        self.before = self.process.memory_info().rss
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()
        return self

    def _run(self):
        while not self.stop.wait(SAMPLE_SECONDS):
            self.samples.append(self.process.memory_info().rss)

    def __exit__(self, *exc):
        self.stop.set()
        self.thread.join()
        self.after = self.process.memory_info().rss

    def figures(self) -> dict:
        peak = max([self.before, self.after, *self.samples])
        mib = 1 << 20
        return {
            "before_mib": round(self.before / mib, 1),
            "peak_mib": round(peak / mib, 1),
            "after_mib": round(self.after / mib, 1),
            "growth_mib": round((peak - self.before) / mib, 1),
            "samples": len(self.samples),
        }


def worker_rss() -> int:
    import psutil

    return psutil.Process().memory_info().rss


def process_cpu() -> float:
    """CPU seconds (user + system) of the calling process so far."""
    import psutil

    t = psutil.Process().cpu_times()
    return t.user + t.system


def run_child(sweep_path: Path, out: Path, backend: str, scheduler: str, chunk_size) -> dict:
    cmd = [sys.executable, __file__, "--child", str(sweep_path), str(out), backend,
           scheduler, str(chunk_size or 0)]  # fmt: skip
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, env=_common.subprocess_env(), capture_output=True, text=True,
                          timeout=3600)  # fmt: skip
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise RuntimeError(f"{backend} sweep failed:\n{_common.scrub(proc.stderr)}")
    done = json.loads(proc.stdout.strip().splitlines()[-1])
    return {"process_seconds": wall, **done}


def task_compute(stream: list[dict]) -> tuple[int, float, float]:
    """(tasks, seconds computing, seconds transferring/deserialising) of a task stream."""
    compute = other = 0.0
    keys = set()
    for rec in stream:
        keys.add(rec["key"])
        for ss in rec["startstops"]:
            span = ss["stop"] - ss["start"]
            if ss["action"] == "compute":
                compute += span
            else:
                other += span
    return len(keys), compute, other


#: Dask settings for workers that only run sweep chunks. By default a worker samples its
#: threads' stacks every 10 ms for the dashboard's profile and wakes its event loop every
#: 20 ms; each wake-up takes the GIL from the thread running the runs. On one worker
#: (bench_dask_worker.py, 500 kmeans runs a task, median process CPU over the same chunk
#: run in-process, two runs at load 5-6): Dask's defaults +17 % and +32 %, the profiler
#: off +8 % and +16 %, all of these +7 % and +0 %.
QUIET_WORKERS = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "5s",
    "distributed.worker.memory.monitor-interval": "1s",
}


def read_rho(store: Path) -> dict[str, float]:
    import pandas as pd

    df = pd.read_parquet(store / "runs", columns=["run_key", "rho"])
    if df["run_key"].duplicated().any():
        raise AssertionError(f"{store.name}: a run key stored twice")
    return dict(zip(df["run_key"], df["rho"], strict=True))


def bench(args) -> dict:
    from distributed import Client, LocalCluster, get_task_stream

    tmp = Path(tempfile.mkdtemp(prefix="ctograph-cluster-"))
    sweep_path = tmp / "sweep.toml"
    sweep_path.write_text(sweep_text(args.runs, args.steps, args.controller))
    # compile (or load) the kernels into the benchmarks' cache, untimed
    warm = tmp / "warm.toml"
    warm.write_text(sweep_text(4, args.steps, args.controller))
    run_child(warm, tmp / "warm", "local", "", None)

    import dask

    if args.worker_config == "quiet":
        dask.config.set(QUIET_WORKERS)  # the nannies hand it to the worker processes
    cluster = LocalCluster(n_workers=WORKERS, threads_per_worker=1, processes=True,
                           dashboard_address=":0")  # fmt: skip
    client = Client(cluster)
    try:
        scheduler_pid = client.run_on_scheduler(os.getpid)
        if scheduler_pid != os.getpid():
            raise RuntimeError("the LocalCluster's scheduler is not in this process")
        address = cluster.scheduler_address
        sweeps = []
        for r in range(args.rounds):
            order = ["local", "dask-cold", "dask-warm"]
            if r % 2:
                order = ["dask-cold", "dask-warm", "local"]
            for kind in order:
                out = tmp / f"{kind}-{r}"
                rec = {"kind": kind, "round": r, "load_before": _common.load()}
                if kind == "local":
                    rec.update(run_child(sweep_path, out, "local", "", args.chunk_size))
                else:
                    if kind == "dask-cold":
                        client.restart()
                    workers_before = client.run(process_cpu)
                    here_before = process_cpu()
                    with get_task_stream(client=client) as ts, RssSampler() as rss:
                        rec.update(run_child(sweep_path, out, "dask", address, args.chunk_size))
                    rec["scheduler_cpu_seconds"] = process_cpu() - here_before
                    workers_after = client.run(process_cpu)
                    rec["dask_workers_cpu_seconds"] = sum(
                        workers_after[w] - workers_before[w] for w in workers_after
                    )
                    rec["tasks"], rec["task_compute_seconds"], rec["task_transfer_seconds"] = (
                        task_compute(ts.data)
                    )
                    rec["scheduler_rss"] = rss.figures()
                    rec["worker_rss_mib"] = sorted(
                        round(v / (1 << 20), 1) for v in client.run(worker_rss).values()
                    )
                rec["load_after"] = _common.load()
                rec["runs_per_second"] = args.runs / rec["wall_seconds"]
                rec["store"] = out
                sweeps.append(rec)
                print(f"round {r} {kind}: {rec['wall_seconds']:.1f} s, "
                      f"{rec['runs_per_second']:.0f} runs/s", file=sys.stderr)  # fmt: skip
    finally:
        client.close()
        cluster.close()

    # the chunks (= tasks) are the same for every backend; the runs' own compute time is
    # the CPU time of the local sweeps' forked workers (they do nothing else), median
    n_tasks = max(s["tasks"] for s in sweeps if "tasks" in s)
    compute = _median([s["local_workers_cpu_seconds"] for s in sweeps if s["kind"] == "local"])
    for s in sweeps:
        if s["kind"] == "local":
            s["cpu_seconds"] = s["child_cpu_seconds"] + s["local_workers_cpu_seconds"]
        else:
            s["cpu_seconds"] = (
                s["child_cpu_seconds"] + s["dask_workers_cpu_seconds"] + s["scheduler_cpu_seconds"]
            )
        s["overhead_per_task_cpu_seconds"] = (s["cpu_seconds"] - compute) / n_tasks
        s["overhead_per_task_wall_seconds"] = (WORKERS * s["wall_seconds"] - compute) / n_tasks
    ratios = {k: [] for k in ("dask-cold", "dask-warm")}
    for r in range(args.rounds):
        local = [s for s in sweeps if s["round"] == r and s["kind"] == "local"][0]
        for s in sweeps:
            if s["round"] == r and s["kind"] in ratios:
                ratios[s["kind"]].append(s["wall_seconds"] / local["wall_seconds"])

    reference = read_rho(sweeps[0]["store"])
    if len(reference) != args.runs:
        raise AssertionError(f"{len(reference)} rows stored of {args.runs} runs")
    for s in sweeps[1:]:
        if read_rho(s["store"]) != reference:
            raise AssertionError(f"{s['kind']} round {s['round']}: rows differ from the first")
    for s in sweeps:
        del s["store"]

    def median(kind, field):
        return _median([s[field] for s in sweeps if s["kind"] == kind])

    fields = ("wall_seconds", "runs_per_second", "cpu_seconds", "overhead_per_task_cpu_seconds",
              "overhead_per_task_wall_seconds")  # fmt: skip
    summary = {k: {f: median(k, f) for f in fields} for k in ("local", "dask-cold", "dask-warm")}
    for k in ("dask-cold", "dask-warm"):
        summary[k]["wall_over_local_paired"] = _median(ratios[k])
        summary[k]["wall_over_local_by_round"] = ratios[k]
        summary[k]["cpu_over_local"] = summary[k]["cpu_seconds"] / summary["local"]["cpu_seconds"]
        summary[k]["scheduler_rss_peak_mib"] = max(
            s["scheduler_rss"]["peak_mib"] for s in sweeps if s["kind"] == k
        )
        summary[k]["scheduler_rss_growth_mib"] = max(
            s["scheduler_rss"]["growth_mib"] for s in sweeps if s["kind"] == k
        )
    return {
        "runs": args.runs,
        "steps": args.steps,
        "controller": args.controller,
        "workers": WORKERS,
        "threads_per_worker": 1,
        "chunk_size": args.chunk_size,
        "worker_config": QUIET_WORKERS if args.worker_config == "quiet" else "dask's defaults",
        "tasks": n_tasks,
        "runs_per_task": args.runs / n_tasks,
        "compute_cpu_seconds": compute,
        "compute_cpu_per_run_ms": compute / args.runs * 1e3,
        "scheduler": "in this process with the nannies (LocalCluster, processes=True; the "
        "workers are 2 processes, the sweep's client a child): RSS of this process",
        "identical_rows": True,
        "summary": summary,
        "sweeps": sweeps,
    }


def _median(values) -> float:
    v = sorted(values)
    return v[len(v) // 2] if len(v) % 2 else (v[len(v) // 2 - 1] + v[len(v) // 2]) / 2


def main() -> None:
    if len(sys.argv) > 1 and sys.argv[1] == "--child":
        sweep_path, out, backend, scheduler, chunk = sys.argv[2:7]
        child(sweep_path, out, backend, scheduler, int(chunk))
        return
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=20_000)
    ap.add_argument("--steps", type=int, default=100)
    ap.add_argument("--controller", default="kmeans")
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--chunk-size", type=int, default=None)
    ap.add_argument("--name", default="cluster")
    ap.add_argument("--worker-config", choices=("default", "quiet"), default="quiet",
                    help="Dask's defaults for the workers, or QUIET_WORKERS (no profiler, "
                    "slower housekeeping)")  # fmt: skip
    args = ap.parse_args()
    started, load_before = time.time(), _common.load()
    data = bench(args)
    _common.write(args.name, data, started, load_before)
    print(json.dumps(data["summary"], indent=1))


if __name__ == "__main__":
    main()
