"""A recorded run keeps each step's destinations, target edges and who observes each target.

Every backend records the same arrays bit for bit; what is recorded agrees with
the counts and with the model's motion (docs/model.md §2, §3, §5).
"""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import ctograph
from ctograph._kernels.record import observers_within_nb, observers_within_np
from ctograph.config import Scenario

FIELDS = ("counts", "observers", "targets", "destinations", "observed", "target_edges")
SETTINGS = settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])

scenarios = st.builds(
    Scenario,
    width=st.floats(20, 200),
    height=st.floats(20, 200),
    n_observers=st.integers(1, 6),
    n_targets=st.integers(1, 15),
    n_vertices=st.integers(3, 25),
    sensor_range=st.floats(0.5, 50),
    target_speed=st.floats(0.0, 5.0),
    update_rate=st.floats(0.05, 1.0),
    update=st.sampled_from(["periodic", "lossy"]),
    n_steps=st.integers(1, 40),
    u_turns=st.booleans(),
)


def _same(a, b):
    for f in FIELDS:
        x, y = getattr(a, f), getattr(b, f)
        assert x.dtype == y.dtype and np.array_equal(x, y), f


@SETTINGS
@given(scenarios, st.sampled_from(["random", "kmeans"]), st.integers(0, 10_000))
def test_every_backend_records_the_same(scenario, controller, seed):
    runs = [ctograph.simulate(scenario, controller, seed, record=True, backend=b)
            for b in ("compiled", "numba", "numpy")]  # fmt: skip
    _same(runs[0], runs[1])
    _same(runs[0], runs[2])


@SETTINGS
@given(scenarios, st.integers(0, 10_000))
def test_recorded_arrays_agree_with_the_model(scenario, seed):
    s = scenario
    r = ctograph.simulate(s, "random", seed, record=True)
    T, n, m = s.n_steps, s.n_observers, s.n_targets
    assert r.destinations.shape == (T + 1, n, 2) and r.observed.shape == (T + 1, m)
    assert r.target_edges.shape == (T + 1, m, 2) and r.observed.dtype == np.int32
    # the counts are the observed targets of each step
    assert np.array_equal((r.observed[1:] > 0).sum(axis=1), r.counts)
    for t in range(T + 1):
        assert np.array_equal(
            r.observed[t], observers_within_np(r.observers[t], r.targets[t], s.sensor_range)
        )
    # the start: observers hold their own positions as destinations
    assert np.array_equal(r.destinations[0], r.observers[0])
    # observers fly straight at the destination they hold, at most their speed a step
    before = np.hypot(*(r.destinations[1:] - r.observers[:-1]).transpose(2, 0, 1))
    after = np.hypot(*(r.destinations[1:] - r.observers[1:]).transpose(2, 0, 1))
    expected = np.maximum(before - s.observer_speed, 0.0)
    np.testing.assert_allclose(after, expected, atol=1e-9 * max(s.width, s.height))
    # every target lies on the edge recorded for it, between its two vertices
    g = r.graph
    u, v = r.target_edges[..., 0], r.target_edges[..., 1]
    assert (np.diff(g.indptr)[u] > 0).all()
    for a, b in zip(u.ravel(), v.ravel(), strict=True):
        g.slot(int(a), int(b))  # raises if (u, v) is no edge
    pu, pv, p = g.xy[u], g.xy[v], r.targets
    d, q = pv - pu, p - pu
    length2 = (d * d).sum(-1)
    size = max(s.width, s.height)
    cross = d[..., 0] * q[..., 1] - d[..., 1] * q[..., 0]
    assert (np.abs(cross) <= 1e-9 * size * np.sqrt(length2)).all()
    along = (q * d).sum(-1) / length2
    assert (along >= -1e-9).all() and (along <= 1 + 1e-9).all()


@SETTINGS
@given(
    st.integers(0, 6).flatmap(
        lambda n: st.tuples(
            st.lists(st.tuples(st.floats(-50, 50), st.floats(-50, 50)), min_size=n, max_size=n),
            st.lists(st.tuples(st.floats(-50, 50), st.floats(-50, 50)), max_size=12),
            st.floats(0.0, 40.0),
        )
    )
)
def test_observers_within_kernel_equals_its_reference(case):
    obs, pts, sr = case
    obs = np.array(obs, dtype=float).reshape(-1, 2)
    pts = np.array(pts, dtype=float).reshape(-1, 2)
    out = np.empty(pts.shape[0], dtype=np.int32)
    observers_within_nb(obs, pts, sr, out)
    assert np.array_equal(out, observers_within_np(obs, pts, sr))


def test_observers_within_counts_by_hand():
    obs = np.array([[0.0, 0.0], [3.0, 0.0], [10.0, 10.0]])
    pts = np.array([[1.0, 0.0], [3.0, 2.0], [20.0, 20.0], [0.0, 2.0]])
    # (1, 0): both first observers; (3, 2): the second, at exactly SR = 2; far; (0, 2): the first
    assert observers_within_np(obs, pts, 2.0).tolist() == [2, 1, 0, 1]


def test_unrecorded_runs_keep_nothing():
    r = ctograph.simulate(Scenario(n_steps=20), "hold", seed=0)
    assert not r.recorded
    assert r.destinations is None and r.observed is None and r.target_edges is None


def test_stepped_and_branched_runs_record_what_a_whole_run_records():
    s = Scenario(n_steps=60, update="lossy", update_rate=0.6)
    whole = ctograph.simulate(s, "kmeans", seed=5, record=True)
    sim = ctograph.Simulation(s, "kmeans", seed=5, record=True)
    sim.step(7)
    branch = sim.snapshot()
    sim.step(20)
    _same(sim.run(), whole)
    _same(ctograph.Simulation.restore(branch).run(), whole)


@pytest.mark.parametrize("backend", ["compiled", "numba", "numpy"])
def test_outside_destinations_are_recorded(backend):
    s = Scenario(n_steps=12, n_observers=3, update_rate=1.0)
    sim = ctograph.Simulation(s, "hold", seed=2, record=True, backend=backend)
    sim.step(destinations=[[1.0, 2.0], [3.0, 4.0], [1e9, -5.0]])  # clipped to the field
    r = sim.run()
    assert r.destinations[1].tolist() == [[1.0, 2.0], [3.0, 4.0], [s.width, 0.0]]
