"""The simulation: step order, the metric, reproducibility, and the step API (model §5, §7)."""

import numpy as np
import pytest

import ctograph
from ctograph import metric, targets
from ctograph.config import Scenario
from ctograph.constraints import ConfigError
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


# ------------------------------------------------------------------------ the step API
COMPILED = ("hold", "random", "kmeans", "kmeans-mason", "hc", "hch", "hchp", "greedy-predictive")
STEPPED = {
    "periodic": Scenario(n_steps=60, n_observers=5, n_targets=9, n_vertices=14),
    "lossy-no-u-turns": Scenario(
        n_steps=45, n_observers=4, n_targets=7, n_vertices=12, update="lossy", update_rate=0.4,
        u_turns=False,
    ),
}  # fmt: skip


def _chunks(total, seed):
    """Step sizes that add up to ``total``: ones, random sizes and a long tail."""
    rng = np.random.default_rng(seed)
    out = [1, 1, 2]
    while sum(out) < total:
        out.append(int(rng.integers(1, 9)))
    out[-1] -= sum(out) - total
    return [k for k in out if k > 0]


def _same_run(a, b):
    assert np.array_equal(a.counts, b.counts)
    assert np.array_equal(a.observers, b.observers) and np.array_equal(a.targets, b.targets)
    assert a.rho == b.rho and a.anot == b.anot and a.n_plans == b.n_plans
    assert a.controller == b.controller and a.seed == b.seed


@pytest.mark.parametrize("name", COMPILED)
@pytest.mark.parametrize("which", sorted(STEPPED))
@pytest.mark.parametrize("backend", ["compiled", "numba", "numpy"])
def test_stepping_to_the_end_is_the_whole_run(name, which, backend):
    s = STEPPED[which]
    whole = ctograph.simulate(s, name, seed=7, record=True)  # the compiled fast path
    sim = ctograph.Simulation(s, name, seed=7, backend=backend, record=True)
    for k in _chunks(s.n_steps, seed=len(name)):
        assert not sim.done
        sim.step(k)
    assert sim.done and sim.t == s.n_steps
    _same_run(sim.result(), whole)
    assert sim.result().backend == backend  # what ran the steps


def test_stepping_a_python_controller_is_its_whole_run():
    s = STEPPED["lossy-no-u-turns"]
    whole = ctograph.simulate(s, Scripted([40.0, 90.0]), seed=3, record=True)
    sim = ctograph.Simulation(s, Scripted([40.0, 90.0]), seed=3, record=True)
    for k in _chunks(s.n_steps, seed=1):
        sim.step(k)
    _same_run(sim.result(), whole)
    assert sim.result().algorithm == "Scripted"  # an unregistered controller: its class name


@pytest.mark.parametrize("name", ["random", "hchp", "greedy-predictive"])
def test_a_snapshot_branches_the_run(name):
    s = STEPPED["periodic"]
    sim = ctograph.Simulation(s, name, seed=2, record=True)
    sim.step(17)
    snap = sim.snapshot()
    assert snap.step == 17
    first = sim.run()
    again = ctograph.Simulation.restore(snap)
    assert again.t == 17 and not again.done
    _same_run(again.run(), first)
    # the snapshot is untouched by the runs restored from it
    third = ctograph.Simulation.restore(snap)
    assert third.t == 17
    _same_run(third.run(), first)


def test_a_snapshot_copies_the_controllers_memory():
    class Counting(Controller):
        name = "counting"

        def reset(self, view):
            self.calls = 0

        def plan(self, view):
            self.calls += 1
            return np.full((view.observers.shape[0], 2), 10.0 * self.calls)

    s = Scenario(n_steps=40, n_observers=2, n_targets=3, n_vertices=6, update_rate=0.2)
    sim = ctograph.Simulation(s, Counting(), seed=0, record=True)
    sim.step(12)
    snap = sim.snapshot()
    rest = sim.run()
    branch = ctograph.Simulation.restore(snap)
    _same_run(branch.run(), rest)
    assert branch.controller.calls == sim.controller.calls == 8


def test_destinations_from_outside_replace_the_plan():
    s = Scenario(n_steps=30, n_observers=3, n_targets=4, n_vertices=8, update_rate=0.2)
    point = np.array([[10.0, 20.0], [30.0, 40.0], [140.0, 5.0]])

    class Fixed(Controller):
        name = "fixed"

        def plan(self, view):
            return point

    expected = ctograph.simulate(s, Fixed(), seed=5, record=True)
    for backend in ("compiled", "numba", "numpy"):
        sim = ctograph.Simulation(s, "hold", seed=5, backend=backend, record=True)
        while not sim.done:
            assert sim.next_update == sim.t
            sim.step(min(s.period, s.n_steps - sim.t), destinations=point)
        r = sim.result()
        assert np.array_equal(r.counts, expected.counts)
        assert np.array_equal(r.observers, expected.observers) and r.n_plans == 6


def test_destinations_are_checked_and_only_taken_on_update_steps():
    s = Scenario(n_steps=20, n_observers=2, n_targets=3, n_vertices=6, update_rate=0.25)
    sim = ctograph.Simulation(s, "hold", seed=0)
    sim.step(1)
    assert sim.next_update == 4
    with pytest.raises(ConfigError, match="not an update step"):
        sim.step(destinations=np.zeros((2, 2)))
    sim.step(3)
    with pytest.raises(ControllerOutputError, match="shape"):
        sim.step(destinations=np.zeros((3, 2)))
    with pytest.raises(ControllerOutputError, match="non-finite"):
        sim.step(destinations=[[1.0, np.inf], [2.0, 2.0]])
    sim.step(destinations=[[1e9, -5.0], [75.0, 75.0]])  # clipped to the field
    assert sim.state.destinations.tolist() == [[150.0, 0.0], [75.0, 75.0]]
    assert sim.t == 5


def test_lossy_destinations_reach_only_the_receivers():
    s = Scenario(n_steps=10, n_observers=6, n_targets=3, n_vertices=6, update="lossy",
                 update_rate=0.5)  # fmt: skip
    sim = ctograph.Simulation(s, "hold", seed=1)
    before = sim.state.destinations.copy()
    sim.step(destinations=np.full((6, 2), 3.0))
    after = sim.state.destinations
    took = (after == 3.0).all(axis=1)
    assert 0 < took.sum() < 6  # with this seed, some receive and some do not
    assert np.array_equal(after[~took], before[~took])


def test_the_state_view_is_read_only_and_current():
    s = Scenario(n_steps=20, n_observers=3, n_targets=5, n_vertices=8)
    sim = ctograph.Simulation(s, "random", seed=4, record=True)
    sim.step(6)
    v = sim.state
    assert v.step == 6 and v.counts.shape == (6,) and v.plan_index == 2
    assert v.observers.shape == (3, 2) and v.targets.shape == (5, 2)
    assert v.graph is sim.world.graph and v.scenario is s
    with pytest.raises(ValueError, match="read-only"):
        v.observers[0, 0] = 1.0
    seen = v.observers.copy()
    r = sim.run()
    assert np.array_equal(r.counts[:6], v.counts)
    assert np.array_equal(r.observers[6], seen)
    # a view, not a copy: it follows the simulation
    assert np.array_equal(v.observers, r.observers[-1])


def test_step_arguments_and_the_end_of_the_run():
    sim = ctograph.Simulation(Scenario(n_steps=5), "hold", seed=0)
    for bad in (0, -1, 2.5, True):
        with pytest.raises(ConfigError, match="k="):
            sim.step(bad)
    with pytest.raises(ConfigError, match="only 5 steps are left"):
        sim.step(6)
    with pytest.raises(RuntimeError, match="not over"):
        sim.result()
    sim.step(5)
    assert sim.done and sim.next_update is None
    with pytest.raises(RuntimeError, match="over"):
        sim.step()
    assert sim.result().counts.shape == (5,)
    with pytest.raises(ConfigError, match="backend"):
        ctograph.Simulation(Scenario(), "hold", backend="gpu")


def test_a_long_run_reports_its_progress():
    s = Scenario(n_steps=600_000, n_observers=2, n_targets=400, n_vertices=10)
    seen = []
    r = ctograph.Simulation(s, "hold", seed=0).run(progress=lambda done, total: seen.append(done))
    assert r.counts.size == s.n_steps
    assert seen and seen == sorted(seen) and 0 < seen[-1] <= s.n_steps
    fast = []
    ctograph.Simulation(Scenario(n_steps=50), "hold", seed=0).run(
        progress=lambda *a: fast.append(a)
    )
    assert fast == []  # a run of a fraction of a second reports nothing
