"""One entry point for every compiled planner, selected by ``kind``.

``plan_nb`` is what the compiled whole-run loop calls on each update step.
Each branch calls one controller's kernel; all share this signature:

    plan_nb(kind, params, call, key,
            observers, destinations, targets, tprev, tnext, toffset, tlength,
            xy, indptr, indices, lengths,
            width, height, sensor_range, target_speed, u_turns,
            work_f, work_i, out)

``params`` is the controller's float64 parameter vector, ``call`` the number
of earlier calls in the run and ``key`` the controller stream's key (draw i of
call c is ``uniform_nb(key, c, i)``), ``work_f``/``work_i`` scratch buffers
sized by the controller, ``out`` the (N, 2) destinations to fill.
"""

from ctograph._kernels import jit
from ctograph._kernels.greedy import plan_greedy_nb
from ctograph._kernels.hill_climb import plan_hill_climb_nb
from ctograph._kernels.kmeans import plan_kmeans_nb
from ctograph._kernels.random import uniform_nb

HOLD = 0
RANDOM = 1
#: ``kmeans`` and ``kmeans-mason`` (``_kernels.kmeans``).
KMEANS = 10
#: ``hc``, ``hch`` and ``hchp`` (``_kernels.hill_climb``; the variant is in ``params``).
HILL_CLIMB = 11
#: ``greedy-predictive`` (``_kernels.greedy``).
GREEDY = 20


@jit
def plan_hold_nb(observers, out):
    for k in range(observers.shape[0]):
        out[k, 0] = observers[k, 0]
        out[k, 1] = observers[k, 1]


@jit
def plan_random_nb(call, key, width, height, out):
    for k in range(out.shape[0]):
        out[k, 0] = uniform_nb(key, call, 2 * k) * width
        out[k, 1] = uniform_nb(key, call, 2 * k + 1) * height


@jit
def plan_nb(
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
    if kind == HOLD:
        plan_hold_nb(observers, out)
    elif kind == RANDOM:
        plan_random_nb(call, key, width, height, out)
    elif kind == KMEANS:
        plan_kmeans_nb(params, observers, destinations, targets, work_f, work_i, out)
    elif kind == HILL_CLIMB:
        plan_hill_climb_nb(
            params, call, key, observers, destinations, targets, tprev, tnext, toffset, tlength,
            xy, indptr, indices, lengths, width, height, sensor_range, target_speed, u_turns,
            work_f, work_i, out,
        )  # fmt: skip
    elif kind == GREEDY:
        plan_greedy_nb(
            params, observers, destinations, tprev, tnext, toffset, tlength, xy, indptr, indices,
            lengths, width, height, sensor_range, target_speed, u_turns, out,
        )  # fmt: skip
    else:
        plan_hold_nb(observers, out)
