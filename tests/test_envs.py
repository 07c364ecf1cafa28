"""The Gymnasium and PettingZoo environments: API checks, parity with simulate(), bad input."""

import warnings

import numpy as np
import pytest

pytest.importorskip("gymnasium", reason="the environments need the [rl] extra")
pytest.importorskip("pettingzoo", reason="the environments need the [rl] extra")

import gymnasium as gym  # noqa: E402
from gymnasium.utils.env_checker import check_env  # noqa: E402
from pettingzoo.test import api_test, parallel_api_test, parallel_seed_test  # noqa: E402

import ctograph  # noqa: E402
from ctograph import envs  # noqa: E402
from ctograph.constraints import ConfigError  # noqa: E402
from ctograph.controllers import available  # noqa: E402
from ctograph.envs import observe  # noqa: E402
from ctograph.world import World  # noqa: E402

SMALL = ctograph.Scenario(n_steps=48)
LOSSY = SMALL.replace(update="lossy")


def _episode(env, act, seed):
    obs, info = env.reset(seed=seed)
    rewards = []
    while True:
        obs, reward, terminated, truncated, info = env.step(act(env))
        rewards.append(reward)
        assert not terminated
        if truncated:
            return rewards, info


# ------------------------------------------------------------------ Gymnasium checks
@pytest.mark.parametrize(
    "options",
    [
        {},
        {"observation": "flat", "local": 3},
        {"actions": "field"},
        {"actions": "offset", "local": 30},
        {"observation": "agents", "view": "radius", "comm_radius": 20.0},
    ],
)
@pytest.mark.parametrize("scenario", [SMALL, LOSSY], ids=["periodic", "lossy"])
def test_check_env_passes_without_warnings(options, scenario):
    env = envs.CTOEnv(scenario, **options)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env, skip_render_check=True)
    assert [str(w.message) for w in caught] == []


def test_registered_and_made_through_gymnasium():
    env = gym.make(envs.ENV_ID, scenario={"n_steps": 12}, actions="field")
    assert isinstance(env.unwrapped, envs.CTOEnv)
    assert env.unwrapped.scenario == ctograph.Scenario(n_steps=12)
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    vec = gym.make_vec(envs.ENV_ID, num_envs=3, vectorization_mode="vector_entry_point")
    assert isinstance(vec.unwrapped, envs.VectorCTO) and vec.num_envs == 3


def test_spaces_and_dtypes():
    s = SMALL
    n, m = s.n_observers, s.n_targets
    env = envs.CTOEnv(s, local=5)
    obs, _ = env.reset(seed=0)
    assert list(obs) == ["observers", "destinations", "targets", "time", "local"]
    shapes = {"observers": (n, 2), "destinations": (n, 2), "targets": (m, 2), "time": (1,),
              "local": (n, 5, 3)}  # fmt: skip
    for key, shape in shapes.items():
        assert obs[key].shape == shape and obs[key].dtype == np.float32
    assert env.action_space.shape == (n, 2) and env.action_space.dtype == np.float32
    flat = envs.CTOEnv(s, observation="flat", local=5)
    fobs, _ = flat.reset(seed=0)
    assert fobs.dtype == np.float32 and fobs.shape == (4 * n + 2 * m + 1 + 15 * n,)
    np.testing.assert_array_equal(fobs, np.concatenate([v.ravel() for v in obs.values()]))
    field = envs.CTOEnv(s, actions="field")
    assert field.action_space.dtype == np.float64
    np.testing.assert_array_equal(field.action_space.high[0], [s.width, s.height])


def test_reset_gives_the_world_of_simulate():
    s = SMALL
    env = envs.CTOEnv(s)
    obs, info = env.reset(seed=7)
    world = World.build(s, 7)
    scale = np.array([s.width, s.height])
    np.testing.assert_array_equal(obs["observers"], (world.observers / scale).astype(np.float32))
    assert info["seed"] == 7 and env.simulation.world.graph.n_edges == world.graph.n_edges
    # unseeded resets draw the next seeds from the env's own generator: reproducible
    seeds = [env.reset()[1]["seed"] for _ in range(3)]
    env.reset(seed=7)
    assert [env.reset()[1]["seed"] for _ in range(3)] == seeds


# ------------------------------------------------------------------------- parity
@pytest.mark.parametrize("name", available())
@pytest.mark.parametrize("scenario", [SMALL, LOSSY], ids=["periodic", "lossy"])
def test_controller_policy_reproduces_simulate_exactly(name, scenario):
    env = envs.CTOEnv(scenario, actions="field")
    rewards, info = _episode(env, envs.ControllerPolicy(name), seed=3)
    ref = ctograph.simulate(scenario, name, seed=3)
    assert info["rho"] == ref.rho
    np.testing.assert_array_equal(env.simulation.result().counts, ref.counts)
    # the mean reward of an episode is its rho (every env step runs the same steps)
    assert np.mean(rewards) == pytest.approx(ref.rho, abs=1e-12)


@pytest.mark.parametrize("scenario", [SMALL, LOSSY], ids=["periodic", "lossy"])
def test_controller_policy_in_the_parallel_and_vector_envs(scenario):
    for name in ("kmeans", "greedy-predictive"):
        refs = [ctograph.simulate(scenario, name, seed=s) for s in (4, 5, 6)]
        par = envs.parallel_env(scenario, actions="field")
        policy = envs.ControllerPolicy(name)
        par.reset(seed=4)
        while par.agents:
            _, _, _, _, infos = par.step(policy(par))
        assert infos["observer_0"]["rho"] == refs[0].rho
        vec = envs.VectorCTO(3, scenario, actions="field")
        vec.reset(seed=4)
        while True:
            _, _, _, truncated, info = vec.step(policy(vec))
            if truncated.all():
                break
        assert list(info["rho"]) == [r.rho for r in refs]


def test_other_action_modes_follow_a_controller_closely():
    ref = ctograph.simulate(SMALL, "kmeans", seed=2).rho
    for actions in ("unit", "offset"):
        _, info = _episode(envs.CTOEnv(SMALL, actions=actions), envs.ControllerPolicy("kmeans"), 2)
        assert abs(info["rho"] - ref) < 0.05


def test_actions_map_to_destinations():
    s = SMALL
    opts = envs.env_options(s, actions="unit")
    obs = np.full((1, s.n_observers, 2), 10.0)
    a = np.zeros((1, s.n_observers, 2), dtype=np.float32)
    a[0, 0] = [-1.0, 1.0]
    a[0, 1] = [3.0, -7.0]  # clipped to the box
    d = observe.destinations(a, obs, opts)
    np.testing.assert_array_equal(d[0, 0], [0.0, s.height])
    np.testing.assert_array_equal(d[0, 1], [s.width, 0.0])
    np.testing.assert_array_equal(d[0, 2], [s.width / 2, s.height / 2])
    off = envs.env_options(s, actions="offset")
    d = observe.destinations(a, obs, off)
    np.testing.assert_array_equal(d[0, 0], [10.0 - off.reach, 10.0 + off.reach])
    assert off.reach == s.observer_speed * s.period
    field = envs.env_options(s, actions="field")
    dest = np.random.default_rng(0).uniform(-20, 170, (1, s.n_observers, 2))
    back = observe.destinations(observe.to_actions(dest, obs, field), obs, field)
    np.testing.assert_array_equal(back, np.clip(dest, 0.0, [s.width, s.height]))
    with pytest.raises(ValueError, match="finite"):
        observe.destinations(np.full((1, s.n_observers, 2), np.nan), obs, opts)


def _nearest_reference(origins, points, k, scale, radius, self_excluded):
    out = np.zeros((origins.shape[0], k, 3), dtype=np.float32)
    for i, o in enumerate(origins):
        rows = []
        for j, p in enumerate(points):
            if self_excluded and i == j:
                continue
            d = p - o
            d2 = d[0] * d[0] + d[1] * d[1]
            rows.append((d2, j, d))
        rows.sort(key=lambda r: (r[0], r[1]))
        for q, (d2, _, d) in enumerate(rows[:k]):
            if d2 <= radius * radius:
                out[i, q] = [d[0] / scale[0], d[1] / scale[1], 1.0]
    return out


@pytest.mark.parametrize("radius", [np.inf, 25.0])
@pytest.mark.parametrize("self_excluded", [False, True])
def test_nearest_matches_a_plain_loop(radius, self_excluded):
    rng = np.random.default_rng(5)
    origins = rng.uniform(0, 100, (2, 6, 2))
    points = origins.copy() if self_excluded else rng.uniform(0, 100, (2, 9, 2))
    points[0, 1] = points[0, 2]  # a tie, broken by index
    got = observe.nearest(origins, points, 7, (100.0, 50.0), radius, self_excluded)
    for b in range(2):
        ref = _nearest_reference(origins[b], points[b], 7, (100.0, 50.0), radius, self_excluded)
        np.testing.assert_array_equal(got[b], ref)


# ---------------------------------------------------------------------- stepping
def test_episode_length_truncation_and_errors_after_the_end():
    s = ctograph.Scenario(n_steps=10)  # P = 4: env steps of 4, 4 and 2 steps
    env = envs.CTOEnv(s)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(env.action_space.sample())
    env.reset(seed=0)
    ts = []
    for _ in range(3):
        _, _, terminated, truncated, info = env.step(env.action_space.sample())
        ts.append(info["t"])
    assert ts == [4, 8, 10] and truncated and not terminated
    with pytest.raises(RuntimeError, match="over"):
        env.step(env.action_space.sample())
    env.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros((s.n_observers + 1, 2), dtype=np.float32))


def test_render_returns_the_picture():
    env = envs.CTOEnv(ctograph.Scenario(n_steps=8), render_mode="rgb_array")
    env.reset(seed=1)
    first = env.render()
    env.step(env.action_space.sample())
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert frame.shape == first.shape and not np.array_equal(frame, first)
    assert envs.CTOEnv(SMALL).render() is None


# ----------------------------------------------------------------------- PettingZoo
@pytest.mark.parametrize(
    "options",
    [{}, {"view": "radius", "comm_radius": 25.0}, {"reward": "newly_covered", "actions": "field"}],
)
def test_pettingzoo_api(options):
    parallel_api_test(envs.parallel_env(SMALL, **options), num_cycles=60)
    parallel_seed_test(lambda: envs.parallel_env(SMALL, **options), num_cycles=30)


def test_pettingzoo_aec_api():
    api_test(envs.aec_env(SMALL), num_cycles=30)


def test_agent_observations_and_rewards():
    s = SMALL
    par = envs.parallel_env(s, view="radius", comm_radius=40.0, seen_targets=5,
                            seen_observers=3, reward="newly_covered")  # fmt: skip
    obs, _ = par.reset(seed=2)
    space = par.observation_space("observer_0")
    assert space.shape == (5 + 3 * 5 + 3 * 3,) and space.dtype == np.float32
    assert all(space.contains(o) for o in obs.values())
    view = par.view()
    before = ctograph.metric.covered(view.observers, view.targets, s.sensor_range)
    actions = {a: par.action_space(a).sample() for a in par.agents}
    _, rewards, _, _, _ = par.step(actions)
    view = par.view()
    d = view.observers[:, None, :] - view.targets[None, :, :]
    sees = (d**2).sum(axis=2) <= s.sensor_range**2
    expected = (sees & ~before).sum(axis=1) / s.n_targets
    np.testing.assert_allclose([rewards[f"observer_{i}"] for i in range(12)], expected)
    assert par.state().shape == par.state_space.shape


def test_an_agent_left_out_keeps_its_destination():
    par = envs.parallel_env(SMALL, actions="field")
    par.reset(seed=0)
    held = par.view().destinations.copy()
    par.step({"observer_0": np.array([1.0, 2.0])})
    dest = par.view().destinations
    np.testing.assert_array_equal(dest[0], [1.0, 2.0])
    np.testing.assert_array_equal(dest[1:], held[1:])


# ------------------------------------------------------------------- bad arguments
@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda: envs.CTOEnv(actions="polar"), "actions='polar': must be one of 'unit'"),
        (lambda: envs.CTOEnv(local=-1), "local=-1: must be an integer in [0,"),
        (lambda: envs.CTOEnv(observation="image"), "observation='image': must be one of"),
        (lambda: envs.CTOEnv(render_mode="human"), "render_mode='human': must be one of"),
        (lambda: envs.CTOEnv(scenario=3), "scenario=3: must be a ctograph.Scenario"),
        (lambda: envs.CTOEnv(scenario={"n_steps": 0}), "n_steps=0: must be an integer"),
        (lambda: envs.CTOEnv(scenario={"colour": 1}), "unknown key 'colour'"),
        (lambda: envs.CTOEnv(num_envs=2), "num_envs: not an option of this environment"),
        (lambda: envs.parallel_env(comm_radius=0), "comm_radius=0: must be a finite number in (0"),
        (lambda: envs.parallel_env(reward="solo"), "reward='solo': must be one of 'shared'"),
        (lambda: envs.VectorCTO(0), "num_envs=0: must be an integer in [1,"),
        (lambda: envs.VectorCTO(2, autoreset_mode="Disabled"), "autoreset_mode='Disabled'"),
        (lambda: envs.VectorCTO(2, engine="gpu"), "engine='gpu': must be one of numba, numpy"),
        (lambda: envs.VectorCTO(2, threads=0), "threads=0: must be an integer in [1,"),
    ],
)
def test_bad_arguments_are_one_line_errors(make, message):
    with pytest.raises(ConfigError) as err:
        make()
    text = str(err.value)
    assert message in text and "\n" not in text
