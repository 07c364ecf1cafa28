"""The step order, the metric and reproducibility (SPEC.md sections 5 and 7)."""

import numpy as np
import pytest

import ctograph
from ctograph import metric, targets
from ctograph.config import Scenario
from ctograph.controllers import Controller
from ctograph.simulation import ControllerOutputError
from ctograph.world import World


class Scripted(Controller):
    """Records what it saw; sends every observer to a fixed point."""

    name = ""

    def __init__(self, point):
        super().__init__()
        self.point = np.asarray(point, dtype=float)
        self.seen = []

    def plan(self, view):
        self.seen.append((view.step, view.plan_index, view.observers.copy(), view.targets.copy()))
        return np.tile(self.point, (view.observers.shape[0], 1))


def test_step_order_and_counting_by_hand():
    scenario = Scenario(n_steps=6, update_rate=0.5, n_observers=3, n_targets=5, n_vertices=10)
    ctrl = Scripted([75.0, 75.0])
    r = ctograph.simulate(scenario, ctrl, seed=2, record=True)
    w = World.build(scenario, 2)
    # planned at t = 0, 2, 4 with the state *before* the step's motion
    assert [s[0] for s in ctrl.seen] == [0, 2, 4] and [s[1] for s in ctrl.seen] == [0, 1, 2]
    assert np.array_equal(ctrl.seen[0][2], w.observers)
    assert np.array_equal(r.observers[0], w.observers)
    assert np.array_equal(ctrl.seen[1][2], r.observers[2])
    assert np.array_equal(ctrl.seen[1][3], r.targets[2])
    # observers move (1 unit toward the destination), then targets, then count
    st = w.targets.copy()
    obs = w.observers.copy()
    for t in range(6):
        d = np.array([75.0, 75.0]) - obs
        dist = np.hypot(d[:, 0], d[:, 1])[:, None]
        obs = np.where(dist <= 1.0, [75.0, 75.0], obs + d / dist)
        targets.advance(w.graph, st, scenario.target_speed, True, w.streams.branches_key)
        x = targets.positions(w.graph, st)
        assert np.allclose(r.observers[t + 1], obs) and np.allclose(r.targets[t + 1], x)
        assert r.counts[t] == metric.count_np(obs, x, scenario.sensor_range)
    assert r.rho == pytest.approx(r.counts.mean() / 5) and r.anot == pytest.approx(r.counts.mean())
    assert r.n_plans == 3


def test_destinations_are_clipped_and_outputs_checked():
    s = Scenario(n_steps=400, n_observers=2, n_targets=3, n_vertices=5)
    r = ctograph.simulate(s, Scripted([1e6, -1e6]), seed=0, record=True)
    assert np.allclose(r.observers[-1], [[150.0, 0.0]] * 2)

    class Bad(Controller):
        def __init__(self, out):
            super().__init__()
            self.out = out

        def plan(self, view):
            return self.out

    with pytest.raises(ControllerOutputError, match="shape"):
        ctograph.simulate(s, Bad(np.zeros((3, 2))), seed=0)
    with pytest.raises(ControllerOutputError, match="non-finite"):
        ctograph.simulate(s, Bad(np.full((2, 2), np.nan)), seed=0)


def test_view_is_read_only():
    class Vandal(Controller):
        def plan(self, view):
            view.targets[0, 0] = 0.0
            return view.observers

    with pytest.raises(ValueError, match="read-only"):
        ctograph.simulate(Scenario(n_steps=3), Vandal(), seed=0)


@pytest.mark.parametrize(
    "scenario",
    [
        Scenario(n_steps=300),
        Scenario(n_steps=300, update="lossy", update_rate=0.3, u_turns=False),
        Scenario(n_steps=200, update_rate=1.0, target_speed=3.3, n_vertices=12),
    ],
)
@pytest.mark.parametrize("algorithm", ["hold", "random"])
def test_backends_are_identical(scenario, algorithm):
    runs = [
        ctograph.simulate(scenario, algorithm, seed=5, backend=b, record=True)
        for b in ("compiled", "numba", "numpy")
    ]
    for r in runs[1:]:
        assert np.array_equal(r.counts, runs[0].counts)
        assert np.array_equal(r.observers, runs[0].observers)
        assert np.array_equal(r.targets, runs[0].targets)
        assert r.n_plans == runs[0].n_plans


def test_same_seed_same_run_and_controllers_share_the_world():
    s = Scenario(n_steps=200)
    a = ctograph.simulate(s, "random", seed=3, record=True)
    b = ctograph.simulate(s, "random", seed=3, record=True)
    assert np.array_equal(a.observers, b.observers) and np.array_equal(a.counts, b.counts)
    c = ctograph.simulate(s, "hold", seed=3, record=True)
    assert np.array_equal(a.targets, c.targets)  # targets ignore the controller
    assert np.array_equal(a.graph.xy, c.graph.xy)
    d = ctograph.simulate(s, "random", seed=4, record=True)
    assert not np.array_equal(a.targets, d.targets)


def test_hold_never_moves_and_random_moves():
    s = Scenario(n_steps=50)
    r = ctograph.simulate(s, "hold", seed=1, record=True)
    assert (r.observers == r.observers[0]).all()
    r = ctograph.simulate(s, "random", seed=1, record=True)
    assert not (r.observers[-1] == r.observers[0]).all()


def test_trajectories_only_when_recorded():
    r = ctograph.simulate(Scenario(n_steps=30), "hold", seed=0)
    assert r.observers is None and r.targets is None and r.counts.shape == (30,)
    r = ctograph.simulate(Scenario(n_steps=30, n_observers=4, n_targets=7), "hold", record=True)
    assert r.observers.shape == (31, 4, 2) and r.targets.shape == (31, 7, 2)


def test_python_controllers_get_their_own_stream():
    class Noise(Controller):
        def plan(self, view):
            return view.rng.uniform(0, 150, size=view.observers.shape)

    s = Scenario(n_steps=100)
    a = ctograph.simulate(s, Noise(), seed=8)
    b = ctograph.simulate(s, Noise(), seed=8)
    assert np.array_equal(a.counts, b.counts)
