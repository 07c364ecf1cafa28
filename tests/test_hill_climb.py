"""The hill climbing controllers hc, hch, hchp (docs/model.md §6.5-§6.7)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.distance import pdist

import ctograph
from ctograph import Scenario, metric, prediction
from ctograph.constraints import ConfigError
from ctograph.controllers import ControllerSpec, StateView, make
from ctograph.controllers.hill_climb import DEFAULT_HORIZON, perturb_np
from ctograph.targets import positions
from ctograph.world import World

KEY = 0x1234_5678_9ABC_DEF0


def _world(n, m, seed=0, **fields):
    s = Scenario(n_observers=n, n_targets=m, n_vertices=12, **fields)
    return World.build(s, seed)


def _plan(alg, world, obs, dest, call=0, backend="numba", targets=None, **params):
    """One planning call of ``alg`` in ``world`` with the given observers and destinations."""
    s = world.scenario
    ts = world.targets if targets is None else targets
    ctrl = make(alg, **params)
    ctrl.backend = backend
    tx = positions(world.graph, ts)
    view = StateView(
        0, call, obs, dest, tx, ts.prev, ts.next, ts.offset, ts.length, np.zeros(0, np.int64),
        world.graph, s,
        np.random.default_rng(0), KEY,
    )  # fmt: skip
    ctrl.reset(view)
    return ctrl.plan(view), tx


def _candidates(world, base, call, n_candidates=100, delta=10.0, single=False):
    s = world.scenario
    return perturb_np(base, n_candidates, delta, single, KEY, call, s.width, s.height)


def _spread(c):
    return pdist(c).sum() if c.shape[0] > 1 else 0.0


def _state(seed, n, m):
    """A random world and observers: clustered near the targets, so that scores vary."""
    world = _world(n, m, seed)
    rng = np.random.default_rng(seed)
    tx = positions(world.graph, world.targets)
    obs = np.clip(tx[rng.integers(0, m, n)] + rng.normal(0, 12, (n, 2)), 0, 150)
    dest = np.clip(obs + rng.uniform(-20, 20, (n, 2)), 0, 150)
    return world, obs, dest


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(1, 6), m=st.integers(1, 10),
       call=st.integers(0, 50))  # fmt: skip
def test_hc_moves_only_to_the_first_best_strictly_better_candidate(seed, n, m, call):
    world, obs, dest = _state(seed, n, m)
    out, tx = _plan("hc", world, obs, dest, call)
    cands = _candidates(world, obs, call)
    scores = np.array([metric.count_np(c, tx, 15.0) for c in cands])
    s0 = metric.count_np(obs, tx, 15.0)
    if scores.max() > s0:
        assert np.array_equal(out, cands[np.argmax(scores)])
    else:  # ties (and worse) never move hc
        assert np.array_equal(out, dest)


def test_hc_never_takes_a_tie_and_hch_takes_a_wider_one():
    # every target at one spot, the observers in the far corner: every candidate ties at 0
    world = _world(3, 4)
    ts = world.targets.copy()
    for a in (ts.prev, ts.next, ts.offset, ts.length):
        a[:] = a[0]
    spot = positions(world.graph, ts)[0]
    corner = np.where(spot < 75.0, 145.0, 5.0)
    obs = corner + np.array([[0.0, 0.0], [0.0, 0.0], [1.0, 0.0]])
    dest = obs.copy()
    hc, tx = _plan("hc", world, obs, dest, 3, targets=ts)
    assert metric.count_np(obs, tx, 15.0) == 0
    assert np.array_equal(hc, dest)
    hch, _ = _plan("hch", world, obs, dest, 3, targets=ts)
    cands = _candidates(world, obs, 3)
    assert all(metric.count_np(c, tx, 15.0) == 0 for c in cands)
    spreads = np.array([_spread(c) for c in cands])
    assert np.array_equal(hch, cands[np.argmax(spreads)])
    assert _spread(hch) > _spread(obs)


def test_hch_stays_on_a_tie_when_no_candidate_spreads_more():
    # observers in opposite corners: clipped candidates can at best equal their spread
    for seed in range(50):
        world = _world(2, 6, seed)
        tx = positions(world.graph, world.targets)
        centre = [j for j in range(6) if (np.minimum(tx[j], 150 - tx[j]) > 40).all()]
        if centre:
            break
    ts = world.targets.copy()
    for a in (ts.prev, ts.next, ts.offset, ts.length):
        a[:] = a[centre[0]]  # every target at one spot, far from both corners
    obs = np.array([[0.0, 0.0], [150.0, 150.0]])
    dest = np.array([[10.0, 20.0], [30.0, 40.0]])
    for call in range(5):
        cands = _candidates(world, obs, call)
        assert max(_spread(c) for c in cands) == _spread(obs)  # some candidates equal it
        out, tx = _plan("hch", world, obs, dest, call, targets=ts)
        assert metric.count_np(obs, tx, 15.0) == 0
        assert np.array_equal(out, dest)


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(1, 6), m=st.integers(1, 10),
       call=st.integers(0, 50))  # fmt: skip
def test_hch_moves_on_a_tie_only_when_the_spread_grows(seed, n, m, call):
    world, obs, dest = _state(seed, n, m)
    out, tx = _plan("hch", world, obs, dest, call)
    cands = _candidates(world, obs, call)
    scores = np.array([metric.count_np(c, tx, 15.0) for c in cands])
    s0 = metric.count_np(obs, tx, 15.0)
    if scores.max() > s0:
        assert np.array_equal(out, cands[np.argmax(scores)])
        return
    tied = np.flatnonzero(scores == s0)
    spreads = np.array([_spread(cands[i]) for i in tied])
    if tied.size and spreads.max() > _spread(obs) + 1e-9:
        assert np.array_equal(out, cands[tied[np.argmax(spreads)]])
    elif tied.size and spreads.max() < _spread(obs) - 1e-9:
        assert np.array_equal(out, dest)
    if not np.array_equal(out, dest):  # whatever happened: a move is a tie that spreads
        assert metric.count_np(out, tx, 15.0) == s0 and _spread(out) > _spread(obs)


@pytest.mark.parametrize("perturb", ["joint", "single"])
@pytest.mark.parametrize("origin", ["positions", "destinations"])
def test_hchp_with_horizon_zero_is_hch(perturb, origin):
    p = {"perturb": perturb, "origin": origin}
    for seed in range(15):
        world, obs, dest = _state(seed, 5, 9)
        a, _ = _plan("hch", world, obs, dest, seed, **p)
        b, _ = _plan("hchp", world, obs, dest, seed, horizon=0, **p)
        assert np.array_equal(a, b)
    s = Scenario(n_steps=120, update="lossy", update_rate=0.5, u_turns=False)
    r1 = ctograph.simulate(s, ControllerSpec("hch", p), seed=3)
    r2 = ctograph.simulate(s, ControllerSpec("hchp", {"horizon": 0, **p}), seed=3)
    assert np.array_equal(r1.counts, r2.counts)


def test_hchp_scores_against_the_graph_prediction():
    for seed in range(12):
        world, obs, dest = _state(seed, 4, 8)
        h = 12
        out, _ = _plan("hchp", world, obs, dest, seed, horizon=h, max_paths=8)
        pred = prediction.predict(world.graph, world.targets, 0.5, h, True, 8, backend="numpy")

        def expected(c, pred=pred):
            total = 0.0
            for j in range(pred.n_targets):
                pts, prob = pred.points(j)
                total += sum(
                    p for x, p in zip(pts, prob, strict=True) if metric.count_np(c, x[None], 15.0)
                )
            return total

        cands = _candidates(world, obs, seed)
        scores = np.array([expected(c) for c in cands])
        s0 = expected(obs)
        if scores.max() > s0 + 1e-9:
            best = np.flatnonzero(scores >= scores.max() - 1e-9)
            assert any(np.array_equal(out, cands[i]) for i in best)
        elif (np.abs(scores - s0) > 1e-9).all():  # every candidate worse: no move
            assert np.array_equal(out, dest)


def test_single_perturbation_moves_one_observer_round_robin():
    world, obs, _ = _state(1, 4, 8)
    cands = _candidates(world, obs, 7, n_candidates=9, single=True)
    joint = _candidates(world, obs, 7, n_candidates=9)
    for i, c in enumerate(cands):
        moved = np.flatnonzero((c != obs).any(axis=1))
        assert set(moved) <= {i % 4}
        assert np.array_equal(c[i % 4], joint[i, i % 4])  # the same draw as the joint candidate
    for seed in range(10):
        world, obs, dest = _state(seed, 4, 8)
        out, _ = _plan("hch", world, obs, dest, seed, perturb="single")
        if not np.array_equal(out, dest):
            assert ((out != obs).any(axis=1)).sum() <= 1


def test_destination_origin_perturbs_the_destinations():
    for seed in range(10):
        world, obs, dest = _state(seed, 4, 8)
        out, tx = _plan("hc", world, obs, dest, seed, origin="destinations")
        cands = _candidates(world, dest, seed)
        scores = np.array([metric.count_np(c, tx, 15.0) for c in cands])
        if scores.max() > metric.count_np(dest, tx, 15.0):
            assert np.array_equal(out, cands[np.argmax(scores)])
        else:
            assert np.array_equal(out, dest)


@pytest.mark.parametrize(
    ("alg", "params"),
    [
        ("hc", {}),
        ("hch", {"perturb": "single"}),
        ("hch", {"origin": "destinations", "delta": 25.0, "n_candidates": 7}),
        ("hchp", {}),
        ("hchp", {"horizon": 30, "max_paths": 3}),
        ("hchp", {"horizon": -1, "origin": "destinations", "perturb": "single"}),
    ],
)
def test_compiled_and_numpy_twins_agree(alg, params):
    for seed in range(8):
        world, obs, dest = _state(seed, 6, 10)
        a, _ = _plan(alg, world, obs, dest, seed, "numba", **params)
        b, _ = _plan(alg, world, obs, dest, seed, "numpy", **params)
        assert np.array_equal(a, b)


def test_horizon_minus_one_is_the_update_period():
    s = Scenario(update_rate=0.1)
    ctrl = make("hchp", horizon=-1)
    assert ctrl.params_record(s).horizon == s.period == 10
    assert make("hchp").params_record(s).horizon == DEFAULT_HORIZON


@pytest.mark.parametrize(
    ("alg", "params"),
    [
        ("hc", {"n_candidates": 0}),
        ("hc", {"delta": 0.0}),
        ("hc", {"delta": -1.0}),
        ("hch", {"perturb": "some"}),
        ("hch", {"origin": "targets"}),
        ("hchp", {"horizon": -2}),
        ("hchp", {"horizon": 1.5}),
        ("hchp", {"max_paths": 0}),
        ("hc", {"horizon": 3}),
    ],
)
def test_bad_parameters_are_refused(alg, params):
    with pytest.raises(ConfigError):
        ControllerSpec(alg, params)


def test_parameters_are_set_through_the_scenario():
    s = ControllerSpec("hchp", {"horizon": 3, "n_candidates": 20})
    assert s.params == {
        "n_candidates": 20,
        "delta": 10.0,
        "perturb": "joint",
        "origin": "positions",
        "horizon": 3,
        "max_paths": 64,
        "predictor": "uniform",
    }
    assert ctograph.simulate(Scenario(n_steps=20), s, seed=0).n_plans == 5


def test_hchp_with_still_targets_is_hch_on_every_backend():
    # RV = 0: the prediction is where the targets are, whatever the horizon
    s = Scenario(n_steps=40, n_observers=4, n_targets=6, n_vertices=10, target_speed=0.0)
    hch = ctograph.simulate(s, "hch", seed=2)
    for backend in ("compiled", "numba", "numpy"):
        r = ctograph.simulate(s, ControllerSpec("hchp", {"horizon": 7}), 2, backend=backend)
        assert np.array_equal(r.counts, hch.counts)
