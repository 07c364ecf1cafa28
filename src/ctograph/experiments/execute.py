"""Where chunks of work run: this process, local worker processes, or a Dask cluster.

:func:`execute` runs a task (a picklable function of one chunk) on every
chunk and yields the results as they come, in any order. The task runs

- in this process with one worker;
- with ``pool="fork"`` (the default on Linux), in ``workers`` processes of a
  :class:`concurrent.futures.ProcessPoolExecutor` forked from this one, so
  that they share the compiled kernels this process has loaded (load them
  first) instead of each loading a copy;
- with ``pool="loky"`` (the default elsewhere), in ``workers`` fresh loky
  processes (joblib), each importing ctograph and loading the kernels itself;
- with a Dask ``client``, on the cluster's workers (joblib's Dask backend).

Every local worker runs one thread, ignores Ctrl-C (this process stops it)
and dies with this process, SIGKILL included. A task's exception is raised
here with the worker's traceback; a worker that dies raises
:class:`WorkerError`, which says which chunk it was running and how it died.
Close the iterator (``contextlib.closing``) to stop the workers early.

:func:`worker_count` caps the local workers at the cores and the chunks
(more processes than cores only share them) unless asked otherwise, and
says so; :func:`connect` reaches a Dask scheduler or refuses within
:data:`CONNECT_SECONDS`, also one that accepts the connection and never answers.
"""

from __future__ import annotations

import contextlib
import os
import re
import signal
import sys
import threading
import warnings
from collections.abc import Callable, Iterator, Sequence

from ctograph.constraints import ConfigError

__all__ = [
    "BACKENDS",
    "ExecutionNote",
    "WorkerError",
    "check_workers",
    "connect",
    "execute",
    "limit_threads",
    "load_here",
    "local_pool",
    "resolve_jobs",
    "worker_count",
]

BACKENDS = ("local", "loky", "dask")
#: How long to try reaching a Dask scheduler, seconds (connecting and its first answer).
CONNECT_SECONDS = 10.0
_THREAD_VARS = (
    "NUMBA_NUM_THREADS",
    "OMP_NUM_THREADS",
    "OPENBLAS_NUM_THREADS",
    "MKL_NUM_THREADS",
    "BLIS_NUM_THREADS",
    "VECLIB_MAXIMUM_THREADS",
    "NUMEXPR_NUM_THREADS",
)


class WorkerError(RuntimeError):
    """A worker process died (killed, out of memory, crashed) before sending its result back.

    Attributes
    ----------
    chunk : int or None
        Index of the chunk it was running, when known.
    """

    def __init__(self, message: str, chunk: int | None = None):
        super().__init__(message)
        self.chunk = chunk


class ExecutionNote(UserWarning):
    """How the work runs differs from what was asked (fewer workers than ``jobs``, say)."""


def worker_count(jobs: int, n_chunks: int, oversubscribe: bool = False) -> int:
    """Local workers for ``n_chunks`` chunks: ``jobs`` capped at the cores and the chunks.

    Parameters
    ----------
    jobs : int
        Requested processes (>= 1, from :func:`resolve_jobs`).
    n_chunks : int
    oversubscribe : bool, default False
        Allow more processes than cores (they then share the cores).

    A cap below ``jobs`` at the cores is said (an :class:`ExecutionNote` warning).
    """
    cores = _cpu_count()
    n = jobs
    if not oversubscribe and n > cores:
        warnings.warn(
            f"jobs={jobs}: {cores} worker processes, one per core of this machine "
            "(--oversubscribe for more)",
            ExecutionNote,
            stacklevel=2,
        )
        n = cores
    return max(1, min(n, n_chunks))


def limit_threads() -> None:
    """One thread per process for the numerical libraries (unless the environment says else).

    ``NUMBA_NUM_THREADS`` is left alone once numba's thread pool has started in
    this process (a vectorised environment, say): numba rereads it at every
    compilation and refuses a value other than the pool's size.
    """
    parallel = sys.modules.get("numba.np.ufunc.parallel")
    started = parallel is not None and getattr(parallel, "_is_initialized", False)
    for var in _THREAD_VARS:
        if not (started and var == "NUMBA_NUM_THREADS"):
            os.environ.setdefault(var, "1")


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


def local_pool() -> str:
    """The default local pool: ``"fork"`` on Linux, else ``"loky"``.

    Fork only on Linux: macOS forbids forking a process that has loaded some
    system frameworks, and Windows has no fork.
    """
    return "fork" if sys.platform.startswith("linux") and hasattr(os, "fork") else "loky"


def connect(scheduler: str):
    """A Dask client of the scheduler at ``scheduler``; ConfigError if it cannot be reached.

    The scheduler must answer within :data:`CONNECT_SECONDS` (a first request
    is sent and its answer awaited, so a server that takes the connection and
    says nothing is refused too).
    """
    try:
        from distributed import Client
    except ImportError:
        raise ConfigError(
            "backend='dask': needs dask.distributed (pip install 'ctograph[dask]')"
        ) from None
    where = f"scheduler={scheduler!r}"
    _probe(scheduler, where)

    class QuietClient(Client):
        def __del__(self):  # a client that failed to start has nothing to say at exit
            with contextlib.suppress(Exception):
                super().__del__()

    try:
        return QuietClient(scheduler, timeout=f"{CONNECT_SECONDS}s", set_as_default=False)
    except Exception as exc:  # OSError, TimeoutError, ValueError, ...
        reason = " ".join(str(exc).split()) or type(exc).__name__
        raise ConfigError(f"{where}: cannot connect ({reason})") from None


def check_workers(client, check: Callable, *args) -> None:
    """Run ``check(*args)`` on every worker of ``client``; ConfigError with the first complaint.

    ``check`` returns None when the worker can do the work, else one line
    saying why (a controller's module it cannot import, say).
    """
    try:
        answers = client.run(check, *args, on_error="return")
    except Exception as exc:
        reason = " ".join(str(exc).split()) or type(exc).__name__
        raise ConfigError(f"scheduler: its workers cannot be asked ({reason})") from None
    for worker, answer in sorted(answers.items()):
        if isinstance(answer, BaseException):
            answer = " ".join(str(answer).split()) or type(answer).__name__
        if answer is not None:
            raise ConfigError(f"scheduler: worker {worker}: {answer}")


def _probe(scheduler: str, where: str) -> None:
    """Ask the scheduler who it is; ConfigError unless it answers within CONNECT_SECONDS."""
    import asyncio

    from distributed.comm import connect as comm_connect

    connected = []

    async def identity():
        await _reach(scheduler)
        connected.append(True)
        comm = await comm_connect(scheduler, timeout=CONNECT_SECONDS)
        try:
            await comm.write({"op": "identity", "reply": True})
            return await comm.read()
        finally:
            comm.abort()

    try:
        answer = asyncio.run(asyncio.wait_for(identity(), CONNECT_SECONDS))
    except TimeoutError:
        if not connected:  # unreachable: no TCP connection at all within the time
            raise ConfigError(
                f"{where}: cannot connect (no connection within {CONNECT_SECONDS:g} s)"
            ) from None
        raise ConfigError(
            f"{where}: no answer within {CONNECT_SECONDS:g} s (is it a Dask scheduler?)"
        ) from None
    except Exception as exc:  # OSError, ValueError (a bad address), CommClosedError, ...
        reason = " ".join(str(exc).split()) or type(exc).__name__
        raise ConfigError(f"{where}: cannot connect ({reason})") from None
    if not isinstance(answer, dict) or answer.get("type") != "Scheduler":
        raise ConfigError(f"{where}: answers, but not as a Dask scheduler")


async def _reach(scheduler: str) -> None:
    """Open and close a plain connection to a TCP scheduler (OSError at once if refused).

    Dask's own connect retries a refused connection until its timeout, which
    would make a closed port look like a server that does not answer.
    """
    import asyncio

    from distributed.comm.addressing import parse_address, parse_host_port

    scheme, location = parse_address(scheduler)
    if scheme not in ("tcp", "tls"):
        return
    host, port = parse_host_port(location)
    _, writer = await asyncio.open_connection(host, port)
    writer.close()


def execute(
    chunks: Sequence, task: Callable, workers: int, *, pool: str | None = None, client=None
) -> Iterator:
    """Run ``task`` on each of ``chunks``; an iterator of the results, in any order.

    Parameters
    ----------
    chunks : sequence
    task : callable
        A module-level function of one chunk (picklable by reference).
    workers : int
        Local processes; 1 (or a single chunk): in this process.
    pool : {"fork", "loky"}, optional
        The local pool; :func:`local_pool` by default. ``"fork"`` falls back to
        ``"loky"`` while this process runs other threads (see below).
    client : distributed.Client, optional
        Run on this Dask cluster instead (``workers`` and ``pool`` are ignored).

    Local workers start here, before this returns: fork them before
    starting threads of your own (a progress bar) or storing anything.
    """
    if client is not None:
        return _joblib(chunks, task, "dask", client=client)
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
        return ForkPool(chunks, task, workers)
    return _joblib(chunks, task, "loky", n_jobs=workers)


def _in_process(chunks, task: Callable) -> Iterator:
    limit_threads()
    for chunk in chunks:
        yield task(chunk)


def _joblib(chunks, task: Callable, backend: str, n_jobs: int = -1, client=None) -> Iterator:
    from joblib import Parallel, delayed, parallel_config

    if client is not None:  # the cluster's scheduler spreads the tasks
        config, dispatch = {"client": client}, {}
    else:  # every chunk queued at once: no worker waits for this process to send one
        config, dispatch = {"inner_max_num_threads": 1}, {"pre_dispatch": "all"}
    with parallel_config(backend=backend, **config):
        parallel = Parallel(
            n_jobs=n_jobs, return_as="generator_unordered", batch_size=1, **dispatch
        )
        gen = parallel(delayed(task)(c) for c in chunks)
        try:
            yield from gen
        except Exception as exc:
            if type(exc).__name__ != "TerminatedWorkerError":
                raise
            raise WorkerError(_terminated(str(exc), backend)) from None
        finally:
            gen.close()


def _terminated(message: str, backend: str) -> str:
    """One line from joblib's TerminatedWorkerError: which signal or status ended a worker."""
    codes = re.findall(r"(SIG[A-Z]+)\((-?\d+)\)|\{(-?\d+)\}", message)
    how = [c[0] or f"status {c[2]}" for c in codes]
    if how and how[0].startswith("SIG"):
        return f"a {backend} worker process was killed by {how[0]}"
    if how:
        return f"a {backend} worker process exited with {how[0]}"
    return f"a {backend} worker process died"


class ForkPool:
    """``workers`` processes forked from this one run ``task`` on the chunks.

    A :class:`concurrent.futures.ProcessPoolExecutor` with the fork start
    method: its workers are forked when it is made, all at once, from this
    thread, so that they share the pages of what this process has loaded.
    Iterate over it for the results, in the order they finish.

    Attributes
    ----------
    processes : list of multiprocessing.Process
        The workers.
    """

    def __init__(self, chunks: Sequence, task: Callable, workers: int):
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        limit_threads()
        context = multiprocessing.get_context("fork")
        started = context.Semaphore(0)
        before = set(multiprocessing.active_children())
        # which process runs which chunk (pid, 0 once done): shared memory the workers inherit
        self._running = context.RawArray("q", max(1, len(chunks)))
        self._n_chunks = len(chunks)
        self._pool = ProcessPoolExecutor(
            workers,
            mp_context=context,
            initializer=_start_worker,
            initargs=(os.getpid(), started, self._running),
        )
        try:
            self._futures = [
                self._pool.submit(_tracked, task, i, chunk) for i, chunk in enumerate(chunks)
            ]
            self.processes = [p for p in multiprocessing.active_children() if p not in before]
            self._wait_started(started)
        except BaseException:
            self.processes = [p for p in multiprocessing.active_children() if p not in before]
            self._stop(kill=True)
            raise
        self._gen = self._results()

    def _wait_started(self, started) -> None:
        """Return once every worker runs (so none still holds what a fork closes).

        A worker has run the at-fork hooks (which close the store's lock, see
        :mod:`ctograph.experiments.lock`) before it signals; waiting for all of
        them makes "the lock goes with this process" hold from the moment this
        returns, however late the system schedules a new worker.
        """
        waiting = len(self.processes)
        while waiting:
            if started.acquire(timeout=0.1):
                waiting -= 1
            elif not any(p.is_alive() for p in self.processes):
                return  # they died at start; the results say how

    def __iter__(self) -> Iterator:
        return self._gen

    def __next__(self):
        return next(self._gen)

    def close(self) -> None:
        """Stop: kill the workers still running (none after the last result)."""
        self._gen.close()
        self._stop(kill=True)

    def _results(self) -> Iterator:
        from concurrent.futures import as_completed
        from concurrent.futures.process import BrokenProcessPool

        finished = False
        try:
            for future in as_completed(self._futures):
                try:
                    result = future.result()
                except BrokenProcessPool:
                    running = [(i, pid) for i, pid in enumerate(self._running) if pid > 0]
                    self._stop(kill=True)
                    message, chunk = self._deaths(running)
                    raise WorkerError(message, chunk) from None
                yield result
            finished = True
        finally:
            self._stop(kill=not finished)

    def _stop(self, kill: bool) -> None:
        if kill:
            for p in self.processes:
                with contextlib.suppress(OSError, ValueError):
                    p.kill()
        self._pool.shutdown(wait=True, cancel_futures=True)

    def _deaths(self, running: list[tuple[int, int]]) -> tuple[str, int | None]:
        """How the worker that broke the pool died, and the chunk it ran (the rest are ended)."""
        codes = [(p.pid, p.exitcode) for p in self.processes if p.exitcode not in (None, 0)]
        first = [c for c in codes if c[1] != -signal.SIGTERM] or codes
        if not first:
            return "a worker process died", None
        pid, code = first[0]
        chunks = [i for i, p in running if p == pid]
        what = f" while running chunk {chunks[0] + 1} of {self._n_chunks}" if chunks else ""
        return _death(pid, code) + what, (chunks[0] if chunks else None)


def _death(pid: int, code: int) -> str:
    if code < 0:
        try:
            name = signal.Signals(-code).name
        except ValueError:
            name = f"signal {-code}"
        return f"worker process {pid} was killed by {name}"
    return f"worker process {pid} exited with status {code}"


#: In a forked worker: the shared record of which process runs which chunk.
_RUNNING = None


def _tracked(task: Callable, index: int, chunk):
    """Run ``task(chunk)`` in a forked worker, recording that this process runs chunk ``index``."""
    _RUNNING[index] = os.getpid()
    result = task(chunk)
    _RUNNING[index] = 0
    return result


def _start_worker(parent_pid: int, started=None, running=None) -> None:
    """In a forked worker: leave Ctrl-C to the main process, and die with it; then say so."""
    global _RUNNING
    _RUNNING = running
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    with contextlib.suppress(Exception):
        import ctypes

        PR_SET_PDEATHSIG = 1
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGKILL)
    if os.getppid() != parent_pid:  # the main process died before prctl
        os._exit(1)
    if started is not None:
        started.release()


def load_here(load: Callable[[], None], compiling: Callable | None = None) -> None:
    """Call ``load`` (load the kernels the workers need) in this process, before they fork.

    ``compiling``, optional: a function returning a context manager to enter
    around it (a notice that numba compiles, say). The threads started
    meanwhile (such a notice's spinner) are waited for, so that the workers
    can be forked from a process that runs no other thread.
    """
    before = set(threading.enumerate())
    with compiling() if compiling is not None else contextlib.nullcontext():
        load()
    for thread in set(threading.enumerate()) - before:
        thread.join(timeout=2.0)
