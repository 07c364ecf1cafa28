"""Running sweeps: identical results for --jobs 1, --jobs 2 (fork, loky) and Dask; chunking;
options; the fork pool's workers (errors, deaths, the main process killed)."""

import os
import sys
import time
from pathlib import Path

import pytest

from ctograph.constraints import ConfigError
from ctograph.experiments.runner import make_chunks, resolve_jobs, run_sweep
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
        chunks = make_chunks(list(s.tasks), workers=2, chunk_size=size)
        keys = [item[0] for chunk in chunks for item in chunk]
        assert sorted(keys) == sorted(t.key for t in s.tasks)
        owner = {}
        for i, chunk in enumerate(chunks):
            for _, _, _, seed, cell in chunk:
                assert owner.setdefault((cell, seed), i) == i
    auto = make_chunks(list(s.tasks), workers=2)
    assert len(auto) >= 14  # about max(16, 8 x workers) chunks


def test_options_are_checked_before_anything_is_written(tmp_path, monkeypatch):
    from ctograph.experiments import runner

    monkeypatch.setattr(runner, "CONNECT_TIMEOUT", "0.5s")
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
    from ctograph.experiments import runner

    monkeypatch.setattr(runner.threading, "active_count", lambda: 1)


@pytest.mark.parametrize("backend", ["local", "loky"])
def test_local_pools_are_identical_to_jobs_1(tmp_path, reference, backend, monkeypatch):
    from ctograph.experiments import runner

    pools = []
    for name in ("_Forked", "_loky"):
        real = getattr(runner, name)
        monkeypatch.setattr(runner, name, lambda *a, _r=real, _n=name: pools.append(_n) or _r(*a))
    if backend == "local":
        monkeypatch.setattr(runner.threading, "active_count", lambda: 1)
    done = run_sweep(sweep(), tmp_path, jobs=2, backend=backend)
    assert pools == (["_Forked"] if backend == "local" and runner.local_pool() == "fork"
                     else ["_loky"])  # fmt: skip
    assert done.workers == 2 and done.backend == backend
    assert table(tmp_path).equals(reference)


@linux_fork
def test_fork_pool_only_without_other_threads(monkeypatch):
    from ctograph.experiments import runner

    chunks = [[1], [2]]
    monkeypatch.setattr(runner.threading, "active_count", lambda: 1)
    forked = runner._execute_local(chunks, 2, task=_where)
    assert isinstance(forked, runner._Forked) and len(forked.procs) == 1
    forked.close()
    assert not forked.procs
    monkeypatch.setattr(runner.threading, "active_count", lambda: 2)
    other = runner._execute_local(chunks, 2, task=_where)
    assert not isinstance(other, runner._Forked)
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


def _where(chunk):
    from ctograph.experiments.store import PARENT_ONLY_FDS

    closed = []
    for fd in PARENT_ONLY_FDS:
        try:
            os.fstat(fd)
            closed.append(False)
        except OSError:
            closed.append(True)
    return {"pid": os.getpid(), "chunk": chunk, "closed": closed}


@linux_fork
def test_fork_pool_runs_in_this_process_and_forked_workers(tmp_path, fork_anyway):
    from ctograph.experiments import runner
    from ctograph.experiments.store import PARENT_ONLY_FDS

    assert runner.local_pool() == "fork"
    before = _children()
    fd = os.open(tmp_path / "lock", os.O_RDWR | os.O_CREAT)
    PARENT_ONLY_FDS.add(fd)
    try:
        results = runner._execute_local([[i] for i in range(12)], 3, task=_where)
        assert isinstance(results, runner._Forked)  # not silently loky
        out = list(results)
    finally:
        PARENT_ONLY_FDS.discard(fd)
        os.close(fd)
    assert sorted(r["chunk"][0] for r in out) == list(range(12))
    pids = {r["pid"] for r in out}
    assert os.getpid() in pids and len(pids) >= 2
    # the store's lock is not inherited by the workers; and they are all reaped
    assert all(r["closed"] == [True] for r in out if r["pid"] != os.getpid())
    assert all(r["closed"] == [False] for r in out if r["pid"] == os.getpid())
    assert _children() == before and not any(_alive(p) for p in pids - {os.getpid()})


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
    [("boom", ValueError, "worker says no"), ("die", None, "exited with status 3")],
)
def test_fork_pool_reports_a_failing_or_dying_worker(bad, error, match, fork_anyway):
    from ctograph.experiments import runner

    before = _children()
    # the first chunk is this process's (the workers get theirs sent ahead), so the bad one
    # runs in a worker
    chunks = [["ok"], [bad], *[["ok"]] * 6]
    with pytest.raises(error or runner.WorkerError, match=match):
        results = runner._execute_local(chunks, 2, task=_fail_in_worker, pool="fork")
        assert isinstance(results, runner._Forked)
        list(results)
    assert _children() == before


KILL_PARENT = """
import sys, time
sys.path.insert(0, sys.argv[1])
from ctograph.experiments.runner import _execute_local

def task(chunk):
    time.sleep(120)
    return {}

it = _execute_local([[1], [2], [3], [4]], 3, task=task, pool="fork")
print(" ".join(str(pid) for pid, _ in it.procs), flush=True)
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
        assert len(pids) == 2 and all(_alive(pid) for pid in pids)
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
