"""Speed of the reinforcement-learning environments (docs/rl.md), side by side with MPE.

At the base configuration (N = 12, M = 24, P = 4 steps per update), with
uniform random actions drawn before the clock starts:

- ``vector``: :class:`ctograph.envs.VectorCTO` for B = 1, 64, 1,024 worlds on 1
  and 2 threads: world-steps per second of ``step`` (the batched kernel, the
  command conversion and the observations), of the batched kernel alone, and
  the cost of resetting one world (a new road graph, in Python). The timed
  window holds no autoreset; ``with_resets`` spreads one reset per world over
  an episode's T / P env steps.
- ``single``: ``ctograph/CTO-v0`` (:class:`ctograph.envs.CTOEnv`), per env step,
  against the ``Simulation.step(P, destinations=...)`` it makes: the env's
  own overhead per call.
- ``mpe``: PettingZoo's MPE ``simple_spread`` (package ``mpe2``) with 12 agents
  and continuous actions, one process: env steps per second (one world-step
  each), and the ratio of ctograph's world-steps per second per core to it.
- ``vmas``: VMAS on CPU if it is installed, else recorded as absent.

Usage::

    python benchmarks/bench_envs.py [--repeats 3] [--quick]
"""

from __future__ import annotations

import argparse
import time

import _common

_common.setup_env()

import numpy as np  # noqa: E402

from ctograph import Scenario, Simulation  # noqa: E402

WORLDS = (1, 64, 1024)
THREADS = (1, 2)


def best_of(fn, repeats: int) -> list[float]:
    """Wall seconds of ``repeats`` calls of ``fn`` (fn sets itself up untimed)."""
    return [fn() for _ in range(repeats)]


def vector(scenario: Scenario, n_worlds: int, threads: int, repeats: int, quick: bool) -> dict:
    from ctograph.envs import VectorCTO

    p = scenario.period
    episode = scenario.n_steps // p
    k = min(episode - 5, max(20, 40_000 // n_worlds))
    if quick:
        k = min(k, 20)
    vec = VectorCTO(n_worlds, scenario, threads=threads)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, size=(k, n_worlds, scenario.n_observers, 2)).astype(np.float32)
    reset_s = []
    vec.reset(seed=0)  # warm: the reset path's first call builds caches

    def env_window() -> float:
        t0 = time.perf_counter()
        vec.reset(seed=0)
        reset_s.append(time.perf_counter() - t0)
        vec.step(actions[0])  # the first call of a layout binds the kernel's entry point
        t0 = time.perf_counter()
        for a in actions[1:]:
            vec.step(a)
        return time.perf_counter() - t0

    commands = np.empty((n_worlds, scenario.n_observers, 2))
    active = np.ones(n_worlds, dtype=bool)
    rewards = np.zeros(n_worlds)

    def kernel_window() -> float:
        vec.reset(seed=0)
        w = scenario.width
        t0 = time.perf_counter()
        for a in actions[1:]:
            np.multiply(a, 0.5 * w, out=commands)
            np.add(commands, 0.5 * w, out=commands)
            vec.batch.step(commands, active, p, rewards, n_chunks=vec.threads)
        return time.perf_counter() - t0

    env = best_of(env_window, repeats)
    kernel = best_of(kernel_window, repeats)
    world_steps = n_worlds * (k - 1) * p
    env_rate = world_steps / float(np.median(env))
    reset_per_world = float(np.median(reset_s)) / n_worlds
    step_s = float(np.median(env)) / (k - 1)
    with_resets = n_worlds * episode * p / (episode * step_s + n_worlds * reset_per_world)
    return {
        "worlds": n_worlds,
        "threads": vec.threads,
        "env_steps_timed": k - 1,
        "world_steps_per_second": env_rate,
        "kernel_world_steps_per_second": world_steps / float(np.median(kernel)),
        "with_resets_world_steps_per_second": with_resets,
        "us_per_env_step": step_s * 1e6,
        "reset_ms_per_world": reset_per_world * 1e3,
        "env_seconds": env,
        "kernel_seconds": kernel,
    }


def single(scenario: Scenario, repeats: int, quick: bool) -> dict:
    from ctograph.envs import CTOEnv

    p = scenario.period
    k = 50 if quick else scenario.n_steps // p - 1
    rng = np.random.default_rng(0)
    field = np.array([scenario.width, scenario.height])
    dest = rng.uniform(0, 1, size=(k, scenario.n_observers, 2)) * field
    env = CTOEnv(scenario, actions="field", observation="flat")
    env.reset(seed=0)
    env.step(dest[0])

    def env_window() -> float:
        env.reset(seed=0)
        t0 = time.perf_counter()
        for d in dest:
            env.step(d)
        return time.perf_counter() - t0

    def sim_window() -> float:
        sim = Simulation(scenario, "hold", 0)
        sim.step(p, destinations=dest[0])
        sim = Simulation(scenario, "hold", 0)
        t0 = time.perf_counter()
        for d in dest:
            sim.step(p, destinations=d)
        return time.perf_counter() - t0

    env_s, sim_s = [], []
    for _ in range(repeats):  # paired: alternate the two
        env_s.append(env_window())
        sim_s.append(sim_window())
    env_us = float(np.median(env_s)) / k * 1e6
    sim_us = float(np.median(sim_s)) / k * 1e6
    return {
        "env_steps_timed": k,
        "us_per_env_step": env_us,
        "us_per_simulation_step_call": sim_us,
        "overhead_us_per_call": env_us - sim_us,
        "world_steps_per_second": p * 1e6 / env_us,
        "env_seconds": env_s,
        "simulation_seconds": sim_s,
    }


def mpe(repeats: int, quick: bool) -> dict:
    try:
        from mpe2 import simple_spread_v4
    except ImportError as exc:
        return {"installed": False, "reason": str(exc)}
    import mpe2

    k = 100 if quick else 500
    env = simple_spread_v4.parallel_env(N=12, max_cycles=10**9, continuous_actions=True)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    space = env.action_space(env.agents[0])
    drawn = rng.uniform(space.low, space.high, size=(k, len(env.agents), *space.shape))
    actions = [
        {a: drawn[i, j].astype(np.float32) for j, a in enumerate(env.agents)} for i in range(k)
    ]

    def window() -> float:
        env.reset(seed=0)
        t0 = time.perf_counter()
        for a in actions:
            env.step(a)
        return time.perf_counter() - t0

    seconds = best_of(window, repeats)
    return {
        "installed": True,
        "version": mpe2.__version__ if hasattr(mpe2, "__version__") else _version("mpe2"),
        "scenario": "simple_spread_v4, N=12, continuous actions, parallel_env",
        "env_steps_timed": k,
        "world_steps_per_second": k / float(np.median(seconds)),
        "seconds": seconds,
    }


def vmas() -> dict:
    try:
        import vmas  # noqa: F401
    except ImportError as exc:
        return {"installed": False, "reason": str(exc)}
    return {"installed": True, "measured": False, "reason": "installed, not measured here"}


def _version(name: str) -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version(name)
    except PackageNotFoundError:
        return "unknown"


def main(argv=None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--quick", action="store_true", help="short windows, a smoke run")
    args = p.parse_args(argv)
    started, load_before = time.time(), _common.load()
    scenario = Scenario()
    rows = []
    for threads in THREADS:
        for n_worlds in WORLDS:
            r = vector(scenario, n_worlds, threads, args.repeats, args.quick)
            rows.append(r)
            print(f"vector B={n_worlds:5d} threads={threads}: "
                  f"{r['world_steps_per_second']:13,.0f} world-steps/s (kernel "
                  f"{r['kernel_world_steps_per_second']:13,.0f}; with resets "
                  f"{r['with_resets_world_steps_per_second']:13,.0f}); reset "
                  f"{r['reset_ms_per_world']:.2f} ms/world", flush=True)  # fmt: skip
    one = single(scenario, args.repeats, args.quick)
    print(f"CTO-v0: {one['us_per_env_step']:.1f} us/env step, Simulation.step "
          f"{one['us_per_simulation_step_call']:.1f} us: overhead "
          f"{one['overhead_us_per_call']:.1f} us/call", flush=True)  # fmt: skip
    ref = mpe(args.repeats, args.quick)
    data = {"scenario": scenario.to_dict(), "vector": rows, "single": one, "mpe": ref,
            "vmas": vmas()}  # fmt: skip
    if ref.get("installed"):
        mpe_rate = ref["world_steps_per_second"]
        per_core = next(r for r in rows if r["worlds"] == 1024 and r["threads"] == 1)
        data["ratios"] = {
            "vector_B1024_1thread_over_mpe": per_core["world_steps_per_second"] / mpe_rate,
            "vector_B1_over_mpe": rows[0]["world_steps_per_second"] / mpe_rate,
            "single_env_over_mpe": one["world_steps_per_second"] / mpe_rate,
        }
        print(
            f"MPE simple_spread N=12: {mpe_rate:,.0f} world-steps/s; ratios "
            + ", ".join(f"{k} {v:,.1f}" for k, v in data["ratios"].items()),
            flush=True,
        )
    _common.write("envs", data, started, load_before)
    return data


if __name__ == "__main__":
    main()
