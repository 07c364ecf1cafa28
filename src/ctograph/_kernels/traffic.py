"""Compiled trips and turn learning (docs/traffic.md; twins in ``ctograph.traffic``).

Trips: a target drives the shortest path (by length) to its destination
vertex, one edge after another as ``Traffic.hop`` says, at ``target_speed``;
on reaching it (and at the first vertex it reaches, when it has none yet) it
draws the next destination uniformly among the other V - 1 vertices, its k-th
draw being ``uniform(branches_key, j, k)`` with k counted by
``TargetState.decisions``. The distance arithmetic is that of the random walk
(``_kernels.targets.cross_nb``), so a target is always on an edge, at an
offset in [0, length). A trip ignores ``u_turns``: a new route may start back
along the road the target came by.

Road speeds (``Traffic.pace`` not empty): on the edge of CSR slot e a target
covers ``pace[e] * RV`` per step, ``pace[e] = min(1, speed_e * dt / RV)``. A
step is a time budget of one step, counted in "distance at RV" ``b`` (= RV at
the start): on edge e it reaches the vertex when ``offset + b * pace[e] >=
length``, and then ``b -= (length - offset) / pace[e]`` carries the rest of the
step onto the next edge. With every pace 1.0 this is the distance arithmetic
above, bit for bit (x * 1.0 and x / 1.0 are exact).

Learning: after every step, each target within SR of an observer is "seen" on
its edge; a target seen on u -> v after one step and on v -> w after the next
passed vertex v from u to w, and that turn is counted. When road speeds are
learned too, a target seen on the same edge u -> v after two consecutive steps,
not behind where it was, drove ``(offset now - offset before) / RV`` of RV
there that step: one pace sample of that slot (at most 1).
"""

import numpy as np

from ctograph._kernels import jit
from ctograph._kernels.coverage import seen_nb
from ctograph._kernels.random import uniform_nb
from ctograph._kernels.state import NO_GOAL, RANDOM_WALK, Traffic
from ctograph._kernels.targets import enter_nb

#: ``Traffic.seen_step`` of a target not seen yet.
NEVER = -2


@jit
def no_traffic_nb():
    """An empty Traffic record (a random walk, nothing learned), built in compiled code
    (twin: ``_kernels.state.no_traffic``)."""
    i64 = np.zeros(0, dtype=np.int64)
    f64 = np.zeros(0)
    return Traffic(
        RANDOM_WALK, np.zeros((0, 0), dtype=np.int32), i64, f64, i64, f64, i64,
        i64, i64, 1.0, f64, f64, f64, f64, 1.0,
    )  # fmt: skip


@jit
def route_slots_nb(indptr, indices, lengths, pred, out):
    """``out[d, v]``: CSR slot of the shortest edge from v to ``pred[d, v]`` (-1 if none).

    ``pred`` (D, V) holds, per destination d, each vertex's predecessor on the
    shortest-path tree rooted at d (scipy's predecessors from source d), which
    on an undirected graph is the next vertex from v toward d.
    """
    for d in range(pred.shape[0]):
        for v in range(pred.shape[1]):
            p = pred[d, v]
            best = -1
            if p >= 0:
                for slot in range(indptr[v], indptr[v + 1]):
                    if indices[slot] == p and (best < 0 or lengths[slot] < lengths[best]):
                        best = slot
            out[d, v] = best


@jit
def fresh_shares_nb(indptr, hop, out):
    """``out[slot]``: share of destinations d != v whose route from v starts with ``slot``."""
    n = hop.shape[0]
    out[:] = 0.0
    for d in range(n):
        for v in range(n):
            slot = hop[d, v]
            if slot >= 0:
                out[slot] += 1.0
    for v in range(n):
        for slot in range(indptr[v], indptr[v + 1]):
            out[slot] = out[slot] / (n - 1)


@jit
def next_slot_nb(hop, goal, decisions, key, j, vertex):
    """CSR slot target ``j`` leaves ``vertex`` by, drawing a new destination if it needs one."""
    g = goal[j]
    if g == NO_GOAL or g == vertex:
        n = hop.shape[0]
        u = uniform_nb(key, j, decisions[j])
        decisions[j] += 1
        g = np.int64(u * (n - 1))
        if g >= vertex:
            g += 1
        goal[j] = g
    return hop[g, vertex]


@jit
def cross_trip_nb(graph, targets, traffic, speed, key, j):
    """Move target ``j`` ``speed`` along its route across one or more vertices, in place."""
    _, nxt, offset, length, decisions = targets
    remaining = speed
    while offset[j] + remaining >= length[j]:
        remaining -= length[j] - offset[j]
        slot = next_slot_nb(traffic.hop, traffic.goal, decisions, key, j, nxt[j])
        enter_nb(graph, targets, j, slot)
    offset[j] += remaining


@jit
def cross_trip_timed_nb(graph, targets, traffic, speed, key, j, slot):
    """:func:`cross_trip_nb` on roads with speeds: target ``j``, on CSR ``slot``, drives one
    step's time along its route, at ``pace[e] * speed`` on each edge e (module docstring)."""
    _, nxt, offset, length, decisions = targets
    pace = traffic.pace
    remaining = speed  # the step's time left, as distance at RV
    r = pace[slot]
    while offset[j] + remaining * r >= length[j]:
        remaining -= (length[j] - offset[j]) / r
        if remaining < 0.0:  # rounding: the vertex was reached with no time to spare
            remaining = 0.0
        slot = next_slot_nb(traffic.hop, traffic.goal, decisions, key, j, nxt[j])
        enter_nb(graph, targets, j, slot)
        r = pace[slot]
    offset[j] += remaining * r


@jit
def slot_of_nb(graph, u, v, edge_length):
    """CSR slot of the edge u -> v of length ``edge_length`` (the first to v if none has it)."""
    return graph.indptr[u] + leaving_rank_nb(graph.indptr, graph.indices, graph.lengths, u, v,
                                             edge_length)  # fmt: skip


@jit
def advance_trips_nb(graph, targets, traffic, speed, key, out):
    """Move every target ``speed`` along its route and write its position into ``out`` (M, 2).

    Parameters
    ----------
    graph : Graph
        The CSR road graph.
    targets : TargetState
        Edge states; updated (``decisions`` counts destination draws).
    traffic : Traffic
        Its ``hop`` (V, V) route table and ``pace`` (2E,) (if not empty: roads with
        speeds) are read and ``goal`` (M,) updated.
    speed : float
        RV, field units per step (the cap: on roads with speeds, ``pace * RV`` per step).
    key : uint64
        The branch-choice stream key (destination draws).
    out : ndarray of shape (M, 2)
        Written: the positions after the move, field units.
    """
    xy = graph.xy
    prev, nxt, offset, length, _ = targets
    timed = traffic.pace.shape[0] > 0
    for j in range(prev.shape[0]):
        if timed:
            slot = slot_of_nb(graph, prev[j], nxt[j], length[j])
            off = offset[j] + speed * traffic.pace[slot]
        else:
            slot = -1
            off = offset[j] + speed
        if off < length[j]:
            offset[j] = off
        else:
            if timed:
                cross_trip_timed_nb(graph, targets, traffic, speed, key, j, slot)
            else:
                cross_trip_nb(graph, targets, traffic, speed, key, j)
            off = offset[j]
        f = off / length[j]
        a = prev[j]
        b = nxt[j]
        out[j, 0] = xy[a, 0] + (xy[b, 0] - xy[a, 0]) * f
        out[j, 1] = xy[a, 1] + (xy[b, 1] - xy[a, 1]) * f


@jit
def rank_nb(indptr, indices, vertex, neighbour):
    """Position of the first slot of ``neighbour`` in row ``vertex`` (-1 if absent)."""
    start = indptr[vertex]
    for slot in range(start, indptr[vertex + 1]):
        if indices[slot] == neighbour:
            return slot - start
    return -1


@jit
def leaving_rank_nb(indptr, indices, lengths, vertex, neighbour, edge_length):
    """Position in row ``vertex`` of the slot to ``neighbour`` of length ``edge_length``
    (the first to ``neighbour`` if none has it: parallel roads of other lengths)."""
    start = indptr[vertex]
    first = -1
    for slot in range(start, indptr[vertex + 1]):
        if indices[slot] == neighbour:
            if lengths[slot] == edge_length:
                return slot - start
            if first < 0:
                first = slot - start
    return first


@jit
def observe_nb(graph, targets, observers, target_xy, sensor_range, step, traffic, speed):
    """Count the turns (and road paces) seen in the step that ended at ``step``, in place.

    A target is seen when within ``sensor_range`` of an observer (``dx*dx +
    dy*dy <= SR*SR``, as the metric). Seen on u -> v after step ``step - 1``
    and on v -> w now (w may equal u), it adds 1 to the count of (v, from u,
    to w). When learning speeds (``traffic.pace_n`` not empty), seen on u -> v
    after step ``step - 1`` at offset s0 and on u -> v now at s1 >= s0, it adds
    ``min(1, (s1 - s0) / speed)`` to ``pace_seen`` and 1 to ``pace_n`` of that
    slot (``speed``: RV, field units per step). Then every target seen now has
    its edge, offset and ``step`` stored.
    """
    indptr = graph.indptr
    indices = graph.indices
    prev, nxt, offset, length, _ = targets
    speeds = traffic.pace_n.shape[0] > 0 and speed > 0.0
    pair_ptr = traffic.pair_ptr
    counts = traffic.counts
    seen_prev = traffic.seen_prev
    seen_next = traffic.seen_next
    seen_step = traffic.seen_step
    r2 = sensor_range * sensor_range
    for j in range(prev.shape[0]):
        if not seen_nb(observers, target_xy[j, 0], target_xy[j, 1], r2):
            continue
        v = prev[j]
        # the graph has no loops, so a target still on its edge never has seen_next == prev
        if seen_step[j] == step - 1 and seen_next[j] == v:
            degree = indptr[v + 1] - indptr[v]
            a = rank_nb(indptr, indices, v, seen_prev[j])
            b = leaving_rank_nb(indptr, indices, graph.lengths, v, nxt[j], length[j])
            if a >= 0 and b >= 0:
                counts[pair_ptr[v] + a * degree + b] += 1.0
        if speeds:
            if (
                seen_step[j] == step - 1 and seen_prev[j] == v and seen_next[j] == nxt[j]
                and offset[j] >= traffic.seen_offset[j]
            ):  # fmt: skip
                slot = slot_of_nb(graph, v, nxt[j], length[j])
                traffic.pace_seen[slot] += min(1.0, (offset[j] - traffic.seen_offset[j]) / speed)
                traffic.pace_n[slot] += 1.0
            traffic.seen_offset[j] = offset[j]
        seen_prev[j] = prev[j]
        seen_next[j] = nxt[j]
        seen_step[j] = step
