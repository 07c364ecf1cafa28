"""Any controller as a policy of the environments (docs/rl.md).

A controller plans from the whole state, not from an observation, so a
:class:`ControllerPolicy` reads the state of the environment it acts in
(``env.view()``, a :class:`~ctograph.controllers.StateView`) and returns the
action that commands the controller's plan. With ``actions="field"`` that
action is the plan itself (clipped to the field, as the simulation clips
it), so an episode driven by the policy is the run ``simulate`` makes with
that controller, bit for bit.
"""

from __future__ import annotations

import copy

import numpy as np

from ctograph.controllers import Controller, ControllerSpec
from ctograph.envs import observe

__all__ = ["ControllerPolicy"]


class ControllerPolicy:
    """A controller that acts in ``CTOEnv``, ``VectorCTO`` or ``CTOParallelEnv``.

    Parameters
    ----------
    controller : str, ControllerSpec or Controller, default "kmeans"
        A registered name, a spec, or an instance (copied, never changed).

    Examples
    --------
    >>> import ctograph
    >>> from ctograph.envs import CTOEnv, ControllerPolicy
    >>> env = CTOEnv(ctograph.Scenario(n_steps=40), actions="field")
    >>> policy = ControllerPolicy("kmeans")
    >>> obs, info = env.reset(seed=1)
    >>> done = False
    >>> while not done:
    ...     obs, reward, terminated, truncated, info = env.step(policy(env))
    ...     done = terminated or truncated
    >>> info["rho"] == ctograph.simulate(env.scenario, "kmeans", seed=1).rho
    True
    """

    def __init__(self, controller="kmeans"):
        self.spec = ControllerSpec.of(controller)
        self._prototype = (
            copy.deepcopy(controller) if isinstance(controller, Controller) else self.spec.make()
        )
        self._controllers: dict[int, Controller] = {}

    def plan(self, view, slot: int = 0) -> np.ndarray:
        """The controller's destinations (N, 2) for a state, field units.

        ``slot`` names one world's controller (its memory): B worlds of a
        vector environment have B. A view at the first command of a run
        (``plan_index == 0``) resets it, as ``Simulation`` does.
        """
        ctrl = self._controllers.get(slot)
        if ctrl is None or view.plan_index == 0:
            ctrl = self._controllers[slot] = copy.deepcopy(self._prototype)
            ctrl.reset(view)
        return np.array(ctrl.plan(view), dtype=np.float64)

    def __call__(self, env):
        """The action for ``env``'s current state, in ``env``'s action space.

        For a vector environment, shape (B, N, 2) (a world whose episode is
        over gets its current destinations); for the parallel environment, a
        dict of agent -> action; otherwise shape (N, 2).
        """
        env = getattr(env, "unwrapped", env)
        opts = env.options
        n_steps = env.scenario.n_steps
        if hasattr(env, "num_envs"):
            out = np.empty(env.action_space.shape, dtype=env.action_space.dtype)
            for b in range(env.num_envs):
                view = env.view(b)
                dest = view.destinations if view.step >= n_steps else self.plan(view, b)
                out[b] = observe.to_actions(dest, view.observers, opts)
            return out
        view = env.view()
        action = observe.to_actions(self.plan(view), view.observers, opts)
        if hasattr(env, "possible_agents"):
            return {a: action[i] for i, a in enumerate(env.possible_agents)}
        return action
