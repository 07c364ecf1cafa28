"""Targets: ground vehicles moving along the road graph (docs/model.md §2).

A target's state is the edge it is on, ``prev -> next`` (u -> v), and its
offset s in [0, length) from ``prev``. Each step it advances exactly
``target_speed`` along the graph; at a vertex it takes a uniformly random
neighbour (U-turns included unless ``u_turns`` is false and the vertex has
degree > 1), carrying the distance left over across as many vertices as
needed. The k-th branch choice of target j uses the counter-based draw
``uniform(branches_key, j, k)``, so trajectories depend only on the seed.
"""

from __future__ import annotations

import numpy as np

from ctograph._kernels.random import uniform_np
from ctograph._kernels.state import TargetState
from ctograph._kernels.targets import advance_nb, positions_nb
from ctograph.graph import RoadGraph

__all__ = ["TargetState", "advance", "advance_np", "place", "positions", "positions_np"]


def place(graph: RoadGraph, n_targets: int, rng: np.random.Generator) -> TargetState:
    """Start positions: uniform on the graph (docs/model.md §2).

    Edge with probability proportional to its length, offset uniform along it,
    direction uniform.
    """
    edge_lengths = graph.edge_lengths
    edge = rng.choice(graph.n_edges, size=n_targets, p=edge_lengths / edge_lengths.sum())
    flip = rng.integers(0, 2, size=n_targets).astype(bool)
    a = graph.edges[edge, 0]
    b = graph.edges[edge, 1]
    prev = np.where(flip, b, a).astype(np.int64)
    nxt = np.where(flip, a, b).astype(np.int64)
    length = edge_lengths[edge].astype(np.float64)
    offset = rng.uniform(0.0, 1.0, size=n_targets) * length
    offset = np.minimum(offset, np.nextafter(length, 0.0))
    return TargetState(prev, nxt, offset, length, np.zeros(n_targets, dtype=np.int64))


def advance_np(graph: RoadGraph, state: TargetState, speed: float, u_turns: bool, key: int):
    """Readable NumPy twin of ``_kernels.targets.advance_nb``; updates ``state`` in place.

    ``graph`` is a :class:`RoadGraph` or its kernel record ``Graph``.
    """
    indptr, indices, lengths = graph.indptr, graph.indices, graph.lengths
    remaining = np.full(state.n_targets, float(speed))
    passing = state.offset + remaining >= state.length
    while passing.any():
        j = np.flatnonzero(passing)
        remaining[j] -= state.length[j] - state.offset[j]
        u = uniform_np(key, j, state.decisions[j])
        state.decisions[j] += 1
        vertex = state.next[j]
        came_from = state.prev[j]
        start = indptr[vertex]
        degree = indptr[vertex + 1] - start
        free = u_turns | (degree == 1)
        k = np.where(free, (u * degree).astype(np.int64), (u * (degree - 1)).astype(np.int64))
        slot = start + k
        if not u_turns:
            # the k-th neighbour other than came_from: skip its slot
            slot = slot + (~free & (k >= _rank(indices, start, came_from)))
        state.prev[j] = vertex
        state.next[j] = indices[slot]
        state.length[j] = lengths[slot]
        state.offset[j] = 0.0
        passing[j] = remaining[j] >= state.length[j]
    state.offset[:] += remaining


def _rank(indices, start, vertex):
    """Position of ``vertex`` within each CSR row starting at ``start`` (it is present)."""
    rank = np.zeros(start.shape, dtype=np.int64)
    while True:
        hit = indices[start + rank] == vertex
        if hit.all():
            return rank
        rank += ~hit


def advance(
    graph: RoadGraph,
    state: TargetState,
    speed: float,
    u_turns: bool,
    key: int,
    backend: str = "numba",
):
    """Advance every target one step of length ``speed``, in place."""
    if backend == "numba":
        advance_nb(graph.csr, state, float(speed), bool(u_turns), np.uint64(key))
    elif backend == "numpy":
        advance_np(graph, state, speed, u_turns, key)
    else:
        raise ValueError(f"backend={backend!r}: must be 'numba' or 'numpy'")


def positions_np(graph: RoadGraph, state: TargetState) -> np.ndarray:
    """NumPy twin of the compiled kernel: target positions, shape (M, 2)."""
    f = (state.offset / state.length)[:, None]
    a = graph.xy[state.prev]
    b = graph.xy[state.next]
    return a + (b - a) * f


def positions(graph: RoadGraph, state: TargetState, backend: str = "numba") -> np.ndarray:
    """Target positions, shape (M, 2), field units."""
    if backend == "numpy":
        return positions_np(graph, state)
    out = np.empty((state.n_targets, 2))
    positions_nb(graph.xy, state, out)
    return out
