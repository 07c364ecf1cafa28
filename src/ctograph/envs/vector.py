"""A natively batched vector environment: B worlds stepped in one compiled call (docs/rl.md).

:class:`VectorCTO` follows Gymnasium's ``VectorEnv`` API. Its B worlds live
in stacked arrays (:class:`~ctograph.envs.worlds.WorldBatch`); a ``step``
converts the B commands, makes one call of the batched kernel
(:func:`ctograph._kernels.batch.step_worlds_nb`, parallel over the threads
numba is set to use) and builds the B observations with NumPy, with no
Python loop over the worlds. Only a world's reset (a new road graph, in
Python) is per world.
"""

from __future__ import annotations

import numba
import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from ctograph._kernels.state import STEP
from ctograph.envs import observe
from ctograph.envs.options import env_options, view_options
from ctograph.envs.single import SEED_BOUND
from ctograph.envs.worlds import ENGINES, WorldBatch
from ctograph.world import World

__all__ = ["PARALLEL_MIN_WORLDS", "VectorCTO"]

#: Below this many worlds a step runs in the calling thread alone by default: waking
#: numba's thread pool costs more than the parallel part saves (docs/performance.md).
PARALLEL_MIN_WORLDS = 64


class VectorCTO(VectorEnv):
    """B copies of ``ctograph/CTO-v0`` stepped together, with autoreset.

    Parameters
    ----------
    num_envs : int, default 1
        B, the number of worlds.
    scenario : Scenario or mapping, optional
        The world of every copy; the model's defaults if omitted.
    actions, observation, local, **view
        As :class:`~ctograph.envs.CTOEnv`; actions have shape (B, N, 2).
    autoreset_mode : {"NextStep", "SameStep"}, default "NextStep"
        Gymnasium's autoreset modes (``metadata["autoreset_mode"]``). NextStep:
        the step after a world's last one resets it (its action is ignored, its
        reward 0). SameStep: the last step resets it at once, the final
        observation and info in ``info["final_obs"]`` and ``info["final_info"]``.
    engine : {"numba", "numpy"}, default "numba"
        The compiled batched kernel, or its NumPy twin (the reference).
    threads : int, optional
        Threads a step runs on, at most numba's; default: numba's number of
        threads (``numba.set_num_threads``) from :data:`PARALLEL_MIN_WORLDS`
        worlds on, else 1 (the calling thread).

    Notes
    -----
    Each world is the world a :class:`CTOEnv` would have: ``reset(seed=s)``
    gives world b the seed ``s + b`` (as Gymnasium's ``SyncVectorEnv`` seeds
    its copies), and later resets draw seeds from world b's own generator. So
    observations, rewards and infos equal those of a ``SyncVectorEnv`` of B
    ``CTOEnv``, bit for bit. Info: ``t`` (steps done), ``rho`` (of the steps
    done, masked out for a world just reset) and ``seed`` (for a world just
    reset), each with its ``_key`` mask. The numbers do not depend on the
    number of threads.
    """

    def __init__(self, num_envs=1, scenario=None, *, actions="unit", observation="dict",
                 local=0, autoreset_mode="NextStep", engine="numba", threads=None,
                 **view):  # fmt: skip
        self.options = opts = env_options(
            scenario, actions=actions, observation=observation, local=local,
            num_envs=num_envs, autoreset_mode=autoreset_mode, **view_options(view),
        )  # fmt: skip
        if engine not in ENGINES:
            from ctograph.constraints import ConfigError

            raise ConfigError(f"engine={engine!r}: must be one of {', '.join(ENGINES)}")
        self.scenario = opts.scenario
        self.num_envs = b = opts.num_envs
        self.single_action_space = observe.action_space(opts)
        self.action_space = batch_space(self.single_action_space, b)
        self.single_observation_space = observe.central_observation_space(opts)
        self.observation_space = batch_space(self.single_observation_space, b)
        self.autoreset_mode = AutoresetMode(opts.autoreset_mode)
        self.metadata = {"autoreset_mode": self.autoreset_mode, "render_modes": []}
        self.render_mode = None
        self.batch = WorldBatch(self.scenario, b, engine)
        self.threads = self._threads(threads)
        n = self.scenario.n_observers
        self._rngs: list[np.random.Generator | None] = [None] * b
        self._commands = np.zeros((b, n, 2))
        self._rewards = np.zeros(b)
        self._autoreset = np.zeros(b, dtype=bool)
        self._loaded = False

    def _threads(self, threads) -> int:
        if threads is None:
            if self.num_envs < PARALLEL_MIN_WORLDS:
                return 1
            return max(1, min(self.num_envs, numba.get_num_threads()))
        from ctograph.constraints import Interval, check

        limit = numba.config.NUMBA_NUM_THREADS
        why = f"numba's threads on this machine (NUMBA_NUM_THREADS={limit})"
        return check("threads", threads, Interval(int, 1, limit, why=why), "threads of a step")

    # ------------------------------------------------------------------ worlds
    def _seeds(self, seed) -> list:
        b = self.num_envs
        if seed is None:
            return [None] * b
        if isinstance(seed, int | np.integer) and not isinstance(seed, bool):
            return [int(seed) + i for i in range(b)]
        seeds = list(seed)
        if len(seeds) != b:
            raise ValueError(f"seed: {len(seeds)} seeds given for num_envs={b}")
        return seeds

    def _load(self, b: int, seed) -> int:
        """Start world ``b`` anew (as ``CTOEnv.reset(seed=seed)``); returns its seed."""
        if seed is not None:
            self._rngs[b], _ = seeding.np_random(int(seed))
            world_seed = int(seed)
        else:
            if self._rngs[b] is None:
                self._rngs[b], _ = seeding.np_random()
            world_seed = int(self._rngs[b].integers(SEED_BOUND))
        self.batch.load(b, World.build(self.scenario, world_seed))
        return world_seed

    @property
    def steps_done(self) -> np.ndarray:
        """Steps done in each world, shape (B,), int64 (a copy)."""
        return self.batch.worlds.clock[:, STEP].copy()

    def view(self, b: int):
        """World ``b``'s state as a read-only :class:`~ctograph.controllers.StateView`."""
        if not self._loaded:
            raise RuntimeError("call reset() first")
        return self.batch.view(b)

    # --------------------------------------------------------------------- API
    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed if isinstance(seed, int | type(None)) else None)
        seeds = [self._load(b, s) for b, s in enumerate(self._seeds(seed))]
        self._loaded = True
        self._autoreset[:] = False
        b = self.num_envs
        infos = {
            "t": np.zeros(b, dtype=np.int64),
            "_t": np.ones(b, dtype=bool),
            "seed": np.array(seeds, dtype=np.int64),
            "_seed": np.ones(b, dtype=bool),
        }
        return self._observe(), infos

    def step(self, actions):
        if not self._loaded:
            raise RuntimeError("call reset() before step()")
        w = self.batch.worlds
        n_steps = self.scenario.n_steps
        seeds = np.zeros(self.num_envs, dtype=np.int64)
        reset_now = self._autoreset.copy()
        if self.autoreset_mode == AutoresetMode.NEXT_STEP:
            for b in np.flatnonzero(reset_now):
                seeds[b] = self._load(b, None)
        active = ~reset_now
        observe.destinations(actions, w.observers, self.options, out=self._commands)
        self._rewards[:] = 0.0
        self.batch.step(
            self._commands, active, self.options.steps_per_command, self._rewards,
            n_chunks=self.threads,
        )  # fmt: skip
        t = w.clock[:, STEP].copy()
        truncated = active & (t >= n_steps)
        terminated = np.zeros(self.num_envs, dtype=bool)
        with np.errstate(invalid="ignore", divide="ignore"):
            rho = np.where(active, w.totals / t / self.scenario.n_targets, 0.0)
        infos = {"t": t, "_t": np.ones(self.num_envs, dtype=bool)}
        if active.any():
            infos["rho"], infos["_rho"] = rho, active
        if reset_now.any():
            infos["seed"], infos["_seed"] = seeds, reset_now
        rewards = self._rewards.copy()
        if self.autoreset_mode == AutoresetMode.SAME_STEP and truncated.any():
            return self._same_step_reset(rewards, terminated, truncated, infos)
        self._autoreset = truncated
        return self._observe(), rewards, terminated, truncated, infos

    def _same_step_reset(self, rewards, terminated, truncated, infos):
        """Reset the worlds that just ended, keeping their last observation and info."""
        b_all = self.num_envs
        ended = np.flatnonzero(truncated)
        final = self._observe()
        final_obs = np.full(b_all, None, dtype=object)
        for b in ended:
            final_obs[b] = (
                {k: v[b] for k, v in final.items()} if isinstance(final, dict) else final[b]
            )
        final_info = {
            "t": np.where(truncated, infos["t"], 0),
            "_t": truncated.copy(),
            "rho": np.where(truncated, infos["rho"], 0.0),
            "_rho": truncated.copy(),
        }
        seeds = np.zeros(b_all, dtype=np.int64)
        for b in ended:
            seeds[b] = self._load(b, None)
        infos["t"] = np.where(truncated, 0, infos["t"])
        going_on = infos.pop("_rho") & ~truncated
        rho = infos.pop("rho")
        if going_on.any():
            infos["rho"], infos["_rho"] = np.where(going_on, rho, 0.0), going_on
        infos.update(final_obs=final_obs, _final_obs=truncated.copy(), final_info=final_info,
                     _final_info=truncated.copy(), seed=seeds, _seed=truncated.copy())  # fmt: skip
        self._autoreset[:] = False
        return self._observe(), rewards, terminated, truncated, infos

    def _observe(self):
        w = self.batch.worlds
        return observe.central_observations(
            self.options, w.observers, w.destinations, w.target_xy, w.clock[:, STEP]
        )
