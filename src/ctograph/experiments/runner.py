"""Running a sweep: chunks of runs as independent tasks, in local processes or on Dask.

The runs a store does not hold yet are packed into chunks (a few dozen runs
each, never splitting the controllers of one cell and seed, who share one
world), and each chunk is one task: run in this process (``jobs=1``), in
local processes (``jobs > 1``), or on a Dask cluster (joblib's Dask backend).
Each finished chunk is stored as one atomic Parquet part
(:mod:`ctograph.experiments.store`) by this process, so workers need no shared
file system. A run depends only on ``(scenario, seed)``, so the stored numbers
are the same whatever the backend, the number of workers or the chunking.

Local processes (``backend="local"``), on Linux: this process loads the
compiled kernels, forks ``jobs - 1`` workers, which inherit them (their pages
are shared, not copied), and runs chunks itself between storing the parts the
workers send back, so ``jobs`` processes simulate and no process sits idle
holding a copy of the kernels. Elsewhere, or with ``backend="loky"``: ``jobs``
fresh loky worker processes (joblib), each importing ctograph and loading the
kernels itself, this process only storing. Either way one thread per process.
"""

from __future__ import annotations

import contextlib
import math
import os
import pickle
import signal
import sys
import threading
import time
from collections import deque
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

from ctograph.constraints import ConfigError
from ctograph.experiments.store import RESULT_COLUMNS, Store
from ctograph.experiments.sweep import Sweep, Task

__all__ = [
    "BACKENDS",
    "SweepRun",
    "local_pool",
    "make_chunks",
    "resolve_jobs",
    "run_chunk",
    "run_sweep",
    "warm_runs",
]

BACKENDS = ("local", "loky", "dask")
#: Chunks per worker the runs are split into (load balance vs per-task overhead).
CHUNKS_PER_WORKER = 8
MAX_CHUNK = 256
#: How long to try reaching a Dask scheduler.
CONNECT_TIMEOUT = "10s"
#: Chunks sent ahead to each forked worker: one running, one waiting, so that a worker
#: never waits for this process to finish the chunk it runs itself.
FORK_DEPTH = 2
_THREAD_VARS = (
    "NUMBA_NUM_THREADS",
    "OMP_NUM_THREADS",
    "OPENBLAS_NUM_THREADS",
    "MKL_NUM_THREADS",
    "BLIS_NUM_THREADS",
    "VECLIB_MAXIMUM_THREADS",
    "NUMEXPR_NUM_THREADS",
)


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
        Runs done and stored now.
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

    def describe(self) -> str:
        rate = self.n_done / self.wall_seconds if self.wall_seconds > 0 else 0.0
        where = f"{self.workers} worker{'s' if self.workers != 1 else ''} ({self.backend})"
        return (
            f"{self.sweep.name}: {self.n_runs} runs ({self.n_skipped} already stored, "
            f"{self.n_done} run now) in {self.wall_seconds:.1f} s on {where}, "
            f"{rate:.0f} runs/s -> {self.root}"
        )


# ------------------------------------------------------------------ workers
_WARM = False


def _limit_threads() -> None:
    for var in _THREAD_VARS:
        os.environ.setdefault(var, "1")


def warm_runs(items: list[tuple[str, object, object, int, int]]) -> None:
    """Load the compiled loop of a chunk's runs into this process, once per process.

    So that no run's wall time includes it; and, before the workers are forked,
    so that they inherit it instead of loading it each.
    """
    global _WARM
    if not _WARM and items:
        from ctograph.simulation import simulate

        key, scenario, spec, seed, cell = items[0]
        simulate(scenario.replace(n_steps=1), spec, seed)
        _WARM = True


def run_chunk(items: list[tuple[str, object, object, int, int]]) -> dict[str, list]:
    """Run a chunk of runs; the task.

    Parameters
    ----------
    items : list of (run_key, Scenario, ControllerSpec, seed, cell)
        Consecutive items with the same (cell, seed) share one world.

    Returns
    -------
    dict of lists
        ``run_key`` and the store's result columns, in item order.
    """
    _limit_threads()
    from ctograph.simulation import simulate
    from ctograph.world import World

    warm_runs(items)
    out: dict[str, list] = {"run_key": [], **{name: [] for name in RESULT_COLUMNS}}
    world, world_id = None, None
    for key, scenario, spec, seed, cell in items:
        if world_id != (cell, seed):
            world, world_id = World.build(scenario, seed), (cell, seed)
        r = simulate(scenario, spec, seed, world=world)
        out["run_key"].append(key)
        out["rho"].append(float(r.rho))
        out["anot"].append(float(r.anot))
        out["wall_seconds"].append(float(r.wall_seconds))
        out["n_plans"].append(int(r.n_plans))
        out["version"].append(r.version)
    return out


def make_chunks(
    tasks: list[Task], workers: int, chunk_size: int | None = None
) -> list[list[tuple[str, object, int, int]]]:
    """Pack tasks into chunks of about ``chunk_size`` runs (auto by default).

    Tasks are taken seed by seed (so every chunk mixes cells and costs about
    the same), and the controllers of one (cell, seed) stay in one chunk.
    """
    ordered = sorted(tasks, key=lambda t: (t.seed, t.cell, t.controller))
    groups: list[list[Task]] = []
    for t in ordered:
        if groups and (groups[-1][0].cell, groups[-1][0].seed) == (t.cell, t.seed):
            groups[-1].append(t)
        else:
            groups.append([t])
    if chunk_size is None:
        n_chunks = max(16, CHUNKS_PER_WORKER * workers)
        chunk_size = min(MAX_CHUNK, max(1, math.ceil(len(ordered) / n_chunks)))
    chunks: list[list[tuple[str, object, int, int]]] = []
    current: list[tuple[str, object, int, int]] = []
    for group in groups:
        current.extend((t.key, t.scenario, t.spec, t.seed, t.cell) for t in group)
        if len(current) >= chunk_size:
            chunks.append(current)
            current = []
    if current:
        chunks.append(current)
    return chunks


def resolve_jobs(jobs: int) -> int:
    """Number of local worker processes: ``jobs`` >= 1, or -1 for all cores (-2 all but one...)."""
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs == 0:
        raise ConfigError(f"jobs={jobs!r}: must be an integer >= 1, or -1 for all cores")
    if jobs > 0:
        return jobs
    n = _cpu_count() + 1 + jobs
    if n < 1:
        raise ConfigError(f"jobs={jobs}: leaves no core (this machine has {_cpu_count()})")
    return n


def _cpu_count() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def _connect(scheduler: str):
    try:
        from distributed import Client
    except ImportError:
        raise ConfigError(
            "backend='dask': needs dask.distributed (pip install 'ctograph[dask]')"
        ) from None
    try:
        return Client(scheduler, timeout=CONNECT_TIMEOUT, set_as_default=False)
    except Exception as exc:  # OSError, TimeoutError, ValueError, ...
        reason = " ".join(str(exc).split()) or type(exc).__name__
        raise ConfigError(f"scheduler={scheduler!r}: cannot connect ({reason})") from None


# ------------------------------------------------------------------ execute
def local_pool() -> str:
    """The default local pool: ``"fork"`` on Linux, else ``"loky"``.

    Fork only on Linux: macOS forbids forking a process that has loaded some
    system frameworks, and Windows has no fork.
    """
    return "fork" if sys.platform.startswith("linux") and hasattr(os, "fork") else "loky"


def _execute_local(
    chunks,
    workers: int,
    task: Callable | None = None,
    warm: Callable | None = None,
    pool: str | None = None,
) -> Iterator[dict[str, list]]:
    """Run ``task`` (default :func:`run_chunk`) on each chunk; the results in any order.

    With ``workers == 1``, in this process. Else ``pool`` (default
    :func:`local_pool`): ``"fork"``, this process and ``workers - 1`` processes
    forked now, once ``warm`` (default :func:`warm_runs`) has loaded the kernels
    here; or ``"loky"``, ``workers`` loky processes. Close the iterator
    (``contextlib.closing``) to stop the workers early.
    """
    task = run_chunk if task is None else task
    warm = warm_runs if task is run_chunk and warm is None else warm
    if workers == 1 or len(chunks) <= 1:
        return _in_process(chunks, task)
    pool = local_pool() if pool is None else pool
    if pool not in ("fork", "loky"):
        raise ConfigError(f"pool={pool!r}: must be fork or loky")
    # Forking a process that runs other threads can deadlock the child on a lock one of
    # them held at the fork (logging's, an import lock). Our own threads (the progress
    # bar) start after the fork; a caller's Python threads (a Dask client, a GUI) make
    # us use loky instead. Native threads (OpenBLAS's, Arrow's pools) are fork-safe:
    # their libraries reset them at fork, and the workers call neither.
    if pool == "fork" and threading.active_count() == 1:
        return _Forked(chunks, workers, task, warm)
    return _loky(chunks, workers, task)


def _in_process(chunks, task: Callable) -> Iterator[dict[str, list]]:
    _limit_threads()
    for chunk in chunks:
        yield task(chunk)


def _loky(chunks, workers: int, task: Callable) -> Iterator[dict[str, list]]:
    from joblib import Parallel, delayed, parallel_config

    with parallel_config(backend="loky", inner_max_num_threads=1):
        parallel = Parallel(
            n_jobs=workers, return_as="generator_unordered", batch_size=1, pre_dispatch="all"
        )
        gen = parallel(delayed(task)(c) for c in chunks)
        try:
            yield from gen
        finally:
            gen.close()


class WorkerError(RuntimeError):
    """A forked worker process died (killed, out of memory, crashed) before sending back."""


class _Forked:
    """This process and ``workers - 1`` forked workers run ``task`` on the chunks.

    The workers are forked here, once the kernels are loaded in this process
    (``warm``), so that they share those pages with it instead of each loading
    a copy of its own; and before the caller starts a progress bar (a thread)
    or stores a part. Each worker gets chunks over its own pipe,
    :data:`FORK_DEPTH` ahead; this process runs the others one at a time, and
    between two of them hands over what the workers sent back (the caller
    stores it while this iterator waits).
    """

    def __init__(self, chunks, workers: int, task: Callable, warm: Callable | None):
        _limit_threads()
        if warm is not None:
            warm(chunks[0])
        self.procs = _fork_workers(workers - 1, task)
        self._gen = self._run(deque(chunks), task)

    def __iter__(self) -> Iterator[dict[str, list]]:
        return self._gen

    def close(self) -> None:
        self._gen.close()
        _stop_workers(self.procs, kill=True)

    def _run(self, pending: deque, task: Callable) -> Iterator[dict[str, list]]:
        from multiprocessing.connection import wait

        busy = {conn: 0 for _, conn in self.procs}
        pids = {conn: pid for pid, conn in self.procs}
        finished = False
        try:
            while pending or any(busy.values()):
                for conn in busy:
                    while busy[conn] < FORK_DEPTH and pending:
                        data = pickle.dumps(pending.popleft(), pickle.HIGHEST_PROTOCOL)
                        try:
                            conn.send_bytes(data)
                        except OSError:  # BrokenPipeError: the worker died
                            raise WorkerError(_death(pids[conn])) from None
                        busy[conn] += 1
                done = []
                for conn in wait([c for c, n in busy.items() if n], 0 if pending else None):
                    try:
                        status, value = pickle.loads(conn.recv_bytes())
                    except (EOFError, OSError):
                        raise WorkerError(_death(pids[conn])) from None
                    busy[conn] -= 1
                    if status == "error":
                        raise value
                    done.append(value)
                if not done and pending:
                    done = [task(pending.popleft())]
                yield from done
            finished = True
        finally:
            _stop_workers(self.procs, kill=not finished)


def _fork_workers(n: int, task: Callable) -> list[tuple[int, object]]:
    """Fork ``n`` workers; (pid, this process's end of its pipe) each."""
    from multiprocessing import Pipe

    from ctograph.experiments.store import PARENT_ONLY_FDS

    procs: list[tuple[int, object]] = []
    parent_pid = os.getpid()
    try:
        for _ in range(n):
            here, there = Pipe(duplex=True)
            pid = os.fork()
            if pid == 0:  # the worker
                code = 1
                try:
                    here.close()
                    for _, conn in procs:  # the other workers' pipes: EOF when this process dies
                        conn.close()
                    for fd in PARENT_ONLY_FDS:  # the store's lock stays this process's
                        with contextlib.suppress(OSError):
                            os.close(fd)
                    _worker(there, task, parent_pid)
                    code = 0
                finally:
                    os._exit(code)  # no atexit handlers, no flushing this process's buffers
            there.close()
            procs.append((pid, here))
    except BaseException:
        _stop_workers(procs, kill=True)
        raise
    return procs


def _worker(conn, task: Callable, parent_pid: int) -> None:
    """A forked worker's loop: receive a chunk, send back ("ok", result) or ("error", exc)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C: the main process stops us
    _die_with(parent_pid)
    while True:
        try:
            data = conn.recv_bytes()
        except (EOFError, OSError):  # the main process is gone
            return
        if not data:
            return
        try:
            out = pickle.dumps(("ok", task(pickle.loads(data))), pickle.HIGHEST_PROTOCOL)
        except Exception as exc:  # sent back and raised there, with where it happened
            out = _pickled_error(exc)
        try:
            conn.send_bytes(out)
        except OSError:
            return


def _pickled_error(exc: Exception) -> bytes:
    import traceback

    where = "".join(traceback.format_exception(exc)).rstrip()
    with contextlib.suppress(Exception):
        exc.add_note(f"(in worker process {os.getpid()})\n{where}")
        out = pickle.dumps(("error", exc), pickle.HIGHEST_PROTOCOL)
        pickle.loads(out)  # an exception that does not pickle back is sent as its text
        return out
    return pickle.dumps(("error", RuntimeError(f"in worker process {os.getpid()}:\n{where}")))


def _die_with(parent_pid: int) -> None:
    """Have the kernel kill this process when the main process dies (SIGKILL included)."""
    with contextlib.suppress(Exception):
        import ctypes

        PR_SET_PDEATHSIG = 1
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGKILL)
    if os.getppid() != parent_pid:  # died before prctl
        os._exit(1)


def _death(pid: int) -> str:
    try:
        _, status = os.waitpid(pid, 0)
    except ChildProcessError:
        return f"worker process {pid} died"
    if os.WIFSIGNALED(status):
        sig = os.WTERMSIG(status)
        return f"worker process {pid} was killed by {signal.Signals(sig).name}"
    return f"worker process {pid} exited with status {os.waitstatus_to_exitcode(status)}"


def _stop_workers(procs: list, kill: bool) -> None:
    """Stop and reap the workers: ask idle ones to exit; ``kill``: SIGKILL them (busy ones)."""
    while procs:
        pid, conn = procs.pop()
        if kill:
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)
        else:
            with contextlib.suppress(OSError):
                conn.send_bytes(b"")
        conn.close()
        with contextlib.suppress(ChildProcessError):
            os.waitpid(pid, 0)


def _execute_dask(chunks, client) -> Iterator[dict[str, list]]:
    from joblib import Parallel, delayed, parallel_config

    with parallel_config(backend="dask", client=client):
        parallel = Parallel(n_jobs=-1, return_as="generator_unordered", batch_size=1)
        gen = parallel(delayed(run_chunk)(c) for c in chunks)
        try:
            yield from gen
        finally:
            gen.close()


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
) -> SweepRun:
    """Run every run of ``sweep`` that ``out`` does not hold yet, storing them in ``out``.

    Parameters
    ----------
    sweep : Sweep
    out : path
        Store directory (created). Runs already stored there are skipped.
    jobs : int, default -1
        Local worker processes; -1 for all cores, 1 to run in this process.
        Ignored with ``backend="dask"`` (the cluster's workers are used).
    backend : {"local", "loky", "dask"}, default "local"
        ``"local"``: on Linux this process and ``jobs - 1`` forked workers
        (elsewhere as ``"loky"``); ``"loky"``: ``jobs`` fresh loky worker
        processes; ``"dask"``: the workers of a Dask cluster.
    scheduler : str, optional
        Address of the Dask scheduler (``tcp://host:8786``); required for Dask.
    fresh : bool, default False
        Delete the store's previous runs and report first.
    quiet : bool, default True
        No progress bar (the command line shows one unless ``--quiet``).
    chunk_size : int, optional
        Runs per task and per stored part; by default about
        ``runs / max(16, 8 x workers)``, at most 256.
    on_part : callable, optional
        Called with the number of runs of each part once it is stored.

    Returns
    -------
    SweepRun

    Raises
    ------
    ConfigError
        Bad options, a store of another sweep, or an unreachable scheduler;
        nothing is written then.
    """
    start = time.perf_counter()
    if backend not in BACKENDS:
        raise ConfigError(f"backend={backend!r}: must be one of {', '.join(BACKENDS)}")
    if chunk_size is not None and (
        isinstance(chunk_size, bool) or not isinstance(chunk_size, int) or chunk_size < 1
    ):
        raise ConfigError(f"chunk_size={chunk_size!r}: must be an integer >= 1")
    client = None
    if backend == "dask":
        if not scheduler:
            raise ConfigError("backend='dask': needs --scheduler ADDRESS (tcp://host:8786)")
    else:
        if scheduler:
            raise ConfigError("scheduler: only with --backend dask")
        workers = resolve_jobs(jobs)
    store = Store.open(out, sweep, fresh=fresh)
    todo = store.missing() if not fresh else list(sweep.tasks)
    n_skipped = sweep.n_runs - len(todo)
    if backend == "dask":
        client = _connect(scheduler)
        workers = max(1, sum(client.nthreads().values()))
    try:
        store.prepare()
        chunks = make_chunks(todo, workers, chunk_size)
        if client is None:
            workers = min(workers, max(1, len(chunks)))
        # Local workers start here (forked ones: after the store has its lock, which they
        # do not keep, and before the progress bar starts its thread).
        results = (
            _execute_dask(chunks, client)
            if client
            else _execute_local(chunks, workers, pool="loky" if backend == "loky" else None)
        )
        with contextlib.closing(results), _progress(sweep, n_skipped, quiet) as advance:
            for res in results:
                store.write_part(res)
                n = len(res["run_key"])
                advance(n)
                if on_part is not None:
                    on_part(n)
    finally:
        store.close()
        if client is not None:
            client.close()
    return SweepRun(
        sweep=sweep,
        root=Path(out),
        n_runs=sweep.n_runs,
        n_skipped=n_skipped,
        n_done=len(todo),
        wall_seconds=time.perf_counter() - start,
        workers=workers,
        backend=backend,
    )


# ----------------------------------------------------------------- progress
class _progress:
    """A rich progress bar on stderr: runs done, runs per second, time left."""

    def __init__(self, sweep: Sweep, n_skipped: int, quiet: bool):
        self.total = sweep.n_runs
        self.skipped = n_skipped
        self.quiet = quiet
        self.name = sweep.name

    def __enter__(self) -> Callable[[int], None]:
        if self.quiet or self.skipped == self.total:
            return lambda n: None
        from rich.console import Console
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn

        self.t0 = time.perf_counter()
        self.done = 0
        self.bar = Progress(
            TextColumn("[bold]{task.description}"),
            BarColumn(),
            MofNCompleteColumn(),
            TextColumn("runs  {task.fields[rate]}  {task.fields[left]}"),
            console=Console(stderr=True),
            transient=False,
        )
        self.bar.start()
        self.task = self.bar.add_task(
            self.name, total=self.total, completed=self.skipped, rate="", left="starting"
        )
        return self.advance

    def advance(self, n: int) -> None:
        self.done += n
        elapsed = time.perf_counter() - self.t0
        rate = self.done / elapsed if elapsed > 0 else 0.0
        left = (self.total - self.skipped - self.done) / rate if rate > 0 else math.inf
        self.bar.update(
            self.task, advance=n, rate=f"{rate:,.0f} runs/s", left=f"{_duration(left)} left"
        )

    def __exit__(self, *exc) -> None:
        if hasattr(self, "bar"):
            self.bar.stop()


def _duration(seconds: float) -> str:
    if not math.isfinite(seconds):
        return "?"
    seconds = int(round(seconds))
    if seconds < 60:
        return f"{seconds} s"
    m, s = divmod(seconds, 60)
    if m < 60:
        return f"{m}:{s:02d}"
    h, m = divmod(m, 60)
    return f"{h}:{m:02d}:{s:02d}"
