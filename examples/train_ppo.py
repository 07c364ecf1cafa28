"""Train one PPO policy shared by all observers, and evaluate it (extra ``[train]``; docs/rl.md).

Every observer of every world is one sample of the same policy (parameter
sharing): it sees itself, its nearest targets and its nearest other
observers within a communication radius (``observation="agents"``,
``view="radius"``) and commands an offset from where it is
(``actions="offset"``); the reward is the world's shared one, the mean
fraction of targets observed. The B worlds step in one compiled call
(:class:`ctograph.envs.VectorCTO`), seen by Stable-Baselines3 as B x N
environments.

Usage::

    python examples/train_ppo.py train --timesteps 20000000 --out runs/ppo
    python examples/train_ppo.py evaluate --policy runs/ppo/policy.zip
    python examples/train_ppo.py evaluate --policy random
    python examples/train_ppo.py report --run runs/ppo --figure docs/rl-learning-curve.png

``evaluate`` runs the 20 seeds of Table 1 (0..19) at the base configuration
and needs no torch for ``--policy random``.
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
import time
from pathlib import Path

import numpy as np

import ctograph
from ctograph.envs import VectorCTO

#: What an observer sees and how it acts: shared by training and evaluation.
ENV_OPTIONS = {
    "observation": "agents",
    "actions": "offset",
    "view": "radius",
    "comm_radius": 60.0,
    "seen_targets": 10,
    "seen_observers": 4,
}
#: The seeds of Table 1 (docs/results.md).
EVAL_SEEDS = tuple(range(20))
#: Training worlds start from these seeds on, apart from the evaluation seeds.
TRAIN_SEED = 1000
BASELINES = ("random", "hold", "kmeans", "hchp", "greedy-predictive")


# ------------------------------------------------------------------ arguments
def parse_args(argv=None) -> argparse.Namespace:
    """The command line: ``train``, ``evaluate`` or ``report``."""
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = p.add_subparsers(dest="command", required=True)
    t = sub.add_parser("train", help="train a shared PPO policy")
    t.add_argument("--timesteps", type=int, default=20_000_000, help="agent steps (N per env step)")
    t.add_argument("--worlds", type=int, default=16, help="B, worlds stepped together")
    t.add_argument("--n-steps", type=int, default=64, help="env steps per rollout and world")
    t.add_argument("--batch-size", type=int, default=2048)
    t.add_argument("--epochs", type=int, default=4)
    t.add_argument("--lr", type=float, default=3e-4)
    t.add_argument("--lr-schedule", choices=("constant", "linear"), default="linear",
                   help="linear: decay to 0 over --timesteps")  # fmt: skip
    t.add_argument("--best-window", type=int, default=4,
                   help="save best.zip on the mean rho of this many last curve rows")  # fmt: skip
    t.add_argument("--gamma", type=float, default=0.95)
    t.add_argument("--hidden", type=int, default=128, help="units of the two hidden layers")
    t.add_argument("--seed", type=int, default=0)
    t.add_argument("--minutes", type=float, default=60.0, help="stop after this wall time")
    t.add_argument("--n-steps-world", type=int, default=None, help="T of the training worlds")
    t.add_argument("--out", type=Path, required=True, help="directory for policy.zip, curve.csv")
    e = sub.add_parser("evaluate", help="rho on the seeds of Table 1")
    e.add_argument("--policy", required=True, help="a policy.zip, or 'random'")
    e.add_argument("--sampled", action="store_true", help="draw actions as in training")
    e.add_argument("--seeds", type=int, default=len(EVAL_SEEDS), help="seeds 0..n-1")
    e.add_argument("--n-steps-world", type=int, default=None, help="T (default: the model's)")
    e.add_argument("--json", type=Path, default=None, help="write rho per seed here")
    r = sub.add_parser("report", help="paired intervals against the baselines, and the figure")
    r.add_argument("--run", type=Path, required=True, help="a training run's directory")
    r.add_argument("--figure", type=Path, required=True, help="the learning curve, PNG")
    r.add_argument("--baselines", type=Path, default=None, help="cached rho per seed (JSON)")
    r.add_argument("--label", default="PPO, this run", help="the run's curve in the figure")
    r.add_argument("--compare", action="append", default=[], metavar="LABEL=CURVE.csv",
                   help="another run's curve.csv drawn beside it")  # fmt: skip
    args = p.parse_args(argv)
    names = ("timesteps", "worlds", "n_steps", "batch_size", "epochs", "hidden", "seeds",
             "best_window")  # fmt: skip
    for name in names:
        value = getattr(args, name, None)
        if value is not None and value < 1:
            p.error(f"--{name.replace('_', '-')}={value}: must be >= 1")
    return args


def scenario(n_steps: int | None = None) -> ctograph.Scenario:
    """The base configuration (the model's defaults), with T changed if asked."""
    return ctograph.Scenario() if n_steps is None else ctograph.Scenario(n_steps=n_steps)


# ----------------------------------------------------------------- evaluation
def evaluate(act, seeds, world: ctograph.Scenario) -> np.ndarray:
    """rho of one episode per seed, all seeds stepped together.

    ``act`` maps the (B, N, D) observations to (B, N, 2) actions. World b is
    the world of ``simulate(world, seed=seeds[b])``.
    """
    vec = VectorCTO(len(seeds), world, **ENV_OPTIONS)
    obs, _ = vec.reset(seed=list(seeds))
    while True:
        obs, _, _, truncated, info = vec.step(act(obs))
        if truncated.all():  # every world has the same T
            return np.array(info["rho"])


def random_policy(seed: int = 0):
    """Uniform actions in [-1, 1]^2 for every observer."""
    rng = np.random.default_rng(seed)
    return lambda obs: rng.uniform(-1.0, 1.0, size=(*obs.shape[:2], 2)).astype(np.float32)


def sb3_policy(path: Path, sampled: bool = False, seed: int = 0):
    """The trained policy: its mean action, or (``sampled``) actions drawn as in training.

    Sampled actions come from torch's generator, seeded with ``seed`` here, so an
    evaluation is fixed by (policy, seeds, ``seed``).
    """
    import torch
    from stable_baselines3 import PPO

    model = PPO.load(str(path), device="cpu")
    torch.manual_seed(seed)

    def act(obs):
        b, n, d = obs.shape
        action, _ = model.predict(obs.reshape(b * n, d), deterministic=not sampled)
        return action.reshape(b, n, 2)

    return act


def baseline_rhos(seeds, world) -> dict[str, list[float]]:
    """rho per seed of each baseline controller, as ``simulate`` gives it."""
    return {name: [ctograph.simulate(world, name, s).rho for s in seeds] for name in BASELINES}


def paired(a, b, level: float = 0.95) -> tuple[float, float, float]:
    """Mean of ``a - b`` and its two-sided ``level`` t interval (paired by seed)."""
    from scipy import stats

    d = np.asarray(a, dtype=float) - np.asarray(b, dtype=float)
    mean = float(d.mean())
    half = float(stats.t.ppf(0.5 + level / 2, d.size - 1) * d.std(ddof=1) / np.sqrt(d.size))
    return mean, mean - half, mean + half


# ------------------------------------------------------------------- training
def agent_vec_env(vec: VectorCTO):
    """``vec`` as a Stable-Baselines3 ``VecEnv`` of its B x N observer agents."""
    from gymnasium import spaces
    from stable_baselines3.common.vec_env import VecEnv

    b, n = vec.num_envs, vec.scenario.n_observers
    one = vec.single_observation_space

    class AgentVecEnv(VecEnv):
        def __init__(self):
            obs_space = spaces.Box(one.low[0], one.high[0], dtype=np.float32)
            act_space = spaces.Box(-1.0, 1.0, (2,), dtype=np.float32)
            super().__init__(b * n, obs_space, act_space)
            self._actions = None

        def reset(self):
            seed = self._seeds[0]
            obs, _ = vec.reset(seed=TRAIN_SEED if seed is None else TRAIN_SEED + seed)
            self._reset_seeds()
            return obs.reshape(b * n, -1)

        def step_async(self, actions):
            self._actions = np.asarray(actions).reshape(b, n, 2)

        def step_wait(self):
            obs, reward, terminated, truncated, info = vec.step(self._actions)
            infos = [{} for _ in range(b * n)]
            for w in np.flatnonzero(truncated):
                final = info["final_obs"][w]
                rho = float(info["final_info"]["rho"][w])
                for i in range(n):
                    infos[w * n + i] = {"terminal_observation": final[i],
                                        "TimeLimit.truncated": True, "rho": rho}  # fmt: skip
            done = np.repeat(terminated | truncated, n)
            return obs.reshape(b * n, -1), np.repeat(reward, n).astype(np.float32), done, infos

        def close(self):
            pass

        def get_attr(self, attr_name, indices=None):
            return [getattr(vec, attr_name)] * len(self._get_indices(indices))

        def set_attr(self, attr_name, value, indices=None):
            setattr(vec, attr_name, value)

        def env_method(self, method_name, *args, indices=None, **kwargs):
            return [getattr(vec, method_name)(*args, **kwargs)]

        def env_is_wrapped(self, wrapper_class, indices=None):
            return [False] * len(self._get_indices(indices))

    return AgentVecEnv()


def train(args) -> Path:
    """Train, writing ``policy.zip``, ``best.zip``, ``curve.csv`` and ``config.json``.

    ``policy.zip`` is the policy at the end; ``best.zip`` the one after the
    rollout with the best mean rho over the last ``--best-window`` curve rows,
    which are episodes of the training worlds (seeds from :data:`TRAIN_SEED`
    on), never the evaluation seeds.
    """
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback

    torch.set_num_threads(1)
    out = args.out
    out.mkdir(parents=True, exist_ok=True)
    world = scenario(args.n_steps_world)
    vec = VectorCTO(args.worlds, world, autoreset_mode="SameStep", **ENV_OPTIONS)
    env = agent_vec_env(vec)
    n = world.n_observers
    started = time.perf_counter()
    rows = []
    best = {"rho": -1.0, "agent_steps": 0}

    class Curve(BaseCallback):
        """The rho of the episodes ended in each rollout, and a wall-clock stop."""

        def __init__(self):
            super().__init__()
            self.ended = []

        def _on_step(self) -> bool:
            for i, info in enumerate(self.locals["infos"]):
                if "rho" in info and i % n == 0:
                    self.ended.append(info["rho"])
            return time.perf_counter() - started < 60.0 * args.minutes

        def _on_rollout_end(self) -> None:
            if self.ended:
                row = (self.num_timesteps, time.perf_counter() - started,
                       float(np.mean(self.ended)), len(self.ended))  # fmt: skip
                rows.append(row)
                write_curve(out / "curve.csv", rows)
                print(f"{row[0]:>11,} agent steps  {row[1]:7.0f} s  rho {row[2]:.4f} "
                      f"({row[3]} episodes)", flush=True)  # fmt: skip
                self.ended = []
                recent = float(np.mean([r[2] for r in rows[-args.best_window :]]))
                if len(rows) >= args.best_window and recent > best["rho"]:
                    best.update(rho=recent, agent_steps=self.num_timesteps)
                    self.model.save(str(out / "best.zip"))

    model = PPO(
        "MlpPolicy", env, n_steps=args.n_steps, batch_size=args.batch_size,
        n_epochs=args.epochs, learning_rate=learning_rate(args), gamma=args.gamma, gae_lambda=0.95,
        policy_kwargs={"net_arch": [args.hidden, args.hidden], "log_std_init": -0.5},
        seed=args.seed, device="cpu", verbose=0,
    )  # fmt: skip
    model.learn(total_timesteps=args.timesteps, callback=Curve())
    model.save(str(out / "policy.zip"))
    write_curve(out / "curve.csv", rows)
    config = {k: (str(v) if isinstance(v, Path) else v) for k, v in vars(args).items()}
    if not (out / "best.zip").is_file():
        model.save(str(out / "best.zip"))
    config.update(env=ENV_OPTIONS, seconds=time.perf_counter() - started, best=best,
                  agent_steps=int(model.num_timesteps), torch=torch.__version__)  # fmt: skip
    (out / "config.json").write_text(json.dumps(config, indent=2) + "\n")
    return out / "policy.zip"


def write_curve(path: Path, rows) -> None:
    """The learning curve so far: agent steps, seconds, mean rho, episodes per row."""
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["agent_steps", "seconds", "rho", "episodes"])
        w.writerows(rows)


def learning_rate(args):
    """The learning rate, or SB3's schedule of it (a function of the progress left, 1 -> 0)."""
    if args.lr_schedule == "constant":
        return args.lr
    return lambda progress_left: args.lr * progress_left


# --------------------------------------------------------------------- report
def report(args) -> str:
    """Markdown: rho of the policy and the baselines, paired 95 % intervals; the figure."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    world = scenario()
    policies = {  # name: (file, sampled)
        "best, sampled": ("best.zip", True),
        "final, sampled": ("policy.zip", True),
        "best, mean action": ("best.zip", False),
        "final, mean action": ("policy.zip", False),
    }
    ppo = {
        k: evaluate(sb3_policy(args.run / f, sampled), EVAL_SEEDS, world)
        for k, (f, sampled) in policies.items()
    }
    if args.baselines is not None and args.baselines.is_file():
        base = json.loads(args.baselines.read_text())
    else:
        base = baseline_rhos(EVAL_SEEDS, world)
        if args.baselines is not None:
            args.baselines.write_text(json.dumps(base) + "\n")
    paired_with = ("best, sampled", "final, sampled")
    lines = [
        "| controller | mean rho | "
        + " | ".join(f"PPO {k} - it [95 % interval]" for k in paired_with)
        + " |",
        "|---|---|---|---|",
    ]
    for name, rho in ppo.items():
        lines.append(f"| PPO, {name} | {rho.mean():.4f} | | |")
    for name in BASELINES:
        cells = []
        for which in paired_with:
            d, lo, hi = paired(ppo[which], base[name])
            cells.append(f"{d:+.4f} [{lo:+.4f}, {hi:+.4f}]")
        lines.append(f"| {name} | {np.mean(base[name]):.4f} | {cells[0]} | {cells[1]} |")
    curves = [(args.label, args.run / "curve.csv")]
    for item in args.compare:
        label, sep, path = item.partition("=")
        if not sep:
            raise SystemExit(f"--compare={item!r}: must be LABEL=CURVE.csv")
        curves.append((label, Path(path)))
    fig, ax = plt.subplots(figsize=(6.4, 4.0), dpi=120)
    for label, path in curves:
        with open(path) as f:
            rows = list(csv.DictReader(f))
        x = np.array([float(r["agent_steps"]) for r in rows]) / world.n_observers
        y = np.array([float(r["rho"]) for r in rows])
        ax.plot(x * steps_per_env_step(world) / 1e6, y, lw=1.0, label=label)
    for name, style in zip(BASELINES, ("--", ":", "-.", (0, (1, 3)), (0, (5, 2))), strict=True):
        level = float(np.mean(base[name]))
        ax.axhline(level, color="0.35", ls=style, lw=0.9)
        ax.annotate(
            f"{name} {level:.3f}",
            (0.01, level),
            xycoords=("axes fraction", "data"),
            xytext=(0, 2),
            textcoords="offset points",
            fontsize=7,
            color="0.25",
        )
    ax.set_xlabel("simulated world-steps (millions)")
    ax.set_ylabel("rho of the training episodes (mean of 16)")
    ax.set_ylim(0, 1)
    ax.set_title("Shared PPO policy, base configuration (N=12, M=24)", fontsize=10)
    ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    fig.savefig(args.figure)
    plt.close(fig)
    (args.run / "eval.json").write_text(
        json.dumps({**{f"ppo {k}": v.tolist() for k, v in ppo.items()}, **base}) + "\n"
    )
    return "\n".join(lines)


def steps_per_env_step(world: ctograph.Scenario) -> int:
    """Simulation steps per env step (P, or 1 for lossy updates)."""
    return 1 if world.update == "lossy" else world.period


def main(argv=None) -> int:
    args = parse_args(argv)
    if args.command == "train":
        print(train(args))
    elif args.command == "evaluate":
        world = scenario(args.n_steps_world)
        seeds = tuple(range(args.seeds))
        if args.policy == "random":
            act = random_policy()
        elif args.policy.endswith(".zip"):
            act = sb3_policy(Path(args.policy), sampled=args.sampled)
        else:
            raise SystemExit(f"--policy={args.policy!r}: a policy.zip or 'random'")
        rho = evaluate(act, seeds, world)
        print(f"rho {rho.mean():.4f} over seeds 0..{len(seeds) - 1}")
        if args.json is not None:
            args.json.write_text(json.dumps(rho.tolist()) + "\n")
    else:
        print(report(args))
    return 0


if __name__ == "__main__":
    sys.exit(main())
