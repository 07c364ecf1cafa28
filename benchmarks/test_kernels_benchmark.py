"""Kernel micro-benchmarks for pytest-benchmark (not part of the test suite).

Run from the repository root::

    PYTHONPATH=src python -m pytest benchmarks/test_kernels_benchmark.py --benchmark-only

Each benchmark calls one compiled kernel from Python, so every figure includes
numba's dispatch overhead (about 1 us); the scripts ``bench_*.py`` measure
inside compiled code. Compilation happens in the first, untimed call.
"""

import numpy as np
import pytest

from ctograph import Scenario
from ctograph._kernels import coverage as cov
from ctograph._kernels.dispatch import plan_nb
from ctograph._kernels.targets import advance_nb, advance_positions_nb
from ctograph.controllers import make
from ctograph.simulation import simulate
from ctograph.world import World

pytest.importorskip("pytest_benchmark")


@pytest.fixture(scope="module", params=[24, 10_000, 100_000], ids=lambda m: f"M={m}")
def world(request):
    return World.build(Scenario(n_targets=request.param), 0)


def test_advance(benchmark, world):
    g, t = world.graph, world.targets.copy()
    args = (g.indptr, g.indices, g.lengths, t.prev, t.next, t.offset, t.length, t.decisions,
            0.5, True, np.uint64(world.streams.branches_key))  # fmt: skip
    advance_nb(*args)
    benchmark(advance_nb, *args)


def test_advance_positions(benchmark, world):
    g, t = world.graph, world.targets.copy()
    out = np.empty((t.prev.shape[0], 2))
    args = (g.indptr, g.indices, g.lengths, g.xy, t.prev, t.next, t.offset, t.length,
            t.decisions, 0.5, True, np.uint64(world.streams.branches_key), out)  # fmt: skip
    advance_positions_nb(*args)
    benchmark(advance_positions_nb, *args)


@pytest.mark.parametrize("n", [12, 100, 1000], ids=lambda n: f"N={n}")
@pytest.mark.parametrize("strategy", ["scan", "split", "grid"])
def test_count(benchmark, n, strategy):
    rng = np.random.default_rng(0)
    obs = rng.uniform(0, 150, (n, 2))
    pts = rng.uniform(0, 150, (100_000, 2))
    sr = 5.0
    if strategy == "scan":
        benchmark(cov.count_nb, obs, pts, sr)
    elif strategy == "split":
        ox, oy = np.empty(n), np.empty(n)
        cov.split_nb(obs, ox, oy)
        benchmark(cov.count_split_nb, ox, oy, pts, sr)
    else:
        inv, nx, ny = cov.grid_shape_nb(150.0, 150.0, sr, cov.max_cells_nb(n, pts.shape[0]))
        start = np.empty(nx * ny + 1, dtype=np.int64)
        gx, gy, cell = np.empty(n), np.empty(n), np.empty(n, dtype=np.int64)
        cov.grid_build_nb(obs, inv, nx, ny, start, gx, gy, cell)
        benchmark(cov.count_grid_nb, pts, sr, inv, nx, ny, start, gx, gy)


@pytest.mark.parametrize("name", ["hold", "kmeans", "hc", "hch", "hchp"])
def test_plan_base(benchmark, name):
    s = Scenario(algorithm=name, n_steps=200)
    w = World.build(s, 0)
    r = simulate(s, seed=0, world=w, record=True)
    ctrl = make(name)
    nf, ni = ctrl.workspace(s)
    g, t = w.graph, w.targets
    out = np.empty((s.n_observers, 2))
    args = (ctrl.kernel_id, np.asarray(ctrl.kernel_params(s), dtype=np.float64), 7,
            np.uint64(w.streams.controller_key), np.ascontiguousarray(r.observers[-1]),
            np.ascontiguousarray(r.observers[-1]), np.ascontiguousarray(r.targets[0]),
            t.prev, t.next, t.offset, t.length, g.xy, g.indptr, g.indices, g.lengths,
            150.0, 150.0, 15.0, 0.5, True, np.zeros(max(nf, 1)),
            np.zeros(max(ni, 1), dtype=np.int64), out)  # fmt: skip
    plan_nb(*args)
    benchmark(plan_nb, *args)


def test_whole_base_run(benchmark):
    s = Scenario(algorithm="hold")
    w = World.build(s, 0)
    simulate(s, seed=0, world=w)
    benchmark(simulate, s, seed=0, world=w)
