"""Running sweeps: identical results for --jobs 1, --jobs 2 (fork, loky) and Dask; chunking;
options; the fork pool's workers (errors, deaths, the main process killed)."""

import os
import sys
import time
from pathlib import Path

import pytest

from ctograph.constraints import ConfigError
from ctograph.experiments import execute as ex
from ctograph.experiments import runner
from ctograph.experiments.batch import pack
from ctograph.experiments.execute import ForkPool, WorkerError, execute, local_pool, resolve_jobs
from ctograph.experiments.lock import StoreLock
from ctograph.experiments.runner import MAX_CHUNK, run_sweep, world_groups
from ctograph.experiments.store import load
from ctograph.experiments.sweep import parse_sweep

SRC = Path(__file__).resolve().parents[1] / "src"


def sweep(seeds=5):
    return parse_sweep(
        {
            "name": "par",
            "seeds": {"start": 0, "count": seeds},
            "base": {"n_steps": 60, "n_targets": 12, "n_observers": 5},
            "vary": {"sr": [8, 16], "ur": [0.25, 1.0]},
            "controllers": ["hold", "random"],
        }
    )


def table(root):
    return load(root).drop(columns="wall_seconds").reset_index(drop=True)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    root = tmp_path_factory.mktemp("jobs1")
    run_sweep(sweep(), root, jobs=1)
    return table(root)


def test_jobs_2_is_identical_to_jobs_1(tmp_path, reference):
    done = run_sweep(sweep(), tmp_path, jobs=2, chunk_size=6)
    assert done.workers == 2 and done.n_done == len(reference)
    assert table(tmp_path).equals(reference)


def test_chunking_does_not_change_results(tmp_path, reference):
    run_sweep(sweep(), tmp_path, jobs=1, chunk_size=1)
    assert table(tmp_path).equals(reference)


def test_dask_local_cluster_is_identical(tmp_path, reference):
    distributed = pytest.importorskip("distributed")
    old = os.environ.get("PYTHONPATH")
    os.environ["PYTHONPATH"] = os.pathsep.join(p for p in (str(SRC), old) if p)
    try:
        with distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
        ) as cluster:
            done = run_sweep(sweep(), tmp_path, backend="dask", scheduler=cluster.scheduler_address)
    finally:
        if old is None:
            os.environ.pop("PYTHONPATH", None)
        else:
            os.environ["PYTHONPATH"] = old
    assert done.backend == "dask" and done.workers == 2
    assert table(tmp_path).equals(reference)


def test_chunks_keep_worlds_together_and_cover_every_task():
    s = sweep(seeds=7)
    for size in (None, 1, 3, 10, 1000):
        chunks = pack(world_groups(list(s.tasks)), 2, size, MAX_CHUNK)
        keys = [task.key for chunk in chunks for task in chunk]
        assert sorted(keys) == sorted(t.key for t in s.tasks)
        owner = {}
        for i, chunk in enumerate(chunks):
            for task in chunk:
                assert owner.setdefault((task.cell, task.seed), i) == i
            if size is not None and i < len(chunks) - 1:  # a chunk ends once it is full
                assert size <= len(chunk) < size + len(s.controllers)
    auto = pack(world_groups(list(s.tasks)), 2, None, MAX_CHUNK)
    assert len(auto) >= 14  # about max(16, 8 x workers) chunks


def test_options_are_checked_before_anything_is_written(tmp_path, monkeypatch):
    monkeypatch.setattr(ex, "CONNECT_SECONDS", 0.5)
    out = tmp_path / "out"
    cases = [
        ({"jobs": 0}, "jobs=0"),
        ({"jobs": -1000}, "leaves no core"),
        ({"backend": "mpi"}, "backend='mpi'"),
        ({"backend": "dask"}, "needs --scheduler"),
        ({"scheduler": "tcp://127.0.0.1:1"}, "only with --backend dask"),
        ({"chunk_size": 0}, "chunk_size=0"),
        ({"backend": "dask", "scheduler": "tcp://127.0.0.1:1"}, "cannot connect"),
    ]
    for kwargs, fragment in cases:
        with pytest.raises(ConfigError, match=fragment.replace("(", r"\(")):
            run_sweep(sweep(), out, **kwargs)
        assert not out.exists()


def test_resolve_jobs():
    n = len(os.sched_getaffinity(0))
    assert resolve_jobs(1) == 1 and resolve_jobs(-1) == n and resolve_jobs(3) == 3
    with pytest.raises(ConfigError):
        resolve_jobs(True)


_THREADS_THEN_SWEEP = r"""
import numba
from numba import njit, prange

@njit(parallel=True)
def total(x):
    s = 0.0
    for i in prange(x.shape[0]):
        s += x[i]
    return s

import numpy as np
total(np.ones(8))  # numba's thread pool starts, one thread per core
from ctograph.experiments.execute import limit_threads
limit_threads()  # what an in-process sweep does first
njit(lambda a: a + 1)(1)  # a later compilation rereads NUMBA_NUM_THREADS
print("ok")
"""


@pytest.mark.skipif(len(os.sched_getaffinity(0)) < 2, reason="needs a thread pool of 2 or more")
def test_limiting_threads_after_numba_started_its_pool_does_not_break_compiling():
    import subprocess

    env = {k: v for k, v in os.environ.items() if k != "NUMBA_NUM_THREADS"}
    env["PYTHONPATH"] = str(SRC)
    p = subprocess.run([sys.executable, "-c", _THREADS_THEN_SWEEP], env=env,
                       capture_output=True, text=True, timeout=120)  # fmt: skip
    assert p.returncode == 0, p.stderr[-2000:]
    assert p.stdout.strip() == "ok"


# ------------------------------------------------------------- local pools
linux_fork = pytest.mark.skipif(
    not sys.platform.startswith("linux"), reason="the fork pool is the default on Linux only"
)


@pytest.fixture
def fork_anyway(monkeypatch):
    """Let the fork pool fork although this test process may run threads (Dask's, loky's).

    The workers of these tests only simulate or sleep, which takes none of those
    threads' locks; a real sweep with threads running uses loky instead
    (:func:`test_fork_pool_only_without_other_threads`).
    """
    monkeypatch.setattr(ex.threading, "active_count", lambda: 1)


@pytest.mark.parametrize("backend", ["local", "loky"])
def test_local_pools_are_identical_to_jobs_1(tmp_path, reference, backend, fork_anyway):
    pools = []
    real = runner.execute
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(runner, "execute", lambda *a, **k: pools.append(real(*a, **k)) or pools[-1])
        done = run_sweep(sweep(), tmp_path, jobs=2, backend=backend)
    forked = backend == "local" and local_pool() == "fork"
    assert len(pools) == 1 and isinstance(pools[0], ForkPool) == forked
    assert done.workers == 2 and done.backend == backend
    assert table(tmp_path).equals(reference)


@linux_fork
def test_fork_pool_only_without_other_threads(monkeypatch):
    chunks = [[1], [2]]
    monkeypatch.setattr(ex.threading, "active_count", lambda: 1)
    forked = execute(chunks, _where, 2)
    assert isinstance(forked, ForkPool) and len(forked.processes) == 2
    forked.close()
    assert not any(p.is_alive() for p in forked.processes)
    monkeypatch.setattr(ex.threading, "active_count", lambda: 2)
    other = execute(chunks, _where, 2)
    assert not isinstance(other, ForkPool)
    other.close()  # never started: no loky worker either


def _alive(pid: int) -> bool:
    """Whether ``pid`` runs (a zombie does not), from /proc."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False


def _children() -> set[int]:
    try:
        with open(f"/proc/self/task/{os.getpid()}/children") as f:
            return {int(p) for p in f.read().split()}
    except FileNotFoundError:  # kernel without CONFIG_PROC_CHILDREN
        return set()


#: The lock file of a store lock this test process holds, and its descriptor.
LOCK = None


def _where(chunk):
    """Where a chunk ran, and whether the lock's descriptor is open there."""
    try:
        lock_open = os.readlink(f"/proc/self/fd/{LOCK[1]}") == str(LOCK[0])
    except (OSError, TypeError):
        lock_open = False
    return {"pid": os.getpid(), "chunk": chunk, "lock_open": lock_open}


@linux_fork
def test_fork_pool_runs_in_forked_workers_that_do_not_keep_the_lock(tmp_path, fork_anyway):
    global LOCK
    assert local_pool() == "fork"
    before = _children()
    with StoreLock(tmp_path) as lock:
        LOCK = (lock.path, lock.fd)
        try:
            results = execute([[i] for i in range(12)], _where, 3)
            assert isinstance(results, ForkPool)  # not silently loky
            out = list(results)
            assert _where(None)["lock_open"]  # this process keeps it
        finally:
            LOCK = None
    assert sorted(r["chunk"][0] for r in out) == list(range(12))
    pids = {r["pid"] for r in out}
    assert os.getpid() not in pids and pids <= {p.pid for p in results.processes}
    # the store's lock is not inherited by the workers; and they are all reaped
    assert not any(r["lock_open"] for r in out)
    assert _children() == before and not any(_alive(p) for p in pids)


def _sleep(chunk):
    time.sleep(chunk[0])
    return {}


@linux_fork
def test_the_lock_goes_with_this_process_not_with_its_workers(tmp_path, fork_anyway):
    lock = StoreLock(tmp_path).acquire()
    busy = execute([[1.5]] * 2, _sleep, 2)  # workers forked while the lock is held
    try:
        lock.release()
        StoreLock(tmp_path).acquire().release()  # free although the workers still run
        assert all(p.is_alive() for p in busy.processes)
    finally:
        busy.close()


def _fail_in_worker(chunk):
    if chunk[0] == "boom":
        raise ValueError("worker says no")
    if chunk[0] == "die":
        os._exit(3)
    time.sleep(0.05)
    return {"chunk": chunk}


@linux_fork
@pytest.mark.parametrize(
    ("bad", "error", "match"),
    [("boom", ValueError, "worker says no"), ("die", WorkerError, "exited with status 3")],
)
def test_fork_pool_reports_a_failing_or_dying_worker(bad, error, match, fork_anyway):
    import traceback

    before = _children()
    chunks = [["ok"], [bad], *[["ok"]] * 6]
    with pytest.raises(error, match=match) as info:
        results = execute(chunks, _fail_in_worker, 2, pool="fork")
        assert isinstance(results, ForkPool)
        list(results)
    if bad == "boom":  # with the worker's traceback
        text = "".join(traceback.format_exception(info.value))
        assert 'raise ValueError("worker says no")' in text and "_fail_in_worker" in text
    assert _children() == before


def test_a_sweep_stops_at_a_worker_error_and_keeps_what_was_stored(tmp_path, monkeypatch):
    """A failing run: the error is raised, the parts stored before it stay, none is half-written."""
    real = runner.run_chunk
    calls = []

    def failing(tasks):
        calls.append(1)
        if len(calls) == 3:
            raise RuntimeError("run failed")
        return real(tasks)

    monkeypatch.setattr(runner, "run_chunk", failing)
    with pytest.raises(RuntimeError, match="run failed"):
        run_sweep(sweep(), tmp_path, jobs=1, chunk_size=4)
    assert len(load(tmp_path)) == 8 and not list((tmp_path / "runs").glob(".*.tmp"))


KILL_PARENT = """
import sys, time
sys.path.insert(0, sys.argv[1])
from ctograph.experiments.execute import execute

def task(chunk):
    time.sleep(120)
    return {}

it = execute([[1], [2], [3], [4]], task, 3, pool="fork")
print(" ".join(str(p.pid) for p in it.processes), flush=True)
next(iter(it))
"""


@linux_fork
def test_fork_workers_die_with_the_main_process():
    import signal
    import subprocess

    p = subprocess.Popen(
        [sys.executable, "-c", KILL_PARENT, str(SRC)], stdout=subprocess.PIPE, text=True
    )
    try:
        pids = [int(x) for x in p.stdout.readline().split()]
        assert len(pids) == 3 and all(_alive(pid) for pid in pids)
    finally:
        p.kill()  # SIGKILL: no cleanup code of ours runs
        p.wait(timeout=30)
    assert p.returncode == -signal.SIGKILL
    deadline = time.monotonic() + 10
    while any(_alive(pid) for pid in pids) and time.monotonic() < deadline:
        time.sleep(0.02)
    assert not any(_alive(pid) for pid in pids)


IMPORTS = """
import sys
sys.path.insert(0, sys.argv[1])
from ctograph.experiments.runner import run_sweep
from ctograph.experiments.sweep import parse_sweep
s = parse_sweep({"name": "imp", "seeds": {"start": 0, "count": 3}, "base": {"n_steps": 20},
                 "controllers": ["hold", "random"]})
run_sweep(s, sys.argv[2], jobs=2, chunk_size=2)
print(sorted(m for m in ("pandas", "matplotlib") if m in sys.modules))
"""


def test_a_sweep_imports_neither_pandas_nor_matplotlib(tmp_path):
    """The process that stores the parts stays light: pandas and matplotlib wait for the report."""
    import subprocess

    p = subprocess.run(
        [sys.executable, "-c", IMPORTS, str(SRC), str(tmp_path / "out")],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert p.returncode == 0, p.stderr
    assert p.stdout.split("\n")[-2] == "[]"
    assert len(list((tmp_path / "out" / "runs").glob("part-*.parquet"))) == 3


# ------------------------------------------------------------ compile notice
def test_kernels_load_inside_compiling_before_the_workers_fork(tmp_path):
    """The context (the CLI's compile notice) wraps the loading; its threads end before the fork."""
    import contextlib
    import threading

    events = []

    @contextlib.contextmanager
    def compiling():
        stop = threading.Event()
        spinner = threading.Thread(target=lambda: stop.wait() or time.sleep(0.3))
        spinner.start()  # as a spinner does: it ends a little after it is told to
        events.append("enter")
        yield
        events.append("exit")
        stop.set()

    pools = []
    real = runner.execute
    enumerate_ = threading.enumerate
    earlier = set(enumerate_())  # threads of earlier tests (Dask's, loky's) do not count
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(runner, "execute", lambda *a, **k: pools.append(real(*a, **k)) or pools[-1])
        mp.setattr(ex.threading, "active_count", lambda: 1 + len(set(enumerate_()) - earlier))
        run_sweep(sweep(seeds=2), tmp_path, jobs=2, chunk_size=4, compiling=compiling,
                  on_part=lambda n: events.append("part"))  # fmt: skip
    assert events[:2] == ["enter", "exit"] and events.count("enter") == 1
    assert set(events[2:]) == {"part"}
    assert isinstance(pools[0], ForkPool) == (local_pool() == "fork")  # not loky: no thread left


def test_the_sweep_command_announces_compiling(tmp_path, monkeypatch):
    import contextlib

    from ctograph.cli import experiments as commands
    from ctograph.cli import main

    seen = []

    def notice(label, quiet):
        seen.append((label, quiet))
        return contextlib.nullcontext()

    monkeypatch.setattr(commands, "compile_notice", notice)
    spec = tmp_path / "s.toml"
    spec.write_text('name = "n"\nseeds = [0]\n[base]\nn_steps = 5\n[[controllers]]\nname = '
                    '"hold"\n[[controllers]]\nname = "random"\n')  # fmt: skip
    args = ["sweep", str(spec), "--out", str(tmp_path / "o"), "-j", "1", "--no-figures"]
    assert main([*args, "-q", "--bound"]) == 0
    assert seen == [("hold, random", True), ("rho*", True)]
    seen.clear()
    assert main([*args, "--fresh"]) == 0
    assert seen == [("hold, random", False)]
