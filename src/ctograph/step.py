"""One step of the model in readable NumPy: the reference of ``_kernels.loop`` (docs/model.md §5).

:func:`command_np` is sub-step 1 after planning (the plan is clipped and taken
by the observers that receive it); :func:`physics_np` sub-steps 2-4 (observers
move, targets move, count_t). Same arguments as the kernels ``command_nb`` and
``physics_nb`` (the coverage counter excepted), same numbers.
"""

from __future__ import annotations

from ctograph import metric, observers, schedule, targets, traffic
from ctograph._kernels.state import RANDOM_WALK, STEP, TRIPS


def command_np(new, destinations, t, rules, losses_key) -> None:
    """Clip ``new`` (N, 2) to the field in place and give it to the observers that receive it."""
    observers.clip_np(new, rules.width, rules.height)
    update = "lossy" if rules.lossy else "periodic"
    take = schedule.receivers(t, new.shape[0], update, rules.update_rate, losses_key)
    destinations[take] = new[take]


def physics_np(state, graph, rules, branches_key) -> int:
    """Observers move, targets move, the target positions are refreshed; returns count_t."""
    observers.move_np(state.observers, state.destinations, rules.observer_speed)
    tr = state.traffic
    if tr.motion == TRIPS:
        traffic.advance_trips_np(graph, state.targets, tr, rules.target_speed, branches_key)
    elif tr.motion == RANDOM_WALK:
        targets.advance_np(graph, state.targets, rules.target_speed, rules.u_turns, branches_key)
    # SUMO: the vehicles were moved and written into the targets before this call
    state.target_xy[:] = targets.positions_np(graph, state.targets)
    state.clock[STEP] += 1
    if tr.counts.shape[0] > 0:
        traffic.observe_np(
            graph, state.targets, state.observers, state.target_xy, rules.sensor_range,
            int(state.clock[STEP]), tr, rules.target_speed,
        )  # fmt: skip
    return metric.count_np(state.observers, state.target_xy, rules.sensor_range)


def is_update_step(t: int, rules) -> bool:
    """Whether step ``t`` is an update step (docs/model.md §4)."""
    return bool(rules.lossy) or t % rules.period == 0


__all__ = ["command_np", "is_update_step", "physics_np"]
