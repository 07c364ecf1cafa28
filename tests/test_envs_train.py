"""examples/train_ppo.py: its arguments, its evaluation loop and its statistics without torch,
and a smoke run of training where the [train] extra (torch, Stable-Baselines3) is installed."""

import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("gymnasium", reason="the environments need the [rl] extra")
pytest.importorskip("pettingzoo", reason="the environments need the [rl] extra")

import ctograph  # noqa: E402
from ctograph.envs import env_options, observe  # noqa: E402

SCRIPT = Path(__file__).resolve().parents[1] / "examples" / "train_ppo.py"


@pytest.fixture(scope="module")
def script():
    spec = importlib.util.spec_from_file_location("train_ppo", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_arguments(script):
    args = script.parse_args(["train", "--out", "run", "--timesteps", "500", "--worlds", "2"])
    assert (args.command, args.timesteps, args.worlds, args.out) == ("train", 500, 2, Path("run"))
    assert script.parse_args(["evaluate", "--policy", "random"]).seeds == 20
    for bad in (["train", "--out", "x", "--worlds", "0"], ["evaluate"], ["fly"]):
        with pytest.raises(SystemExit) as exit_:
            script.parse_args(bad)
        assert exit_.value.code == 2


def test_evaluation_loop_is_the_simulation_of_its_actions(script):
    """rho per seed from the batched evaluation equals single simulations of the same actions."""
    world = ctograph.Scenario(n_steps=30)
    taken = []
    random = script.random_policy(seed=3)

    def act(obs):
        a = random(obs)
        taken.append(a)
        return a

    seeds = (0, 1, 2)
    rho = script.evaluate(act, seeds, world)
    opts = env_options(world, **script.ENV_OPTIONS)
    for b, seed in enumerate(seeds):
        sim = ctograph.Simulation(world, "hold", seed)
        for a in taken:
            view = sim.state
            dest = observe.destinations(a[b][None], view.observers[None], opts)[0]
            sim.step(min(opts.steps_per_command, world.n_steps - sim.t), destinations=dest)
        assert sim.done and sim.result().rho == rho[b]


def test_paired_interval(script):
    from scipy import stats

    a = np.array([0.5, 0.6, 0.7, 0.65])
    b = np.array([0.4, 0.55, 0.5, 0.6])
    mean, lo, hi = script.paired(a, b)
    d = a - b
    half = stats.t.ppf(0.975, 3) * d.std(ddof=1) / 2.0
    assert mean == pytest.approx(d.mean()) and (lo, hi) == pytest.approx((mean - half, mean + half))


def test_random_policy_evaluates_from_the_command_line(script, capsys, tmp_path):
    out = tmp_path / "rho.json"
    assert script.main(["evaluate", "--policy", "random", "--seeds", "2", "--n-steps-world",
                        "12", "--json", str(out)]) == 0  # fmt: skip
    assert "over seeds 0..1" in capsys.readouterr().out
    rho = json.loads(out.read_text())
    assert len(rho) == 2 and all(0.0 <= r <= 1.0 for r in rho)


def test_training_smoke(script, tmp_path):
    pytest.importorskip("torch", reason="training needs the [train] extra (torch)")
    pytest.importorskip("stable_baselines3", reason="training needs the [train] extra")
    out = tmp_path / "run"
    script.main(["train", "--timesteps", "600", "--worlds", "2", "--n-steps", "16",
                 "--batch-size", "64", "--epochs", "1", "--hidden", "8", "--n-steps-world",
                 "40", "--out", str(out)])  # fmt: skip
    assert all((out / f).is_file() for f in ("policy.zip", "best.zip", "config.json", "curve.csv"))
    policy = script.sb3_policy(out / "policy.zip")
    rho = script.evaluate(policy, (0, 1), ctograph.Scenario(n_steps=20))
    assert rho.shape == (2,) and ((0 <= rho) & (rho <= 1)).all()
