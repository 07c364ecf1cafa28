"""``ctograph/CTO-v0``: the central command as one Gymnasium agent (docs/rl.md).

An env step is a :meth:`ctograph.Simulation.step` call with the command as
``destinations``: one update period (P steps) for periodic updates, one step
for lossy ones, where only the observers that receive take it (model §4).
"""

from __future__ import annotations

from types import SimpleNamespace

import gymnasium as gym
import numpy as np

from ctograph import __version__, metric
from ctograph.envs import observe
from ctograph.envs.options import env_options, view_options
from ctograph.result import RunResult
from ctograph.simulation import Simulation

__all__ = ["CTOEnv", "render_state"]

#: A seed drawn for ``reset()`` without one is below this (any int >= 0 is a valid seed).
SEED_BOUND = 2**31 - 1


def render_state(view, title: str = "ctograph/CTO-v0") -> np.ndarray:
    """The Figure-1 picture of a state (a :class:`~ctograph.controllers.StateView`).

    Returns
    -------
    ndarray of shape (H, W, 3), uint8
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    from ctograph.viz.snapshot import draw_snapshot

    s = view.scenario
    t = view.step
    counts = np.asarray(view.counts)
    if t == 0:  # before the first step: the start, with its own count
        counts = np.array([metric.count(view.observers, view.targets, s.sensor_range)])
    # draw_snapshot reads the positions after the last step shown: the current ones
    rows = counts.size + 1
    result = RunResult(
        scenario=s,
        controller=SimpleNamespace(name=title, params={}),
        seed=-1,
        counts=counts,
        anot=metric.anot(counts),
        rho=metric.rho(counts, s.n_targets),
        wall_seconds=0.0,
        n_plans=view.plan_index,
        backend="env",
        version=__version__,
        graph=view.graph,
        observers=np.broadcast_to(view.observers, (rows, *view.observers.shape)),
        targets=np.broadcast_to(view.targets, (rows, *view.targets.shape)),
    )
    fig = draw_snapshot(result)
    try:
        fig.canvas.draw()
        return np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
    finally:
        plt.close(fig)


def new_episode(scenario, seed, rng) -> tuple[Simulation, int]:
    """A new episode's simulation and its world seed (drawn from ``rng`` when ``seed`` is None).

    The simulation's own controller is ``hold``: the agent's actions drive the observers.
    """
    world_seed = seed if seed is not None else int(rng.integers(SEED_BOUND))
    return Simulation(scenario, "hold", world_seed), world_seed


def running(sim: Simulation | None) -> Simulation:
    """``sim`` if an episode is under way; RuntimeError before reset() or after the end."""
    if sim is None:
        raise RuntimeError("call reset() before step()")
    if sim.done:
        raise RuntimeError("the episode is over (truncated): call reset()")
    return sim


class CTOEnv(gym.Env):
    """The cooperative target observation problem with the central command as the agent.

    Parameters
    ----------
    scenario : Scenario or mapping, optional
        The world (model §1-§5); the model's defaults if omitted.
    actions : {"unit", "field", "offset"}, default "unit"
        How an action (N, 2) becomes destinations (:func:`observe.destinations`):
        ``unit`` [-1, 1] scaled to the field, ``field`` field units (float64;
        exact, what :class:`ControllerPolicy` needs to reproduce a controller
        bit for bit), ``offset`` [-1, 1] times one env step's flight, from
        where each observer is.
    observation : {"dict", "flat", "agents"}, default "dict"
        A ``Dict`` of float32 arrays, one flat float32 Box, or the N observer
        agents' observations as one (N, D) Box (:func:`observe.central_observation_space`).
    local : int, default 0
        K > 0 adds each observer's K nearest targets to the observation.
    render_mode : {None, "rgb_array"}
        ``"rgb_array"``: :meth:`render` returns the Figure-1 picture, (H, W, 3) uint8.
    **view
        ``view``, ``comm_radius``, ``seen_targets``, ``seen_observers``: what an
        observer agent sees, for ``observation="agents"`` (as :class:`CTOParallelEnv`).

    Notes
    -----
    Reward: the mean over the env step's steps of count_t / M, so the mean
    reward of an episode whose steps all run P steps is its rho. ``info["rho"]``
    is the rho of the steps done so far; after the last step it is exactly
    ``simulate(scenario, controller, seed).rho`` for the same commands.
    ``terminated`` is always False (the world has no end state); ``truncated``
    is True when the T steps are done. ``reset(seed=s)`` starts the world of
    ``simulate(scenario, seed=s)``; ``reset()`` draws the next seed from the
    env's generator.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 8}

    def __init__(self, scenario=None, *, actions="unit", observation="dict", local=0,
                 render_mode=None, **view):  # fmt: skip
        self.options = env_options(
            scenario, actions=actions, observation=observation, local=local,
            render_mode=render_mode, **view_options(view),
        )  # fmt: skip
        self.scenario = self.options.scenario
        self.render_mode = self.options.render_mode
        self.action_space = observe.action_space(self.options)
        self.observation_space = observe.central_observation_space(self.options)
        self.simulation: Simulation | None = None

    # ------------------------------------------------------------------ API
    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.simulation, world_seed = new_episode(self.scenario, seed, self.np_random)
        view = self.simulation.state
        return self._observe(view), {"t": 0, "seed": world_seed}

    def step(self, action):
        sim = running(self.simulation)
        before = sim.state
        t0 = before.step
        dest = observe.destinations(np.asarray(action)[None], before.observers[None], self.options)[
            0
        ]
        run = min(self.options.steps_per_command, self.scenario.n_steps - t0)
        sim.step(run, destinations=dest)
        view = sim.state
        m = self.scenario.n_targets
        reward = int(view.counts[t0:].sum()) / (run * m)
        info = {"t": view.step, "rho": metric.rho(view.counts, m)}
        return self._observe(view), reward, False, sim.done, info

    def render(self):
        if self.render_mode != "rgb_array" or self.simulation is None:
            return None
        return render_state(self.simulation.state)

    # ------------------------------------------------------------- helpers
    def view(self):
        """The current state as a read-only :class:`~ctograph.controllers.StateView`."""
        if self.simulation is None:
            raise RuntimeError("call reset() first")
        return self.simulation.state

    def _observe(self, view):
        obs = observe.central_observations(
            self.options, view.observers[None], view.destinations[None], view.targets[None],
            np.array([view.step]),
        )  # fmt: skip
        if isinstance(obs, dict):
            return {k: v[0] for k, v in obs.items()}
        return obs[0]
