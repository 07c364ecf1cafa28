"""One simulation step and a run of steps, compiled (docs/model.md §5).

A step t: (1) on an update step the planner writes a plan, which is clipped
to the field and taken by the observers that receive it (:func:`command_nb`);
(2) observers move; (3) targets move (random walk or trips, docs/traffic.md)
and their positions are written in the same pass; the command counts the
turns it saw, if it learns them; (4) count_t is taken (:func:`physics_nb`).

:func:`run_steps_nb` runs any number of steps of a compiled planner from the
state it is given, so a whole run and a run stepped a few steps at a time go
through the same code and give the same numbers, bit for bit. It is
specialised per planner (by the type of its parameter record, see
:mod:`ctograph._kernels.planner`): only the planner that runs is compiled.
"""

import numpy as np
from numba import njit

from ctograph._kernels import JIT_OPTIONS, inline, jit, leaf
from ctograph._kernels.coverage import count_with_nb, counter_nb
from ctograph._kernels.observers import clip_nb, move_nb
from ctograph._kernels.planner import plan
from ctograph._kernels.random import uniform_nb
from ctograph._kernels.record import record_nb
from ctograph._kernels.state import COMMANDS, RANDOM_WALK, STEP, TRIPS
from ctograph._kernels.targets import advance_positions_nb
from ctograph._kernels.traffic import advance_trips_nb, observe_nb


@inline
def is_update_nb(t, rules):
    """Whether step ``t`` is an update step (docs/model.md §4)."""
    return rules.lossy or t % rules.period == 0


@inline
def command_nb(new, destinations, t, rules, losses_key):
    """Clip the plan ``new`` (N, 2) to the field and give it to the observers that receive it.

    Periodic updates reach every observer; lossy ones reach observer k at step
    t when ``uniform(losses_key, t, k) < UR``. ``new`` is clipped in place.
    """
    clip_nb(new, rules.width, rules.height)
    for k in range(new.shape[0]):
        if not rules.lossy or uniform_nb(losses_key, t, k) < rules.update_rate:
            destinations[k, 0] = new[k, 0]
            destinations[k, 1] = new[k, 1]


@leaf
def physics_nb(state, graph, rules, branches_key, counter):
    """Sub-steps 2-4 of a step: observers move, targets move, count_t is returned.

    ``counter`` is a :class:`~ctograph._kernels.coverage.Counter`; every
    strategy gives the same count.
    """
    move_nb(state.observers, state.destinations, rules.observer_speed)
    traffic = state.traffic
    if traffic.motion == TRIPS:
        advance_trips_nb(
            graph, state.targets, traffic, rules.target_speed, branches_key, state.target_xy
        )
    elif traffic.motion == RANDOM_WALK:
        advance_positions_nb(
            graph, state.targets, rules.target_speed, rules.u_turns, branches_key, state.target_xy
        )
    # SUMO: the vehicles were moved and written into the targets before this call
    state.clock[STEP] += 1
    if traffic.counts.shape[0] > 0:  # the command learns the turns it sees
        observe_nb(
            graph, state.targets, state.observers, state.target_xy, rules.sensor_range,
            state.clock[STEP], traffic, rules.target_speed,
        )  # fmt: skip
    return count_with_nb(counter, state.observers, state.target_xy, rules.sensor_range)


def _run_steps(params, work, state, graph, rules, keys, n_steps, counts, tracks, stop):
    """Run ``n_steps`` steps from ``state`` (updated in place) with the planner of ``params``.

    ``counts[t]`` receives count_t for each step t run; with ``tracks.record``,
    row t + 1 of the tracks the state after step t (:func:`record_nb`).
    Scratch beyond ``work`` is O(N + M), allocated once per call.
    Before each step the loop reads ``stop[0]`` (int64) and returns early if it
    is not 0: another thread can stop a long run between two steps.
    """
    n_obs = state.observers.shape[0]
    counter = counter_nb(
        n_obs, state.target_xy.shape[0], rules.width, rules.height, rules.sensor_range
    )
    new = np.empty((n_obs, 2))
    clock = state.clock
    for _ in range(n_steps):
        if stop[0] != 0:
            break
        t = clock[STEP]
        if is_update_nb(t, rules):
            plan(params, work, clock[COMMANDS], keys.controller, state, graph, rules, new)
            clock[COMMANDS] += 1
            command_nb(new, state.destinations, t, rules, keys.losses)
        counts[t] = physics_nb(state, graph, rules, keys.branches, counter)
        if tracks.record:
            record_nb(tracks, t + 1, state, rules.sensor_range)


#: The run loop, cached on disk; for the planners of this package.
run_steps_nb = jit(_run_steps)
#: The same loop, compiled per process: for planners registered from outside this package,
#: whose sources the cache's digest (``ctograph._kernels``) does not cover.
run_steps_uncached_nb = njit(**{**JIT_OPTIONS, "cache": False})(_run_steps)


@jit
def command_step_nb(new, state, graph, rules, keys, counts, tracks):
    """One step whose command ``new`` (N, 2) comes from outside instead of the planner.

    Step ``t = state.clock[STEP]`` must be an update step; ``new`` is clipped in
    place and counts as a command issued.
    """
    counter = counter_nb(
        state.observers.shape[0], state.target_xy.shape[0], rules.width, rules.height,
        rules.sensor_range,
    )  # fmt: skip
    clock = state.clock
    t = clock[STEP]
    clock[COMMANDS] += 1
    command_nb(new, state.destinations, t, rules, keys.losses)
    counts[t] = physics_nb(state, graph, rules, keys.branches, counter)
    if tracks.record:
        record_nb(tracks, t + 1, state, rules.sensor_range)
