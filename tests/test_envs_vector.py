"""The batched vector env and its kernel against single envs and simulations, bit for bit."""

import numba
import numpy as np
import pytest

pytest.importorskip("gymnasium", reason="the environments need the [rl] extra")
pytest.importorskip("pettingzoo", reason="the environments need the [rl] extra")

from gymnasium.vector import SyncVectorEnv  # noqa: E402
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

import ctograph  # noqa: E402
from ctograph import envs  # noqa: E402
from ctograph.envs.worlds import WorldBatch  # noqa: E402
from ctograph.world import World  # noqa: E402

SMALL = ctograph.Scenario(n_steps=22)  # P = 4: an episode of 6 env steps, the last of 2 steps


def _same(a, b) -> bool:
    """Equal values, dtypes and keys, recursively (object arrays element by element)."""
    if isinstance(a, dict):
        return isinstance(b, dict) and set(a) == set(b) and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, tuple | list):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, np.ndarray) and a.dtype == object:
        return all((x is None and y is None) or _same(x, y) for x, y in zip(a, b, strict=True))
    a, b = np.asarray(a), np.asarray(b)
    return a.dtype == b.dtype and np.array_equal(a, b)


@pytest.mark.parametrize("mode", ["NextStep", "SameStep"])
@pytest.mark.parametrize(
    "options",
    [{}, {"observation": "flat", "local": 2}, {"observation": "agents", "actions": "offset"}],
)
def test_vector_env_equals_sync_vector_env_of_single_envs(mode, options):
    scenario = SMALL.replace(update="lossy") if options.get("actions") else SMALL
    b = 3
    vec = envs.VectorCTO(b, scenario, autoreset_mode=mode, **options)
    ref = SyncVectorEnv([lambda: envs.CTOEnv(scenario, **options)] * b, autoreset_mode=mode)
    assert vec.metadata["autoreset_mode"] == ref.metadata["autoreset_mode"]
    assert vec.single_observation_space == ref.single_observation_space
    assert vec.observation_space == ref.observation_space
    assert vec.action_space == ref.action_space
    assert _same(vec.reset(seed=5), ref.reset(seed=5))
    rng = np.random.default_rng(1)
    ended = 0
    for _ in range(2 * scenario.n_steps // envs.env_options(scenario).steps_per_command + 3):
        actions = rng.uniform(-1.0, 1.0, (b, scenario.n_observers, 2)).astype(np.float32)
        got, want = vec.step(actions), ref.step(actions)
        assert _same(got, want)
        ended += int(got[3].sum())
    assert ended >= 2 * b  # two autoresets each, at least


def test_engines_and_threads_give_the_same_numbers():
    scenario = SMALL.replace(n_steps=30)
    runs = []
    most = numba.config.NUMBA_NUM_THREADS
    for engine, threads in (("numba", 1), ("numba", most), ("numpy", 1)):
        vec = envs.VectorCTO(5, scenario, engine=engine, threads=threads)
        obs, _ = vec.reset(seed=[3, 1, 4, 1, 5])
        rng = np.random.default_rng(0)
        trace = [obs]
        for _ in range(12):
            trace.append(vec.step(rng.uniform(-1, 1, (5, 12, 2)).astype(np.float32)))
        runs.append(trace)
    assert _same(runs[0], runs[1]) and _same(runs[0], runs[2])


def test_seeds_are_those_of_simulate():
    vec = envs.VectorCTO(3, SMALL, actions="field")
    _, info = vec.reset(seed=[7, 0, 7])
    assert list(info["seed"]) == [7, 0, 7]
    for b, seed in enumerate((7, 0, 7)):
        np.testing.assert_array_equal(vec.view(b).observers, World.build(SMALL, seed).observers)
    with pytest.raises(ValueError, match="2 seeds given for num_envs=3"):
        vec.reset(seed=[1, 2])


def test_vector_spaces_hold_the_observations():
    vec = envs.VectorCTO(4, SMALL, local=3)
    obs, _ = vec.reset(seed=0)
    assert vec.observation_space.contains(obs)
    assert obs["local"].shape == (4, SMALL.n_observers, 3, 3)
    obs, rewards, terminated, truncated, _ = vec.step(vec.action_space.sample())
    assert vec.observation_space.contains(obs)
    assert rewards.dtype == np.float64 and rewards.shape == (4,)
    assert terminated.dtype == np.bool_ and truncated.dtype == np.bool_


# ----------------------------------------------------- the kernel against simulations
scenarios = st.builds(
    lambda n, m, v, sr, rv, ur, lossy, turns: ctograph.Scenario(
        n_observers=n,
        n_targets=m,
        n_vertices=v,
        sensor_range=sr,
        target_speed=rv,
        update_rate=ur,
        update="lossy" if lossy else "periodic",
        u_turns=turns,
        n_steps=17,
    ),  # fmt: skip
    st.integers(1, 6),
    st.integers(1, 30),
    st.integers(3, 25),
    st.floats(1.0, 60.0),
    st.floats(0.0, 40.0),
    st.floats(0.05, 1.0),
    st.booleans(),
    st.booleans(),
)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scenarios, st.lists(st.integers(0, 10_000), min_size=1, max_size=4), st.integers(0, 99))
def test_batched_kernel_and_its_twin_equal_single_simulations(scenario, seeds, draw):
    """Row b of the batch steps exactly as Simulation(scenario, seed=seeds[b]) given the
    same commands (any of them outside the field), in both engines."""
    s = scenario
    b = len(seeds)
    per_command = 1 if s.update == "lossy" else s.period
    rng = np.random.default_rng(draw)
    batches = []
    for engine in ("numba", "numpy"):
        batch = WorldBatch(s, b, engine)
        for i, seed in enumerate(seeds):
            batch.load(i, World.build(s, seed))
        batches.append(batch)
    sims = [ctograph.Simulation(s, "hold", seed) for seed in seeds]
    commands = [np.zeros((b, s.n_observers, 2)) for _ in batches]
    rewards = [np.zeros(b) for _ in batches]
    active = np.ones(b, dtype=bool)
    while not sims[0].done:
        new = rng.uniform(-0.2, 1.2, (b, s.n_observers, 2)) * [s.width, s.height]
        t0 = sims[0].t
        run = min(per_command, s.n_steps - t0)
        for batch, cmd, rew in zip(batches, commands, rewards, strict=True):
            cmd[:] = new
            batch.step(cmd, active, per_command, rew, n_chunks=2)
        for i, sim in enumerate(sims):
            sim.step(run, destinations=new[i])
            view = sim.state
            for batch, rew in zip(batches, rewards, strict=True):
                w = batch.worlds
                np.testing.assert_array_equal(w.observers[i], view.observers)
                np.testing.assert_array_equal(w.destinations[i], view.destinations)
                np.testing.assert_array_equal(w.target_xy[i], view.targets)
                assert rew[i] == int(view.counts[t0:].sum()) / (run * s.n_targets)
    for i, sim in enumerate(sims):
        result = sim.result()
        for batch in batches:
            np.testing.assert_array_equal(batch.worlds.counts[i], result.counts)
            assert batch.worlds.totals[i] / s.n_steps / s.n_targets == result.rho
