"""Running sweeps: identical results for --jobs 1, --jobs 2 and Dask; chunking; options."""

import os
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
            for _, _, seed, cell in chunk:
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
