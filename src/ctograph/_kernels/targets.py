"""Compiled target motion on the road graph (docs/model.md §2; twin: ``targets.advance_np``).

``graph`` is a :class:`~ctograph._kernels.state.Graph` and ``targets`` a
:class:`~ctograph._kernels.state.TargetState`, updated in place.
"""

import numpy as np

from ctograph._kernels import inline, jit
from ctograph._kernels.random import uniform_nb


@jit
def choose_next_nb(indptr, indices, prev, vertex, u_turns, u):
    """CSR slot of the edge a target takes on arriving at ``vertex`` from ``prev``.

    Uniform among all neighbours of ``vertex`` (``u_turns``), or among all but
    ``prev`` unless ``vertex`` has degree 1. ``u`` is a uniform draw in [0, 1).
    """
    start = indptr[vertex]
    degree = indptr[vertex + 1] - start
    if u_turns or degree == 1:
        return start + np.int64(u * degree)
    k = np.int64(u * (degree - 1))
    slot = start
    while True:
        if indices[slot] != prev:
            if k == 0:
                return slot
            k -= 1
        slot += 1


@jit
def advance_nb(graph, targets, speed, u_turns, key):
    """Move every target ``speed`` along the graph, in place (docs/model.md §2).

    Parameters
    ----------
    graph : Graph
        The CSR road graph.
    targets : TargetState
        Edge states; updated. The k-th branch choice of target j uses draw
        ``uniform(key, j, k)``, k counted by ``targets.decisions``.
    speed : float
        RV, field units per step.
    u_turns : bool
        Whether a target may turn back at a vertex of degree > 1.
    key : uint64
        The branch-choice stream key.
    """
    offset = targets.offset
    length = targets.length
    for j in range(offset.shape[0]):
        off = offset[j] + speed
        if off < length[j]:  # the common case: no vertex reached
            offset[j] = off
        else:
            cross_nb(graph, targets, speed, u_turns, key, j)


@jit
def cross_nb(graph, targets, speed, u_turns, key, j):
    """Move target ``j`` ``speed`` along the graph across one or more vertices, in place.

    Arguments as :func:`advance_nb`. Called only when the target reaches a
    vertex this step, so the per-target loops keep their common case free of calls.
    """
    prev, nxt, offset, length, decisions = targets
    remaining = speed
    while offset[j] + remaining >= length[j]:
        remaining -= length[j] - offset[j]
        u = uniform_nb(key, j, decisions[j])
        decisions[j] += 1
        slot = choose_next_nb(graph.indptr, graph.indices, prev[j], nxt[j], u_turns, u)
        enter_nb(graph, targets, j, slot)
    offset[j] += remaining


@inline
def enter_nb(graph, targets, j, slot):
    """Target ``j``, at the end of its edge, enters the edge of CSR ``slot`` (leaving that
    edge's end vertex ``next[j]``) at offset 0."""
    prev, nxt, offset, length, _ = targets
    prev[j] = nxt[j]
    nxt[j] = graph.indices[slot]
    length[j] = graph.lengths[slot]
    offset[j] = 0.0


@jit
def positions_nb(xy, targets, out):
    """Write the (M, 2) positions of targets in edge state into ``out``."""
    prev, nxt, offset, length, _ = targets
    for j in range(prev.shape[0]):
        f = offset[j] / length[j]
        a = prev[j]
        b = nxt[j]
        out[j, 0] = xy[a, 0] + (xy[b, 0] - xy[a, 0]) * f
        out[j, 1] = xy[a, 1] + (xy[b, 1] - xy[a, 1]) * f


@jit
def advance_positions_nb(graph, targets, speed, u_turns, key, out):
    """``advance_nb`` then ``positions_nb`` in one pass over the targets (same results).

    Each target is advanced and placed while its state is in registers, so a
    step reads and writes the (M,) state arrays once instead of twice.
    """
    xy = graph.xy
    prev, nxt, offset, length, _ = targets
    for j in range(prev.shape[0]):
        off = offset[j] + speed
        if off < length[j]:
            offset[j] = off
        else:
            cross_nb(graph, targets, speed, u_turns, key, j)
            off = offset[j]
        f = off / length[j]
        a = prev[j]
        b = nxt[j]
        out[j, 0] = xy[a, 0] + (xy[b, 0] - xy[a, 0]) * f
        out[j, 1] = xy[a, 1] + (xy[b, 1] - xy[a, 1]) * f
