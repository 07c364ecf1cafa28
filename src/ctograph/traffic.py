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
    "advance_trips_np",
    "build_traffic",
    "observe_np",
    "route_bytes",
    "traffic_bytes",
    "route_table",
    "route_table_np",
]

#: Target motion models, by the name ``Scenario.target_motion`` takes.
MOTIONS = {"random-walk": RANDOM_WALK, "trips": TRIPS, "sumo": SUMO}
#: Dirichlet pseudo-count of every allowed turn of the ``learned`` predictor: with none
#: seen, the prediction is uniform; each turn seen weighs as much as the prior of one.
LEARN_PRIOR = 1.0
#: Sources of Dijkstra run at once when building the route table (bounds its scratch).
ROUTE_BLOCK = 256


def route_bytes(n_vertices: int) -> int:
    """Memory of the route table of a graph of ``n_vertices``, bytes (int32, V x V)."""
    return 4 * n_vertices * n_vertices


def _adjacency(graph):
    from scipy.sparse import csr_matrix

    v = graph.n_vertices if hasattr(graph, "n_vertices") else graph.xy.shape[0]
    # the shortest of parallel edges: scipy would add duplicates up, so keep the minimum
    rows = np.repeat(np.arange(v), np.diff(graph.indptr))
    order = np.lexsort((graph.lengths, graph.indices, rows))
    r, c, w = rows[order], graph.indices[order], graph.lengths[order]
    first = np.ones(r.shape[0], dtype=bool)
    first[1:] = (r[1:] != r[:-1]) | (c[1:] != c[:-1])
    return csr_matrix((w[first], (r[first], c[first])), shape=(v, v))


def _predecessors(graph):
    """(V, V) int32: ``pred[d, v]``, the vertex after v on a shortest path from v to d."""
    from scipy.sparse.csgraph import dijkstra

    adj = _adjacency(graph)
    v = adj.shape[0]
    pred = np.empty((v, v), dtype=np.int32)
    for lo in range(0, v, ROUTE_BLOCK):
        hi = min(v, lo + ROUTE_BLOCK)
        _, p = dijkstra(adj, directed=False, indices=np.arange(lo, hi), return_predecessors=True)
        pred[lo:hi] = p
    return pred


def route_table(graph) -> np.ndarray:
    """(V, V) int32 ``hop[d, v]``: CSR slot leaving v on a shortest path to d; -1 on the diagonal.

    ``graph`` is a RoadGraph or its ``Graph`` record; it must be connected (every
    road map is: the builder keeps the largest component).
    """
    pred = _predecessors(graph)
    hop = np.empty_like(pred)
    route_slots_nb(graph.indptr, graph.indices, graph.lengths, pred, hop)
    return hop


def route_table_np(graph) -> np.ndarray:
    """NumPy twin of :func:`route_table`'s slot step (same predecessors, same table)."""
    pred = _predecessors(graph)
    hop = np.full(pred.shape, -1, dtype=np.int32)
    for v in range(pred.shape[1]):
        slots = np.arange(graph.indptr[v], graph.indptr[v + 1])
        for d in range(pred.shape[0]):
            p = pred[d, v]
            if p < 0:
                continue
            mine = slots[graph.indices[slots] == p]
            hop[d, v] = mine[np.argmin(graph.lengths[mine])]  # first of the shortest
    return hop


def fresh_shares(graph, hop: np.ndarray) -> np.ndarray:
    """(2E,) float64: per CSR slot of row v, the share of destinations d != v routed by it."""
    out = np.empty(graph.indices.shape[0])
    fresh_shares_nb(graph.indptr, hop, out)
    return out


def build_traffic(
    motion: str, graph, n_targets: int, learn: bool, routes: np.ndarray | None = None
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
        The graph's :func:`route_table`, if already built (trips only).
    """
    kind = MOTIONS[motion]
    i64 = np.zeros(0, dtype=np.int64)
    hop = np.zeros((0, 0), dtype=np.int32)
    goal = i64
    fresh = np.zeros(0)
    if kind == TRIPS:
        hop = route_table(graph) if routes is None else routes
        goal = np.full(n_targets, NO_GOAL, dtype=np.int64)
        fresh = fresh_shares(graph, hop)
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
        float(LEARN_PRIOR),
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
    indices, lengths, hop, goal = graph.indices, graph.lengths, traffic.hop, traffic.goal
    n = hop.shape[0]
    remaining = np.full(state.n_targets, float(speed))
    passing = state.offset + remaining >= state.length
    while passing.any():
        j = np.flatnonzero(passing)
        remaining[j] -= state.length[j] - state.offset[j]
        vertex = state.next[j]
        draw = (goal[j] == NO_GOAL) | (goal[j] == vertex)
        jd = j[draw]
        if jd.size:
            u = uniform_np(key, jd, state.decisions[jd])
            state.decisions[jd] += 1
            g = (u * (n - 1)).astype(np.int64)
            g += g >= vertex[draw]
            goal[jd] = g
        slot = hop[goal[j], vertex].astype(np.int64)
        state.prev[j] = vertex
        state.next[j] = indices[slot]
        state.length[j] = lengths[slot]
        state.offset[j] = 0.0
        passing[j] = remaining[j] >= state.length[j]
    state.offset[:] += remaining


def observe_np(graph, targets, observers, target_xy, sensor_range, step, traffic) -> None:
    """NumPy twin of ``_kernels.traffic.observe_nb``: count the turns seen, in place."""
    from ctograph.metric import covered_np

    seen = covered_np(observers, target_xy, sensor_range)
    indptr, indices, lengths = graph.indptr, graph.indices, graph.lengths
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
