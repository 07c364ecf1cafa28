"""What every built-in controller promises: well-formed plans, and the same run on every backend."""

import numpy as np
import pytest

import ctograph
from ctograph import Scenario
from ctograph.controllers import ControllerSpec, StateView, available, get, make
from ctograph.controllers.compiled import CompiledController
from ctograph.targets import positions
from ctograph.world import World

MINE = ("kmeans", "kmeans-mason", "hc", "hch", "hchp")
COMPILED = tuple(name for name in available() if issubclass(get(name), CompiledController))


def test_the_paper_controllers_are_registered():
    assert set(MINE) <= set(COMPILED)


def _view(world, scenario, obs, dest, ts, call=0):
    tx = positions(world.graph, ts)
    return StateView(
        0, call, obs, dest, tx, ts.prev, ts.next, ts.offset, ts.length, np.zeros(0, np.int64),
        world.graph, scenario, np.random.default_rng(0), world.streams.controller_key,
    )  # fmt: skip


def _degenerate(kind, seed):
    """(world, observers, destinations, target state) of a degenerate case."""
    n, m = {"one-spot": (6, 10), "more-observers": (9, 3), "one-target": (4, 1)}[kind]
    world = World.build(Scenario(n_observers=n, n_targets=m, n_vertices=8), seed)
    ts = world.targets.copy()
    rng = np.random.default_rng(seed)
    if kind == "one-spot":  # every target at the same point
        for a in (ts.prev, ts.next, ts.offset, ts.length):
            a[:] = a[0]
    obs = rng.uniform(0, 150, (n, 2))
    if seed % 2:  # observers on the field's corners and edges too
        obs[: n // 2] = rng.choice([0.0, 150.0], (n // 2, 2))
    dest = obs.copy() if seed % 3 == 0 else rng.uniform(0, 150, (n, 2))
    return world, obs, dest, ts


@pytest.mark.parametrize("name", MINE)
@pytest.mark.parametrize("kind", ["one-spot", "more-observers", "one-target"])
def test_plans_are_finite_and_inside_the_field_on_degenerate_inputs(name, kind):
    for seed in range(4):
        world, obs, dest, ts = _degenerate(kind, seed)
        n = obs.shape[0]
        scenario = world.scenario
        outs = []
        for backend in ("numba", "numpy"):
            ctrl = make(name)
            ctrl.backend = backend
            view = _view(world, scenario, obs, dest, ts, call=seed)
            ctrl.reset(view)
            out = ctrl.plan(view)
            assert out.shape == (n, 2) and np.isfinite(out).all()
            assert (out >= 0).all() and (out[:, 0] <= 150).all() and (out[:, 1] <= 150).all()
            outs.append(out)
        assert np.array_equal(*outs)


@pytest.mark.parametrize("name", MINE)
def test_twins_agree_over_many_random_states(name):
    rng = np.random.default_rng(7)
    for trial in range(12):
        n, m = int(rng.integers(1, 9)), int(rng.integers(1, 14))
        world = World.build(
            Scenario(n_observers=n, n_targets=m, n_vertices=10, u_turns=bool(trial % 2)), trial
        )
        obs = rng.uniform(0, 150, (n, 2))
        dest = rng.uniform(0, 150, (n, 2))
        scenario = world.scenario
        outs = []
        for backend in ("numba", "numpy"):
            ctrl = make(name)
            ctrl.backend = backend
            view = _view(world, scenario, obs, dest, world.targets, call=trial)
            ctrl.reset(view)
            outs.append(ctrl.plan(view))
        assert np.array_equal(*outs)


SCENARIOS = {
    "periodic": Scenario(n_steps=48, n_observers=5, n_targets=9, n_vertices=15),
    "lossy-no-u-turns": Scenario(
        n_steps=32,
        n_observers=4,
        n_targets=7,
        n_vertices=12,
        update="lossy",
        update_rate=0.5,
        u_turns=False,
    ),
    "every-step-fast": Scenario(
        n_steps=24, n_observers=6, n_targets=8, n_vertices=10, update_rate=1.0, target_speed=0.9
    ),
}


@pytest.mark.parametrize("name", COMPILED)
@pytest.mark.parametrize("which", sorted(SCENARIOS))
@pytest.mark.parametrize("seed", [0, 11])
def test_every_backend_gives_the_same_run(name, which, seed):
    s = SCENARIOS[which]
    runs = [ctograph.simulate(s, name, seed, backend=b) for b in ("compiled", "numba", "numpy")]
    for r in runs[1:]:
        assert np.array_equal(r.counts, runs[0].counts)
        assert r.n_plans == runs[0].n_plans


def test_the_controllers_see_the_same_world():
    # the same seed: identical graph, start and target trajectories, whatever the controller
    s = Scenario(n_steps=30, n_observers=3, n_targets=5, n_vertices=10)
    a = ctograph.simulate(s, "kmeans", seed=4, record=True)
    b = ctograph.simulate(s, "hchp", seed=4, record=True)
    assert np.array_equal(a.targets, b.targets) and np.array_equal(a.observers[0], b.observers[0])


@pytest.mark.parametrize("name", MINE)
def test_params_are_documented_and_defaults_valid(name):
    cls = get(name)
    for key, p in cls.PARAMS.items():
        assert p.doc, f"{name}.{key} has no doc"
    assert ControllerSpec(name).params == {k: p.default for k, p in cls.PARAMS.items()}
    assert repr(make(name)).startswith(cls.__name__)
