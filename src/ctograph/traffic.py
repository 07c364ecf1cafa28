"""Target motion models beyond the random walk, and the turns the command learns (docs/traffic.md).

``Scenario.target_motion`` chooses how targets move (model §2):

- ``random-walk``: uniform turns at every vertex (the paper's model, the default);
- ``trips``: each target drives a shortest path by length to a destination
  vertex drawn uniformly, then draws the next (``_kernels.traffic``).

The routes of trips are one next-hop table for all pairs of vertices,
``hop[d, v]`` (V x V int32: 4 V^2 bytes, 7.6 MB for the 1,381 vertices of
Helsinki), from scipy's Dijkstra run from every vertex, rather than a stored
path per target: it is computed once per graph, shared by every target and
every run on that graph, read in O(1) per vertex passed, and it is also what
the ``oracle`` predictor reads. Per-target paths would need O(M x path
length) memory rebuilt at every trip.

:func:`build_traffic` makes the run's :class:`~ctograph._kernels.state.Traffic`
record; :func:`advance_trips_np` and :func:`observe_np` are the NumPy twins of
the compiled kernels, bit for bit.
"""

from __future__ import annotations

import numpy as np

from ctograph._kernels.random import uniform_np
from ctograph._kernels.state import NO_GOAL, RANDOM_WALK, SUMO, TRIPS, TargetState, Traffic
from ctograph._kernels.traffic import NEVER, fresh_shares_nb, route_slots_nb

__all__ = [
    "LEARN_PRIOR",
    "MOTIONS",
    "PACE_PRIOR",
    "advance_trips_np",
    "advance_trips_timed_np",
    "build_traffic",
    "observe_np",
    "route_bytes",
    "traffic_bytes",
    "route_table",
    "route_table_np",
    "slot_pace",
    "slots_np",
]

#: Target motion models, by the name ``Scenario.target_motion`` takes.
MOTIONS = {"random-walk": RANDOM_WALK, "trips": TRIPS, "sumo": SUMO}
#: Dirichlet pseudo-count of every allowed turn of the ``learned`` predictor: with none
#: seen, the prediction is uniform; each turn seen weighs as much as the prior of one.
LEARN_PRIOR = 1.0
#: Pseudo-count of the prior pace 1 (the road driven at RV) of every road in the ``learned``
#: speed estimate: one road seen once at half RV is estimated at (2 + 0.5) / 3 = 0.83.
PACE_PRIOR = 2.0
#: Sources of Dijkstra run at once when building the route table (bounds its scratch).
ROUTE_BLOCK = 256


def route_bytes(n_vertices: int) -> int:
    """Memory of the route table of a graph of ``n_vertices``, bytes (int32, V x V)."""
    return 4 * n_vertices * n_vertices


def slot_pace(graph, seconds_per_step: float, target_speed: float) -> np.ndarray:
    """(2E,) float64 ``Traffic.pace``: per CSR slot, min(1, speed * seconds_per_step / RV).

    ``graph.speeds`` are field units per second; RV (``target_speed``) field units
    per step. With RV = 0 nothing moves and every pace is 1.
    """
    if graph.speeds is None:
        raise ValueError("the graph has no road speeds")
    if target_speed <= 0:
        return np.ones(graph.speeds.shape[0])
    return np.minimum(1.0, graph.speeds * seconds_per_step / target_speed)


def _weights(graph, pace):
    """Per CSR slot, what a route minimises: the length, or with ``pace`` the time
    (length / pace, in steps at RV: the same order as seconds)."""
    return graph.lengths if pace is None else graph.lengths / pace


def _adjacency(graph, pace=None):
    from scipy.sparse import csr_matrix

    v = graph.n_vertices if hasattr(graph, "n_vertices") else graph.xy.shape[0]
    weights = _weights(graph, pace)
    # the shortest of parallel edges: scipy would add duplicates up, so keep the minimum
    rows = np.repeat(np.arange(v), np.diff(graph.indptr))
    order = np.lexsort((weights, graph.indices, rows))
    r, c, w = rows[order], graph.indices[order], weights[order]
    first = np.ones(r.shape[0], dtype=bool)
    first[1:] = (r[1:] != r[:-1]) | (c[1:] != c[:-1])
    return csr_matrix((w[first], (r[first], c[first])), shape=(v, v))


def _predecessors(graph, pace=None):
    """(V, V) int32: ``pred[d, v]``, the vertex after v on a shortest path from v to d.

    By length (undirected), or with ``pace`` by time: the time of u -> v may
    differ from v -> u, so Dijkstra runs from d over the reversed edges, whose
    tree gives each v its next vertex toward d.
    """
    from scipy.sparse.csgraph import dijkstra

    adj = _adjacency(graph, pace)
    directed = pace is not None
    if directed:
        adj = adj.T.tocsr()
    v = adj.shape[0]
    pred = np.empty((v, v), dtype=np.int32)
    for lo in range(0, v, ROUTE_BLOCK):
        hi = min(v, lo + ROUTE_BLOCK)
        _, p = dijkstra(adj, directed=directed, indices=np.arange(lo, hi), return_predecessors=True)
        pred[lo:hi] = p
    return pred


def route_table(graph, pace: np.ndarray | None = None) -> np.ndarray:
    """(V, V) int32 ``hop[d, v]``: CSR slot leaving v on a shortest path to d; -1 on the diagonal.

    Shortest by length, or with ``pace`` ((2E,), :func:`slot_pace`) by travel
    time ``length / (pace * RV)``. ``graph`` is a RoadGraph or its ``Graph``
    record; it must be connected (every road map is: the builder keeps the
    largest component).
    """
    pred = _predecessors(graph, pace)
    hop = np.empty_like(pred)
    route_slots_nb(graph.indptr, graph.indices, _weights(graph, pace), pred, hop)
    return hop


def route_table_np(graph, pace: np.ndarray | None = None) -> np.ndarray:
    """NumPy twin of :func:`route_table`'s slot step (same predecessors, same table)."""
    pred = _predecessors(graph, pace)
    weights = _weights(graph, pace)
    hop = np.full(pred.shape, -1, dtype=np.int32)
    for v in range(pred.shape[1]):
        slots = np.arange(graph.indptr[v], graph.indptr[v + 1])
        for d in range(pred.shape[0]):
            p = pred[d, v]
            if p < 0:
                continue
            mine = slots[graph.indices[slots] == p]
            hop[d, v] = mine[np.argmin(weights[mine])]  # first of the quickest
    return hop


def fresh_shares(graph, hop: np.ndarray) -> np.ndarray:
    """(2E,) float64: per CSR slot of row v, the share of destinations d != v routed by it."""
    out = np.empty(graph.indices.shape[0])
    fresh_shares_nb(graph.indptr, hop, out)
    return out


def build_traffic(
    motion: str,
    graph,
    n_targets: int,
    learn: bool,
    routes: np.ndarray | None = None,
    pace: np.ndarray | None = None,
    learn_speeds: bool = False,
) -> Traffic:
    """The Traffic record of a run.

    Parameters
    ----------
    motion : {"random-walk", "trips", "sumo"}
        ``Scenario.target_motion``.
    graph : RoadGraph
        The road graph.
    n_targets : int
        M.
    learn : bool
        Whether the command counts the turns it sees (the ``learned`` predictor).
    routes : ndarray of shape (V, V), int32, optional
        The graph's :func:`route_table` (by time if ``pace`` is given), if already
        built (trips only).
    pace : ndarray of shape (2E,), optional
        :func:`slot_pace` of roads with speeds (trips only): targets drive at
        ``pace * RV`` and route by time.
    learn_speeds : bool
        With ``learn``: the command also estimates each slot's pace from what it
        sees (prior pace 1 with pseudo-count :data:`PACE_PRIOR`).
    """
    kind = MOTIONS[motion]
    i64 = np.zeros(0, dtype=np.int64)
    hop = np.zeros((0, 0), dtype=np.int32)
    goal = i64
    fresh = np.zeros(0)
    f64 = np.zeros(0)
    timed = f64
    if kind == TRIPS:
        hop = route_table(graph, pace) if routes is None else routes
        goal = np.full(n_targets, NO_GOAL, dtype=np.int64)
        fresh = fresh_shares(graph, hop)
        if pace is not None:
            timed = np.ascontiguousarray(pace, dtype=np.float64)
    pace_seen, pace_n, seen_offset = f64, f64, f64
    if learn and learn_speeds:
        pace_seen = np.zeros(graph.indices.shape[0])
        pace_n = np.zeros(graph.indices.shape[0])
        seen_offset = np.zeros(n_targets)
    pair_ptr, counts, seen_prev, seen_next, seen_step = i64, np.zeros(0), i64, i64, i64
    if learn:
        degree = np.diff(graph.indptr)
        pair_ptr = np.zeros(degree.shape[0] + 1, dtype=np.int64)
        np.cumsum(degree * degree, out=pair_ptr[1:])
        counts = np.zeros(int(pair_ptr[-1]))
        seen_prev = np.full(n_targets, -1, dtype=np.int64)
        seen_next = np.full(n_targets, -1, dtype=np.int64)
        seen_step = np.full(n_targets, NEVER, dtype=np.int64)
    return Traffic(
        kind, hop, goal, fresh, pair_ptr, counts, seen_prev, seen_next, seen_step,
        float(LEARN_PRIOR), timed, pace_seen, pace_n, seen_offset, float(PACE_PRIOR),
    )  # fmt: skip


def traffic_bytes(motion: str, n_vertices: int, n_edges: int, n_targets: int, learn: bool):
    """Memory of a run's Traffic record, bytes: the route table and the turn counts.

    The turn counts take 8 sum(deg^2) bytes, bounded here by 8 x (2E)^2 / V + 8 x 2E.
    """
    total = 0
    if MOTIONS[motion] == TRIPS:
        total += route_bytes(n_vertices) + 16 * n_edges + 8 * n_targets
    if learn:
        total += 8 * (4 * n_edges * n_edges // max(1, n_vertices) + 2 * n_edges) + 24 * n_targets
    return total


# --------------------------------------------------------------------------------------
# NumPy twins


def advance_trips_np(graph, state: TargetState, traffic: Traffic, speed: float, key: int):
    """Readable NumPy twin of ``_kernels.traffic.advance_trips_nb`` (positions not written)."""
    if traffic.pace.shape[0] > 0:
        advance_trips_timed_np(graph, state, traffic, speed, key)
        return
    remaining = np.full(state.n_targets, float(speed))
    passing = state.offset + remaining >= state.length
    while passing.any():
        j = np.flatnonzero(passing)
        remaining[j] -= state.length[j] - state.offset[j]
        _enter_next_roads(graph, state, traffic, key, j)
        passing[j] = remaining[j] >= state.length[j]
    state.offset[:] += remaining


def _enter_next_roads(graph, state: TargetState, traffic: Traffic, key: int, j: np.ndarray):
    """Targets ``j``, at the end of their edges, take the next road toward their goals.

    A target at its goal (or without one) draws the next goal first, uniformly
    among the other vertices. Returns the CSR slots of the roads entered.
    """
    hop, goal = traffic.hop, traffic.goal
    vertex = state.next[j]
    draw = (goal[j] == NO_GOAL) | (goal[j] == vertex)
    jd = j[draw]
    if jd.size:
        u = uniform_np(key, jd, state.decisions[jd])
        state.decisions[jd] += 1
        g = (u * (hop.shape[0] - 1)).astype(np.int64)
        g += g >= vertex[draw]
        goal[jd] = g
    slot = hop[goal[j], vertex].astype(np.int64)
    state.prev[j] = vertex
    state.next[j] = graph.indices[slot]
    state.length[j] = graph.lengths[slot]
    state.offset[j] = 0.0
    return slot


def slots_np(graph, prev: np.ndarray, nxt: np.ndarray) -> np.ndarray:
    """CSR slots of the edges ``prev[j] -> nxt[j]`` (a RoadGraph has no parallel edges: the
    slot of a pair is unique; CSR keys ``u * V + v`` are sorted)."""
    v = graph.indptr.shape[0] - 1
    rows = np.repeat(np.arange(v), np.diff(graph.indptr))
    return np.searchsorted(rows * v + graph.indices, prev * v + nxt)


def advance_trips_timed_np(graph, state: TargetState, traffic: Traffic, speed: float, key: int):
    """NumPy twin of ``_kernels.traffic.advance_trips_nb`` on roads with speeds."""
    pace = traffic.pace
    remaining = np.full(state.n_targets, float(speed))  # time left, as distance at RV
    r = pace[slots_np(graph, state.prev, state.next)]
    passing = state.offset + remaining * r >= state.length
    while passing.any():
        j = np.flatnonzero(passing)
        remaining[j] -= (state.length[j] - state.offset[j]) / r[j]
        remaining[j] = np.maximum(remaining[j], 0.0)
        slot = _enter_next_roads(graph, state, traffic, key, j)
        r[j] = pace[slot]
        passing[j] = remaining[j] * r[j] >= state.length[j]
    state.offset[:] += remaining * r


def observe_np(
    graph, targets, observers, target_xy, sensor_range, step, traffic, speed=0.0
) -> None:
    """NumPy twin of ``_kernels.traffic.observe_nb``: count the turns (and paces) seen, in place."""
    from ctograph.metric import covered_np

    seen = covered_np(observers, target_xy, sensor_range)
    indptr, indices, lengths = graph.indptr, graph.indices, graph.lengths
    if traffic.pace_n.shape[0] > 0 and speed > 0.0:
        stayed = (
            seen & (traffic.seen_step == step - 1) & (traffic.seen_prev == targets.prev)
            & (traffic.seen_next == targets.next) & (targets.offset >= traffic.seen_offset)
        )  # fmt: skip
        j = np.flatnonzero(stayed)
        slot = slots_np(graph, targets.prev[j], targets.next[j])
        sample = np.minimum(1.0, (targets.offset[j] - traffic.seen_offset[j]) / speed)
        for k in range(j.size):  # in target order, as the kernel adds
            traffic.pace_seen[slot[k]] += sample[k]
            traffic.pace_n[slot[k]] += 1.0
        traffic.seen_offset[seen] = targets.offset[seen]
    turned = seen & (traffic.seen_step == step - 1) & (traffic.seen_next == targets.prev)
    for j in np.flatnonzero(turned):
        v = int(targets.prev[j])
        row = np.arange(indptr[v], indptr[v + 1])
        a = np.flatnonzero(indices[row] == traffic.seen_prev[j])
        to_w = indices[row] == targets.next[j]
        b = np.flatnonzero(to_w & (lengths[row] == targets.length[j]))
        b = b if b.size else np.flatnonzero(to_w)
        if a.size and b.size:
            traffic.counts[traffic.pair_ptr[v] + a[0] * row.size + b[0]] += 1.0
    traffic.seen_prev[seen] = targets.prev[seen]
    traffic.seen_next[seen] = targets.next[seen]
    traffic.seen_step[seen] = step
