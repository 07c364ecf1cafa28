"""The whole run as one compiled loop (SPEC.md section 5), for compiled controllers.

Per step: plan (on update steps), move the observers, then one pass over the
targets that advances each and writes its position
(``_kernels.targets.advance_positions_nb``), then count_t by the coverage
strategy fit for (N, M) (``_kernels.coverage.strategy_nb``: a vectorised scan
for small N, a uniform grid of cells >= SR for large N). Every strategy gives
the same count, so the results are those of the step-by-step Python loop over
the separate kernels (``ctograph.loop``, ``backend="numba"``), bit for bit.
Scratch is allocated once per run, nothing per step.
"""

import numpy as np

from ctograph._kernels import jit
from ctograph._kernels.coverage import (
    GRID,
    SPLIT,
    count_grid_nb,
    count_nb,
    count_split_nb,
    grid_build_nb,
    grid_shape_nb,
    max_cells_nb,
    split_nb,
    strategy_nb,
)
from ctograph._kernels.dispatch import plan_nb
from ctograph._kernels.observers import clip_nb, move_nb
from ctograph._kernels.random import uniform_nb
from ctograph._kernels.targets import advance_positions_nb, positions_nb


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

    Memory: O(N + M) scratch besides the arguments (the grid, when used, has
    O(N + M) cells).
    """
    n_obs = observers.shape[0]
    n_tgt = tprev.shape[0]
    tx = np.empty((n_tgt, 2))
    new = np.empty((n_obs, 2))
    strategy = strategy_nb(n_obs, n_tgt)
    ox = np.empty(n_obs)
    oy = np.empty(n_obs)
    cell = np.empty(n_obs, dtype=np.int64)
    if strategy == GRID:
        inv, nx, ny = grid_shape_nb(width, height, sensor_range, max_cells_nb(n_obs, n_tgt))
    else:
        inv, nx, ny = 1.0, np.int64(1), np.int64(1)
    start = np.empty(nx * ny + 1, dtype=np.int64)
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
        advance_positions_nb(
            indptr, indices, lengths, xy, tprev, tnext, toffset, tlength, tdecisions,
            target_speed, u_turns, branches_key, tx,
        )  # fmt: skip
        if strategy == SPLIT:
            split_nb(observers, ox, oy)
            counts[t] = count_split_nb(ox, oy, tx, sensor_range)
        elif strategy == GRID:
            grid_build_nb(observers, inv, nx, ny, start, ox, oy, cell)
            counts[t] = count_grid_nb(tx, sensor_range, inv, nx, ny, start, ox, oy)
        else:
            counts[t] = count_nb(observers, tx, sensor_range)
        if record:
            observer_track[t + 1] = observers
            target_track[t + 1] = tx
    return calls
