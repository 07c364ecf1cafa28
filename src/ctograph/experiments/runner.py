"""Running a sweep: the runs a store lacks, in chunks, stored part by part.

The runs a store does not hold yet are packed into chunks (a few dozen runs
each, never splitting the controllers of one cell and seed, who share one
world) and each chunk is one task (:func:`run_chunk`), run in this process
(``jobs=1``), in local worker processes, or on a Dask cluster
(:mod:`ctograph.experiments.execute`). Each finished chunk is stored as one
atomic Parquet part (:mod:`ctograph.experiments.store`) by this process, so
workers need no shared file system. A run depends only on ``(scenario,
controller, seed)``, so the stored numbers are the same whatever the backend,
the number of workers or the chunking.

Before local workers are forked, this process loads the compiled kernels of
every controller of the sweep (compiling them on a cold cache), so that the
workers share those pages instead of each loading a copy.

Runs that other stores hold under the same key (``reuse``) are copied
instead of run (:mod:`ctograph.experiments.reuse`). A worker that dies
stops the sweep with :class:`~ctograph.experiments.execute.WorkerError`,
saying which runs it was running; the parts stored before stay.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from ctograph.constraints import ConfigError
from ctograph.experiments.batch import Progress, check_chunk_size, pack, planning, store_results
from ctograph.experiments.counts import pack_counts
from ctograph.experiments.execute import (
    BACKENDS,
    WorkerError,
    check_workers,
    connect,
    execute,
    limit_threads,
    load_here,
    local_pool,
    resolve_jobs,
    worker_count,
)
from ctograph.experiments.reuse import find_stores, reuse_runs
from ctograph.experiments.schema import RESULT_COLUMNS
from ctograph.experiments.store import Store
from ctograph.experiments.sweep import Sweep, Task

__all__ = [
    "MAX_CHUNK",
    "SweepRun",
    "controllers_missing",
    "run_chunk",
    "run_sweep",
    "warm_runs",
    "world_groups",
]

#: Most runs per chunk (and per stored part).
MAX_CHUNK = 256


@dataclass(frozen=True)
class SweepRun:
    """What :func:`run_sweep` did.

    Attributes
    ----------
    sweep : Sweep
    root : Path
        The store directory.
    n_runs : int
        Runs in the sweep.
    n_skipped : int
        Runs already stored when it started (not run again).
    n_done : int
        Runs done and stored now (run or reused).
    n_reused : int
        Of those, runs copied from other stores (``reuse``).
    wall_seconds : float
        Wall time from opening the store to the last part written, seconds.
    workers : int
        Worker processes (local) or worker threads (Dask) used.
    backend : str
    """

    sweep: Sweep
    root: Path
    n_runs: int
    n_skipped: int
    n_done: int
    wall_seconds: float
    workers: int
    backend: str
    n_reused: int = 0

    def describe(self) -> str:
        ran = self.n_done - self.n_reused
        rate = ran / self.wall_seconds if self.wall_seconds > 0 else 0.0
        where = f"{self.workers} worker{'s' if self.workers != 1 else ''} ({self.backend})"
        reused = f", {self.n_reused} reused from other stores" if self.n_reused else ""
        return (
            f"{self.sweep.name}: {self.n_runs} runs ({self.n_skipped} already stored{reused}, "
            f"{ran} run now) in {self.wall_seconds:.1f} s on {where}, "
            f"{rate:.0f} runs/s -> {self.root}"
        )


# ------------------------------------------------------------------ the task
#: Controllers (name, parameters) whose kernels this process has loaded.
_LOADED: set[tuple[str, str]] = set()


def warm_runs(tasks: list[Task]) -> None:
    """Load the compiled kernels of the controllers of ``tasks`` into this process, once each.

    So that no run's wall time includes loading (or compiling) them; and,
    before workers are forked, so that they inherit them instead of loading
    them each.
    """
    from ctograph.simulation import simulate

    for task in tasks:
        which = (task.spec.name, task.spec.params_json())
        if which not in _LOADED:
            simulate(task.scenario.replace(n_steps=1), task.spec, task.seed)
            _LOADED.add(which)


def run_chunk(tasks: list[Task]) -> dict[str, list]:
    """Run a chunk of runs; the task.

    Parameters
    ----------
    tasks : list of Task
        Consecutive tasks with the same (cell, seed) share one world.

    Returns
    -------
    dict of lists
        ``run_key`` and the store's result columns, in task order.
    """
    limit_threads()
    from ctograph.simulation import simulate
    from ctograph.world import World

    warm_runs(tasks)
    out: dict[str, list] = {"run_key": [], **{name: [] for name in RESULT_COLUMNS}}
    world, world_id = None, None
    for task in tasks:
        if world_id != (task.cell, task.seed):
            world, world_id = World.build(task.scenario, task.seed), (task.cell, task.seed)
        r = simulate(task.scenario, task.spec, task.seed, world=world)
        out["run_key"].append(task.key)
        out["rho"].append(float(r.rho))
        out["anot"].append(float(r.anot))
        out["wall_seconds"].append(float(r.wall_seconds))
        out["n_plans"].append(int(r.n_plans))
        out["version"].append(r.version)
        out["counts"].append(pack_counts(r.counts) if task.keep_counts else None)
    return out


def controllers_missing(names: list[str]) -> str | None:
    """On a worker: None if every controller of ``names`` resolves there, else why not."""
    from ctograph.controllers.base import resolve

    for name in names:
        try:
            resolve(name)
        except Exception as exc:  # ConfigError, or anything the module raises on import
            return f"controller {name!r}: {' '.join(str(exc).split())}"
    return None


def world_groups(tasks: list[Task]) -> list[list[Task]]:
    """The tasks by world (cell, seed), seed by seed, so that every chunk mixes cells."""
    ordered = sorted(tasks, key=lambda t: (t.seed, t.cell, t.controller))
    groups: list[list[Task]] = []
    for t in ordered:
        if groups and (groups[-1][0].cell, groups[-1][0].seed) == (t.cell, t.seed):
            groups[-1].append(t)
        else:
            groups.append([t])
    return groups


# ------------------------------------------------------------------- a sweep
def _check_backend(backend: str, scheduler: str | None, jobs: int) -> int | None:
    """Local workers (None for Dask); ConfigError for a bad combination."""
    if backend not in BACKENDS:
        raise ConfigError(f"backend={backend!r}: must be one of {', '.join(BACKENDS)}")
    if backend == "dask":
        if not scheduler:
            raise ConfigError("backend='dask': needs --scheduler ADDRESS (tcp://host:8786)")
        return None
    if scheduler:
        raise ConfigError("scheduler: only with --backend dask")
    return resolve_jobs(jobs)


def run_sweep(
    sweep: Sweep,
    out,
    *,
    jobs: int = -1,
    backend: str = "local",
    scheduler: str | None = None,
    fresh: bool = False,
    quiet: bool = True,
    chunk_size: int | None = None,
    on_part: Callable[[int], None] | None = None,
    compiling: Callable | None = None,
    reuse=(),
    oversubscribe: bool = False,
) -> SweepRun:
    """Run every run of ``sweep`` that ``out`` does not hold yet, storing them in ``out``.

    Parameters
    ----------
    sweep : Sweep
    out : path
        Store directory (created). Runs already stored there are skipped.
    jobs : int, default -1
        Local worker processes; -1 for all cores, 1 to run in this process.
        Capped at the cores (unless ``oversubscribe``) and at the chunks, with
        an :class:`~ctograph.experiments.execute.ExecutionNote` warning when it
        is above the cores. Ignored with ``backend="dask"`` (the cluster's
        workers are used).
    backend : {"local", "loky", "dask"}, default "local"
        ``"local"``: on Linux ``jobs`` workers forked from this process
        (elsewhere as ``"loky"``); ``"loky"``: ``jobs`` fresh loky worker
        processes; ``"dask"``: the workers of a Dask cluster.
    scheduler : str, optional
        Address of the Dask scheduler (``tcp://host:8786``); required for Dask.
    fresh : bool, default False
        Delete the store's previous runs, bounds and report first.
    quiet : bool, default True
        No progress bar (the command line shows one unless ``--quiet``).
    chunk_size : int, optional
        Runs per task and per stored part; by default about
        ``runs / max(16, 8 x workers)``, at most 256.
    on_part : callable, optional
        Called with the number of runs of each part once it is stored.
    compiling : callable, optional
        Returns a context manager entered while this process loads the
        kernels, compiling them on a cold cache (the command line's notice).
    reuse : sequence of paths, optional
        Stores (or folders of stores, one level down) whose rows of identical
        run keys are copied instead of run; they are only read.
    oversubscribe : bool, default False
        Allow more local workers than cores.

    Returns
    -------
    SweepRun

    Raises
    ------
    ConfigError
        Bad options, a store of another sweep, a directory that is not a
        store but holds what a store writes, or an unreachable scheduler;
        nothing is written then.
    WorkerError
        A worker process died; the parts stored before stay.
    """
    start = time.perf_counter()
    workers = _check_backend(backend, scheduler, jobs)
    check_chunk_size(chunk_size)
    store = Store.open(out, sweep, fresh=fresh)
    sources = find_stores(reuse, exclude=out) if reuse else []
    client = connect(scheduler) if workers is None else None
    try:
        if client is not None:
            workers = max(1, sum(client.nthreads().values()))
            check_workers(client, controllers_missing, [c.algorithm for c in sweep.controllers])
        with store:
            with planning(sweep.name, sweep.n_runs, "runs", quiet):
                store.prepare()  # the lock first; then everything else
                todo = store.missing()
                n_skipped = sweep.n_runs - len(todo)
                n_reused = 0
                if sources and todo:
                    left = reuse_runs(store, todo, sources)
                    n_reused, todo = len(todo) - len(left), left
                chunks = pack(world_groups(todo), workers or 1, chunk_size, MAX_CHUNK)
            if client is None:
                workers = worker_count(workers, len(chunks), oversubscribe)
                if todo and (workers == 1 or (backend == "local" and local_pool() == "fork")):
                    load_here(lambda: warm_runs(todo), compiling)
            # Local workers start here: after the store has its lock (which they do not
            # keep) and the kernels are loaded, before the progress bar starts its thread.
            pool = "loky" if backend == "loky" else None
            results = execute(chunks, run_chunk, workers, pool=pool, client=client)
            progress = Progress(sweep.name, "runs", sweep.n_runs, sweep.n_runs - len(todo), quiet)
            try:
                store_results(results, store.write_part, progress, on_part)
            except WorkerError as exc:
                raise WorkerError(_lost_chunk(exc, chunks), exc.chunk) from None
    finally:
        if client is not None:
            client.close()
    return SweepRun(
        sweep=sweep,
        root=Path(out),
        n_runs=sweep.n_runs,
        n_skipped=n_skipped,
        n_done=len(todo) + n_reused,
        wall_seconds=time.perf_counter() - start,
        workers=workers,
        backend=backend,
        n_reused=n_reused,
    )


def _lost_chunk(exc: WorkerError, chunks: list[list[Task]]) -> str:
    """The worker's death, which runs it was running, and that the rest is kept."""
    text = str(exc)
    if exc.chunk is not None and exc.chunk < len(chunks):
        chunk = chunks[exc.chunk]
        cells = sorted({t.cell for t in chunk})
        seeds = sorted({t.seed for t in chunk})
        text += f" ({len(chunk)} runs: cells {_span(cells)}, seeds {_span(seeds)})"
    return text + "; the runs stored before are kept, the same command resumes"


def _span(values: list[int]) -> str:
    return str(values[0]) if len(values) == 1 else f"{values[0]}..{values[-1]}"
