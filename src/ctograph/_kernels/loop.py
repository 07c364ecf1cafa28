"""The whole run as one compiled loop (SPEC.md section 5), for compiled controllers."""

import numpy as np

from ctograph._kernels import jit
from ctograph._kernels.coverage import count_nb
from ctograph._kernels.dispatch import plan_nb
from ctograph._kernels.observers import clip_nb, move_nb
from ctograph._kernels.random import uniform_nb
from ctograph._kernels.targets import advance_nb, positions_nb


@jit
def run_nb(
    kind,
    params,
    xy,
    indptr,
    indices,
    lengths,
    observers,
    destinations,
    tprev,
    tnext,
    toffset,
    tlength,
    tdecisions,
    width,
    height,
    sensor_range,
    target_speed,
    observer_speed,
    u_turns,
    n_steps,
    period,
    lossy,
    update_rate,
    branches_key,
    losses_key,
    controller_key,
    work_f,
    work_i,
    counts,
    record,
    observer_track,
    target_track,
):
    """Simulate ``n_steps`` steps in place; returns the number of planning calls.

    State arrays (observers, destinations, target edge state) are updated in
    place; ``counts`` (T,) receives count_t. If ``record``, ``observer_track``
    ((T+1), N, 2) and ``target_track`` ((T+1), M, 2) receive the positions
    (index 0 the start, index t+1 after step t).
    """
    n_obs = observers.shape[0]
    tx = np.empty((tprev.shape[0], 2))
    new = np.empty((n_obs, 2))
    positions_nb(xy, tprev, tnext, toffset, tlength, tx)
    if record:
        observer_track[0] = observers
        target_track[0] = tx
    calls = 0
    for t in range(n_steps):
        if lossy or t % period == 0:
            plan_nb(
                kind, params, calls, controller_key,
                observers, destinations, tx, tprev, tnext, toffset, tlength,
                xy, indptr, indices, lengths,
                width, height, sensor_range, target_speed, u_turns,
                work_f, work_i, new,
            )  # fmt: skip
            calls += 1
            clip_nb(new, width, height)
            for k in range(n_obs):
                if not lossy or uniform_nb(losses_key, t, k) < update_rate:
                    destinations[k, 0] = new[k, 0]
                    destinations[k, 1] = new[k, 1]
        move_nb(observers, destinations, observer_speed)
        advance_nb(
            indptr, indices, lengths, tprev, tnext, toffset, tlength, tdecisions,
            target_speed, u_turns, branches_key,
        )  # fmt: skip
        positions_nb(xy, tprev, tnext, toffset, tlength, tx)
        counts[t] = count_nb(observers, tx, sensor_range)
        if record:
            observer_track[t + 1] = observers
            target_track[t + 1] = tx
    return calls
