"""The observers as PettingZoo agents: a ``ParallelEnv`` and its AEC form (docs/rl.md).

One agent per observer, ``"observer_0"`` ... ``"observer_{N-1}"``; each acts
with its own destination, and the N destinations are one command to a
:class:`ctograph.Simulation`, stepped as :class:`~ctograph.envs.CTOEnv` steps
it (one update period, or one step for lossy updates, where only the
observers that receive take the command).
"""

from __future__ import annotations

import numpy as np
from gymnasium.utils import seeding
from pettingzoo import ParallelEnv
from pettingzoo.utils.conversions import parallel_to_aec

from ctograph import metric
from ctograph.envs import observe
from ctograph.envs.options import env_options
from ctograph.envs.single import new_episode, render_state, running
from ctograph.simulation import Simulation

__all__ = ["CTOParallelEnv", "aec_env", "parallel_env"]


class CTOParallelEnv(ParallelEnv):
    """N observer agents over one world (PettingZoo's parallel API).

    Parameters
    ----------
    scenario : Scenario or mapping, optional
        The world; the model's defaults if omitted.
    actions : {"unit", "field", "offset"}, default "unit"
        How an agent's action (2,) becomes its destination (as ``CTOEnv``).
    view : {"all", "radius"}, default "all"
        What an agent observes besides itself: every target and every other
        observer, or the ``seen_targets`` targets and ``seen_observers``
        observers nearest to it within ``comm_radius``, padded with zeros to
        a fixed size (:func:`observe.agent_observation_space`).
    comm_radius : float, default 30.0
        R, field units (``view="radius"``).
    seen_targets, seen_observers : int, default 8 and 4
        Sizes of the radius view.
    reward : {"shared", "newly_covered"}, default "shared"
        ``shared``: every agent gets the central reward (the mean of count_t / M
        over the env step's steps). ``newly_covered``: an agent gets the
        targets it sees after the env step that no observer saw before it, / M.
    render_mode : {None, "rgb_array"}

    Notes
    -----
    An agent left out of ``actions`` keeps its destination. ``infos[agent]["rho"]``
    is the rho of the steps done; after the last step it is exactly the rho of
    ``simulate`` for the same commands. All agents are truncated together
    after T steps; none is ever terminated. :meth:`state` is the central
    command's flat observation.
    """

    metadata = {"name": "ctograph_cto_v0", "render_modes": ["rgb_array"],
                "is_parallelizable": True, "render_fps": 8}  # fmt: skip

    def __init__(self, scenario=None, *, actions="unit", view="all", comm_radius=30.0,
                 seen_targets=8, seen_observers=4, reward="shared", render_mode=None):  # fmt: skip
        self.options = env_options(
            scenario, actions=actions, view=view, comm_radius=comm_radius,
            seen_targets=seen_targets, seen_observers=seen_observers, reward=reward,
            render_mode=render_mode, observation="flat",
        )  # fmt: skip
        self.scenario = self.options.scenario
        self.render_mode = self.options.render_mode
        self.possible_agents = [f"observer_{i}" for i in range(self.scenario.n_observers)]
        self.agents = []
        self._obs_space = observe.agent_observation_space(self.options)
        self._act_space = observe.agent_action_space(self.options)
        self.state_space = observe.central_observation_space(self.options)
        self.simulation: Simulation | None = None
        self._np_random = None

    def observation_space(self, agent):
        return self._obs_space

    def action_space(self, agent):
        return self._act_space

    def reset(self, seed=None, options=None):
        if seed is not None or self._np_random is None:
            self._np_random, _ = seeding.np_random(seed)
        self.simulation, world_seed = new_episode(self.scenario, seed, self._np_random)
        self.agents = list(self.possible_agents)
        view = self.simulation.state
        infos = {a: {"t": 0, "seed": world_seed} for a in self.agents}
        return self._observe(view), infos

    def step(self, actions):
        sim = running(self.simulation)
        before = sim.state
        t0 = before.step
        acting = [agent in actions for agent in self.possible_agents]
        stacked = np.zeros(before.observers.shape)
        for i, agent in enumerate(self.possible_agents):
            if acting[i]:
                stacked[i] = actions[agent]
        dest = observe.destinations(stacked[None], before.observers[None], self.options)[0]
        keep = ~np.array(acting)
        dest[keep] = before.destinations[keep]  # exactly the destination it holds
        seen_before = metric.covered(before.observers, before.targets, self.scenario.sensor_range)
        run = min(self.options.steps_per_command, self.scenario.n_steps - t0)
        sim.step(run, destinations=dest)
        view = sim.state
        m = self.scenario.n_targets
        shared = int(view.counts[t0:].sum()) / (run * m)
        if self.options.reward == "shared":
            rewards = dict.fromkeys(self.agents, shared)
        else:
            rewards = self._newly_covered(view, seen_before)
        done = sim.done
        info = {"t": view.step, "rho": metric.rho(view.counts, m)}
        obs = self._observe(view)
        terminations = dict.fromkeys(self.agents, False)
        truncations = dict.fromkeys(self.agents, done)
        infos = {a: dict(info) for a in self.agents}
        if done:
            self.agents = []
        return obs, rewards, terminations, truncations, infos

    def _newly_covered(self, view, seen_before) -> dict:
        s = self.scenario
        d = view.observers[:, None, :] - view.targets[None, :, :]
        sees = (d[..., 0] * d[..., 0] + d[..., 1] * d[..., 1]) <= s.sensor_range**2
        new = sees & ~seen_before[None, :]
        return {a: float(new[i].sum()) / s.n_targets for i, a in enumerate(self.agents)}

    def _observe(self, view) -> dict:
        obs = observe.agent_observations(
            self.options, view.observers[None], view.destinations[None], view.targets[None],
            np.array([view.step]),
        )[0]  # fmt: skip
        return {a: obs[i] for i, a in enumerate(self.possible_agents)}

    def state(self) -> np.ndarray:
        """The central command's flat observation of the current state (``state_space``)."""
        view = self.view()
        return observe.central_observations(
            self.options, view.observers[None], view.destinations[None], view.targets[None],
            np.array([view.step]),
        )[0]  # fmt: skip

    def view(self):
        """The current state as a read-only :class:`~ctograph.controllers.StateView`."""
        if self.simulation is None:
            raise RuntimeError("call reset() first")
        return self.simulation.state

    def render(self):
        if self.render_mode != "rgb_array" or self.simulation is None:
            return None
        return render_state(self.simulation.state, title="ctograph_cto_v0")

    def close(self):
        pass


def parallel_env(scenario=None, **options) -> CTOParallelEnv:
    """The PettingZoo parallel environment (:class:`CTOParallelEnv`)."""
    return CTOParallelEnv(scenario, **options)


def aec_env(scenario=None, **options):
    """The same environment in PettingZoo's AEC form (``parallel_to_aec``)."""
    return parallel_to_aec(parallel_env(scenario, **options))
