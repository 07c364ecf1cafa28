"""NumPy twins of the compiled planners, same signature as ``_kernels.dispatch.plan_nb``."""

import numpy as np

from ctograph._kernels import dispatch as kinds
from ctograph._kernels.random import uniform_np


def plan_np(
    kind,
    params,
    call,
    key,
    observers,
    destinations,
    targets,
    tprev,
    tnext,
    toffset,
    tlength,
    xy,
    indptr,
    indices,
    lengths,
    width,
    height,
    sensor_range,
    target_speed,
    u_turns,
    work_f,
    work_i,
    out,
):
    n = observers.shape[0]
    if kind == kinds.HOLD:
        out[:] = observers
    elif kind == kinds.RANDOM:
        u = uniform_np(key, call, np.arange(2 * n)).reshape(n, 2)
        out[:] = u * np.array([width, height])
    elif kind == kinds.KMEANS:
        from ctograph.controllers.kmeans import plan_kmeans_np

        plan_kmeans_np(params, observers, destinations, targets, out)
    elif kind == kinds.HILL_CLIMB:
        from ctograph.controllers.hill_climb import plan_hill_climb_np

        plan_hill_climb_np(
            params, call, key, observers, destinations, targets, tprev, tnext, toffset, tlength,
            xy, indptr, indices, lengths, width, height, sensor_range, target_speed, u_turns, out,
        )  # fmt: skip
    elif kind == kinds.GREEDY:
        from ctograph.controllers.greedy import plan_greedy_np

        plan_greedy_np(
            params, observers, destinations, tprev, tnext, toffset, tlength, xy, indptr, indices,
            lengths, width, height, sensor_range, target_speed, u_turns, out,
        )  # fmt: skip
    else:
        raise ValueError(f"no NumPy twin for planner kind {kind}")
