"""Invariants over random scenarios (hypothesis)."""

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import ctograph
from ctograph import targets
from ctograph.config import Scenario
from ctograph.world import World

scenarios = st.builds(
    Scenario,
    width=st.floats(20, 300),
    height=st.floats(20, 300),
    n_observers=st.integers(1, 8),
    n_targets=st.integers(1, 20),
    n_vertices=st.integers(3, 30),
    sensor_range=st.floats(0.5, 40),
    target_speed=st.floats(0.0, 6.0),
    update_rate=st.floats(0.01, 1.0),
    update=st.sampled_from(["periodic", "lossy"]),
    n_steps=st.integers(1, 60),
    u_turns=st.booleans(),
)
controllers = st.sampled_from(["hold", "random"])

SETTINGS = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@SETTINGS
@given(scenarios, controllers, st.integers(0, 10_000))
def test_run_invariants(scenario, controller, seed):
    r = ctograph.simulate(scenario, controller, seed, record=True)
    s = scenario
    assert ((r.counts >= 0) & (r.counts <= s.n_targets)).all()
    assert 0.0 <= r.rho <= 1.0
    o = r.observers
    assert (o[..., 0] >= 0).all() and (o[..., 0] <= s.width).all()
    assert (o[..., 1] >= 0).all() and (o[..., 1] <= s.height).all()
    step = np.hypot(*(o[1:] - o[:-1]).transpose(2, 0, 1))
    assert (step <= s.observer_speed + 1e-9).all()
    again = ctograph.simulate(scenario, controller, seed, record=True)
    assert np.array_equal(again.counts, r.counts) and np.array_equal(again.observers, o)


@SETTINGS
@given(scenarios, st.integers(0, 10_000))
def test_targets_stay_on_edges_and_move_exactly_rv(scenario, seed):
    w = World.build(scenario, seed)
    g = w.graph
    state = w.targets.copy()
    for _ in range(min(scenario.n_steps, 25)):
        prev = state.copy()
        targets.advance(g, state, scenario.target_speed, scenario.u_turns, w.streams.branches_key)
        assert ((state.offset >= 0) & (state.offset < state.length)).all()
        for j in range(state.n_targets):
            # the current edge exists and has the recorded length
            slot = g.slot(int(state.prev[j]), int(state.next[j]))
            assert g.lengths[slot] == state.length[j]
        # distance along the graph: rest of the old edge + whole edges passed + new offset
        passes = state.decisions - prev.decisions
        same = passes == 0
        moved = np.where(same, state.offset - prev.offset, np.nan)
        assert np.allclose(moved[same], scenario.target_speed, atol=1e-9)
        for j in np.flatnonzero(passes == 1):
            d = (prev.length[j] - prev.offset[j]) + state.offset[j]
            assert abs(d - scenario.target_speed) < 1e-9
            assert state.prev[j] == prev.next[j]


@SETTINGS
@given(scenarios, st.integers(0, 10_000))
def test_controllers_see_identical_target_trajectories(scenario, seed):
    a = ctograph.simulate(scenario, "hold", seed=seed, record=True)
    b = ctograph.simulate(scenario, "random", seed=seed, record=True)
    assert np.array_equal(a.targets, b.targets)
