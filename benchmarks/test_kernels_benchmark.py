"""Kernel micro-benchmarks for pytest-benchmark (not part of the test suite).

Run from the repository root::

    PYTHONPATH=src python -m pytest benchmarks/test_kernels_benchmark.py --benchmark-only

Each benchmark calls one compiled kernel from Python, so every figure includes
numba's dispatch overhead (about 1 us for arrays, several us for the planners'
records); the scripts ``bench_*.py`` measure inside compiled code. Compilation
happens in the first, untimed call.
"""

import numpy as np
import pytest

from ctograph import Scenario, Simulation
from ctograph._kernels import coverage as cov
from ctograph._kernels.planner import plan
from ctograph._kernels.state import Keys, State, TargetState, new_work
from ctograph._kernels.targets import advance_nb, advance_positions_nb
from ctograph.controllers import make
from ctograph.controllers.compiled import rules_of
from ctograph.simulation import simulate
from ctograph.world import World

pytest.importorskip("pytest_benchmark")


@pytest.fixture(scope="module", params=[24, 10_000, 100_000], ids=lambda m: f"M={m}")
def world(request):
    return World.build(Scenario(n_targets=request.param), 0)


def test_advance(benchmark, world):
    args = (world.graph.csr, world.targets.copy(), 0.5, True,
            np.uint64(world.streams.branches_key))  # fmt: skip
    advance_nb(*args)
    benchmark(advance_nb, *args)


def test_advance_positions(benchmark, world):
    t = world.targets.copy()
    out = np.empty((t.n_targets, 2))
    args = (world.graph.csr, t, 0.5, True, np.uint64(world.streams.branches_key), out)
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
    """One planning call from Python, ``plan(...)`` with its 8 records, after 100 steps."""
    s = Scenario(n_steps=200)
    sim = Simulation(s, name, seed=0)
    sim.step(100)
    v = sim.state  # read-only views: the planner gets copies
    targets = TargetState(*(np.array(a) for a in (v.target_prev, v.target_next, v.target_offset,
                                                  v.target_length)),
                          np.zeros(s.n_targets, dtype=np.int64))  # fmt: skip
    state = State(np.array(v.observers), np.array(v.destinations), targets, np.array(v.targets),
                  np.array([v.step, v.plan_index], dtype=np.int64))  # fmt: skip
    ctrl = make(name)
    keys = Keys(np.uint64(0), np.uint64(0), np.uint64(v.controller_key))
    out = np.empty((s.n_observers, 2))
    args = (ctrl.params_record(s), new_work(*ctrl.workspace(s)), v.plan_index, keys.controller,
            state, sim.world.graph.csr, rules_of(s), out)  # fmt: skip
    plan(*args)
    benchmark(plan, *args)


def test_whole_base_run(benchmark):
    s = Scenario()
    w = World.build(s, 0)
    simulate(s, "hold", seed=0, world=w)
    benchmark(simulate, s, "hold", seed=0, world=w)
