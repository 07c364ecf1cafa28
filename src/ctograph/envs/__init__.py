"""Reinforcement-learning environments of the CTO problem (extra ``[rl]``; docs/rl.md).

- ``ctograph/CTO-v0`` (:class:`CTOEnv`), a Gymnasium env registered on import:
  the central command is the agent, an action the N observers' destinations.
- :func:`parallel_env` (:class:`CTOParallelEnv`), a PettingZoo ``ParallelEnv``
  with one agent per observer, and :func:`aec_env`, its AEC form.
- :class:`VectorCTO`, a Gymnasium ``VectorEnv`` whose B worlds step in one
  compiled call.
- :class:`ControllerPolicy`: any controller as a policy of these envs.

Every env steps a world with the code of :class:`ctograph.Simulation`, so an
episode and a run of ``simulate`` with the same commands are the same numbers.
"""

try:
    import gymnasium
    import pettingzoo  # noqa: F401
except ImportError as exc:  # pragma: no cover - depends on the installed extras
    raise ImportError(
        f"ctograph.envs needs the [rl] extra (gymnasium, pettingzoo): "
        f"pip install 'ctograph[rl]' ({exc})"
    ) from None

from ctograph.envs.options import ACTIONS, EnvOptions, env_options
from ctograph.envs.parallel import CTOParallelEnv, aec_env, parallel_env
from ctograph.envs.policy import ControllerPolicy
from ctograph.envs.single import CTOEnv
from ctograph.envs.vector import VectorCTO

__all__ = [
    "ACTIONS",
    "CTOEnv",
    "CTOParallelEnv",
    "ControllerPolicy",
    "ENV_ID",
    "EnvOptions",
    "VectorCTO",
    "aec_env",
    "env_options",
    "parallel_env",
]

#: The Gymnasium id of :class:`CTOEnv`.
ENV_ID = "ctograph/CTO-v0"

if ENV_ID not in gymnasium.registry:
    gymnasium.register(
        id=ENV_ID,
        entry_point="ctograph.envs.single:CTOEnv",
        vector_entry_point="ctograph.envs.vector:VectorCTO",
        disable_env_checker=False,
    )
