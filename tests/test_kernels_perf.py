"""The fast kernels added for performance give exactly the answers of their references.

Coverage: the branch-free scan and the uniform grid (``_kernels.coverage``)
count what ``metric.count_np`` counts, on random inputs and on points placed
exactly on the sensor circle or on cell boundaries. Targets: the fused
advance-and-place pass equals ``advance_np`` followed by ``positions_np``.
The whole-run loop, whichever coverage strategy it picks, equals the NumPy
Python loop.
"""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import ctograph
from ctograph import metric, targets
from ctograph._kernels import coverage as cov
from ctograph._kernels.targets import advance_positions_nb
from ctograph.config import Scenario
from ctograph.graph import delaunay

W, H = 150.0, 150.0


def _grid_count(observers, points, sr, width=W, height=H, max_cells=None):
    n, m = observers.shape[0], points.shape[0]
    cap = cov.max_cells_nb(n, m) if max_cells is None else max_cells
    inv, nx, ny = cov.grid_shape_nb(width, height, sr, cap)
    start = np.empty(nx * ny + 1, dtype=np.int64)
    gx, gy = np.empty(n), np.empty(n)
    cell = np.empty(n, dtype=np.int64)
    cov.grid_build_nb(observers, inv, nx, ny, start, gx, gy, cell)
    ref = cov.grid_np(observers, inv, nx, ny)
    for a, b in zip((start, gx, gy, cell), ref, strict=True):
        assert np.array_equal(a, b)
    got = int(cov.count_grid_nb(points, sr, inv, nx, ny, start, gx, gy))
    assert got == cov.count_grid_np(observers, points, sr, inv, nx, ny)
    return got


def _split_count(observers, points, sr):
    ox, oy = np.empty(observers.shape[0]), np.empty(observers.shape[0])
    cov.split_nb(observers, ox, oy)
    return int(cov.count_split_nb(ox, oy, points, sr))


def _on_circles(rng, n, m, sr):
    """Observers in the field and points exactly SR away from some of them (rounded)."""
    obs = rng.uniform(0, W, (n, 2))
    k = rng.integers(0, n, m)
    angle = rng.choice(np.arange(16) * np.pi / 8, m)  # axis-aligned ones included
    pts = obs[k] + sr * np.stack([np.cos(angle), np.sin(angle)], axis=1)
    return obs, pts


@pytest.mark.parametrize("sr", [0.3, 5.0, 15.0, 37.5, 400.0])
@pytest.mark.parametrize("n,m", [(1, 50), (12, 24), (60, 300), (200, 20), (400, 200)])
def test_every_strategy_counts_like_the_reference(n, m, sr):
    rng = np.random.default_rng(n * 1000 + m)
    for obs, pts in [
        (rng.uniform(0, W, (n, 2)), rng.uniform(-5, W + 5, (m, 2))),
        _on_circles(rng, n, m, sr),
    ]:
        ref = metric.count_np(obs, pts, sr)
        assert int(cov.count_nb(obs, pts, sr)) == ref
        assert _split_count(obs, pts, sr) == ref
        assert _grid_count(obs, pts, sr) == ref
        assert _grid_count(obs, pts, sr, max_cells=7) == ref  # coarse, capped grid
        assert _auto_count(obs, pts, sr) == ref


def test_points_on_cell_boundaries():
    sr = 15.0
    inv, nx, ny = cov.grid_shape_nb(W, H, sr, 10_000)
    c = 1.0 / inv
    edges = np.arange(nx + 1) * c
    # observers just left of a cell edge, points exactly SR to the right (two cells over
    # if cells were exactly SR), and the same straddling every edge, on both axes
    obs = np.array([[e - d, y] for e in edges for d in (0.0, 1e-12, 1e-7) for y in (0.0, 40.0)])
    pts = np.concatenate([obs + [sr, 0.0], obs - [sr, 0.0], obs[:, ::-1] + [0.0, sr]])
    pts = np.concatenate([pts, np.nextafter(pts, np.inf), np.nextafter(pts, -np.inf)])
    ref = metric.count_np(obs, pts, sr)
    assert 0 < ref < pts.shape[0]
    assert _grid_count(obs, pts, sr) == ref
    assert _split_count(obs, pts, sr) == ref


finite = st.floats(-1e3, 1e3, allow_nan=False)


@settings(max_examples=150, deadline=None)
@given(
    st.lists(st.tuples(finite, finite), min_size=1, max_size=70),
    st.lists(st.tuples(finite, finite), min_size=0, max_size=60),
    st.floats(0.01, 500.0),
    st.integers(1, 500),
)
def test_grid_and_split_match_reference_anywhere(obs, pts, sr, max_cells):
    obs = np.array(obs, dtype=float).reshape(-1, 2)
    pts = np.array(pts, dtype=float).reshape(-1, 2)
    ref = metric.count_np(obs, pts, sr)
    assert _split_count(obs, pts, sr) == ref
    assert _grid_count(obs, pts, sr, max_cells=max_cells) == ref
    assert _auto_count(obs, pts, sr) == ref


def _auto_count(obs, pts, sr):
    counter = cov.counter_nb(obs.shape[0], pts.shape[0], W, H, sr)
    return int(cov.count_with_nb(counter, obs, pts, sr))


def test_cell_index_twins():
    v = np.array([-np.inf, -3.0, -0.0, 0.0, 1e-300, 14.999, 15.0, 149.9, 150.0, 1e9, np.inf])
    v = np.append(v, np.nan)
    inv, n = 1.0 / 15.0, 11
    assert [int(cov.cell_nb(x, inv, n)) for x in v] == cov.cell_np(v, inv, n).tolist()


def test_grid_is_capped():
    inv, nx, ny = cov.grid_shape_nb(W, H, 1e-6, 1000)
    assert nx * ny <= 1000 + nx + ny + 1 and 1.0 / inv >= 1e-6
    inv, nx, ny = cov.grid_shape_nb(W, H, 15.0, 10**6)
    assert (nx, ny) == (10, 10) and 1.0 / inv > 15.0


@pytest.mark.parametrize("u_turns", [True, False])
@pytest.mark.parametrize("speed", [0.0, 0.5, 7.3])
def test_fused_advance_and_positions_equal_the_twins(u_turns, speed):
    g = delaunay(80, W, H, np.random.default_rng(3))
    a = targets.place(g, 300, np.random.default_rng(1))
    b = a.copy()
    out = np.empty((300, 2))
    for _ in range(200):
        advance_positions_nb(g.csr, a, speed, u_turns, np.uint64(77), out)
        targets.advance_np(g, b, speed, u_turns, 77)
        assert np.array_equal(out, targets.positions_np(g, b))
    for f in ("prev", "next", "offset", "length", "decisions"):
        assert np.array_equal(getattr(a, f), getattr(b, f)), f


@pytest.mark.parametrize(
    "n,m,strategy",
    [
        (12, 30, cov.SPLIT),
        (100, 80, cov.SPLIT),
        (150, 80, cov.GRID),
        (150, 10, cov.SCAN),
        (300, 500, cov.GRID),
    ],  # fmt: skip
)
@pytest.mark.parametrize("algorithm", ["hold", "random"])
def test_compiled_loop_equals_numpy_loop_for_every_strategy(n, m, strategy, algorithm):
    assert cov.strategy_nb(n, m) == strategy
    s = Scenario(n_steps=120, n_observers=n, n_targets=m, sensor_range=9.0, update_rate=0.5)
    a = ctograph.simulate(s, algorithm, seed=4, record=True)
    b = ctograph.simulate(s, algorithm, seed=4, record=True, backend="numpy")
    assert np.array_equal(a.counts, b.counts)
    assert np.array_equal(a.observers, b.observers) and np.array_equal(a.targets, b.targets)
