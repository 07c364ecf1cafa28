"""docs/model.md §3-§5: observer motion, coverage, the update schedule."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from ctograph import metric, observers, schedule
from ctograph._kernels.coverage import count_nb
from ctograph._kernels.random import uniform_nb, uniform_np
from ctograph.config import Scenario


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_observer_arrives_without_overshoot(backend):
    pos = np.array([[0.0, 0.0], [5.0, 5.0], [1.0, 1.0]])
    dest = np.array([[0.6, 0.8], [5.0, 8.0], [1.0, 1.0]])
    observers.move(pos, dest, 1.0, backend)
    assert np.array_equal(pos[0], [0.6, 0.8])  # distance exactly 1: arrives
    assert np.allclose(pos[1], [5.0, 6.0])  # 1 unit toward (5, 8)
    assert np.array_equal(pos[2], [1.0, 1.0])
    observers.move(pos, dest, 1.0, backend)
    observers.move(pos, dest, 1.0, backend)
    assert np.allclose(pos[1], [5.0, 8.0])
    observers.move(pos, dest, 1.0, backend)
    assert np.array_equal(pos[1], [5.0, 8.0])  # stays, no overshoot


finite = st.floats(-200, 200, allow_nan=False)


@settings(max_examples=60, deadline=None)
@given(arrays(float, (7, 2), elements=finite), arrays(float, (7, 2), elements=finite),
       st.floats(0.01, 5))  # fmt: skip
def test_move_twins_agree_and_step_is_bounded(pos, dest, speed):
    a, b = pos.copy(), pos.copy()
    observers.move(a, dest, speed, "numba")
    observers.move(b, dest, speed, "numpy")
    assert np.allclose(a, b, rtol=0, atol=1e-12)
    step = np.hypot(*(a - pos).T)
    assert (step <= speed + 1e-9).all()
    before = np.hypot(*(dest - pos).T)
    after = np.hypot(*(dest - a).T)
    assert np.allclose(after, np.maximum(before - speed, 0.0), atol=1e-9)


def test_coverage_boundary_counts():
    obs = np.array([[0.0, 0.0]])
    pts = np.array([[3.0, 4.0], [3.0, 4.0000001], [0.0, 0.0]])
    assert metric.count(obs, pts, 5.0) == 2  # |d| <= SR, boundary included
    assert metric.count_np(obs, pts, 5.0) == 2
    assert metric.covered(obs, pts, 5.0).tolist() == [True, False, True]
    # a target seen by two observers counts once
    assert metric.count(np.array([[0.0, 0.0], [1.0, 0.0]]), np.array([[0.5, 0.0]]), 1.0) == 1


@settings(max_examples=80, deadline=None)
@given(arrays(float, st.tuples(st.integers(1, 9), st.just(2)), elements=finite),
       arrays(float, st.tuples(st.integers(0, 30), st.just(2)), elements=finite),
       st.floats(0.1, 100))  # fmt: skip
def test_count_kernel_matches_reference(obs, pts, sr):
    n = int(count_nb(obs, pts, sr))
    assert n == metric.count_np(obs, pts, sr)
    assert 0 <= n <= pts.shape[0]


def test_periodic_schedule():
    s = Scenario(update_rate=0.25)
    assert s.period == 4
    steps = [t for t in range(12) if schedule.is_update_step(t, "periodic", s.period)]
    assert steps == [0, 4, 8]
    assert Scenario(update_rate=1.0).period == 1
    assert Scenario(update_rate=0.05).period == 20
    assert Scenario(update_rate=0.1).period == 10
    assert Scenario(update_rate=0.4).period == 3  # 2.5 rounds half up
    assert Scenario(update_rate=0.3).period == 3
    assert schedule.receivers(0, 5, "periodic", 0.25, 1).all()


def test_lossy_schedule_draws():
    assert all(schedule.is_update_step(t, "lossy", 4) for t in range(10))
    key = 99
    masks = np.array([schedule.receivers(t, 12, "lossy", 0.3, key) for t in range(3000)])
    assert abs(masks.mean() - 0.3) < 0.01
    # observers independent of each other
    c = np.corrcoef(masks[:, 0], masks[:, 1])[0, 1]
    assert abs(c) < 0.06
    assert schedule.receivers(0, 12, "lossy", 1.0, key).all()


def test_counter_rng_twins_and_range():
    u = uniform_np(12345, np.arange(1000), 3)
    assert ((u >= 0) & (u < 1)).all() and abs(u.mean() - 0.5) < 0.03
    assert all(uniform_nb(12345, i, 3) == u[i] for i in range(0, 1000, 97))
    assert uniform_np(1, 0, 0) != uniform_np(2, 0, 0)
    assert uniform_np(1, 0, 1) != uniform_np(1, 1, 0)
