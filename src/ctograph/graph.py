"""The road graph (docs/model.md §1), stored as flat arrays.

A :class:`RoadGraph` is undirected, connected, with straight edges whose
length is their Euclidean length. Adjacency is kept in CSR form so that the
compiled proper walk it without touching Python objects: the neighbours of
vertex ``u`` are ``indices[indptr[u]:indptr[u + 1]]`` and the length of the
edge to each of them is the matching entry of ``lengths``. Neighbours are
sorted by vertex index, which fixes the meaning of "the k-th neighbour".

Every array of a RoadGraph is read-only: a graph is shared by every run of a
process (and handed to controllers), so nothing may change it in place.
Real road maps are read by :mod:`ctograph.roads`, which builds RoadGraphs
through :func:`from_edges`.
"""

from __future__ import annotations

import functools
import hashlib
from dataclasses import dataclass, field

import numpy as np

from ctograph._kernels.state import Graph


class GraphError(ValueError):
    """A graph could not be built or loaded; the message says why and what to do."""


@dataclass(frozen=True, eq=False)
class RoadGraph:
    """An undirected planar road graph in CSR form.

    Attributes
    ----------
    xy : ndarray of shape (V, 2), float64
        Vertex coordinates, field units.
    indptr : ndarray of shape (V + 1,), int64
        CSR row pointers.
    indices : ndarray of shape (2E,), int64
        CSR column indices (neighbour vertex), sorted within each row.
    lengths : ndarray of shape (2E,), float64
        Length of the edge ``u -> indices[slot]`` for each CSR slot, field units.
    edges : ndarray of shape (E, 2), int64
        Each undirected edge once, as ``(u, v)`` with ``u < v``, sorted.
    notes : tuple of str
        Human-readable notes on how the graph was made (e.g. what was dropped).
    extent : tuple of 2 float, optional
        ``(width, height)`` of the field the graph was built for (field units);
        ``None`` when the graph does not say (e.g. one made by :func:`from_edges`).
    crs : str
        Coordinate reference system of the source after projection (e.g.
        ``"EPSG:32635"``), ``""`` when the coordinates have none.
    origin : tuple of 2 float
        Where field point (0, 0) lies in ``crs`` coordinates (metres); field
        coordinates are ``crs`` coordinates minus ``origin``.
    attribution : str
        Credit owed to the source data (e.g. "(c) OpenStreetMap contributors"),
        shown on figures.
    speeds : ndarray of shape (2E,), float64, optional
        The road speed of each CSR slot (the straight piece ``u -> indices[slot]``),
        field units per second (m/s for a map kept in metres), > 0; ``None`` when
        the source states none (:mod:`ctograph.roads.speeds`). Read by the
        ``trips`` motion and the predictors when ``Scenario.road_speeds`` is
        ``"map"`` (docs/traffic.md).
    """

    xy: np.ndarray
    indptr: np.ndarray
    indices: np.ndarray
    lengths: np.ndarray
    edges: np.ndarray
    notes: tuple[str, ...] = field(default=())
    extent: tuple[float, float] | None = None
    crs: str = ""
    origin: tuple[float, float] = (0.0, 0.0)
    attribution: str = ""
    speeds: np.ndarray | None = None

    def __post_init__(self):
        for name, dtype in _ARRAYS.items():
            object.__setattr__(self, name, _frozen(getattr(self, name), dtype))
        if self.speeds is not None:
            speeds = _frozen(self.speeds, np.float64)
            if speeds.shape != self.lengths.shape or not (np.isfinite(speeds) & (speeds > 0)).all():
                raise GraphError(
                    f"speeds: must be one finite speed > 0 per CSR slot, shape "
                    f"{self.lengths.shape}; got shape {speeds.shape}"
                )
            object.__setattr__(self, "speeds", speeds)

    @functools.cached_property
    def digest(self) -> str:
        """sha256 (hex) of the arrays that fix a world: coordinates, adjacency and, where the
        graph has them, road speeds (a graph without speeds has the digest it always had)."""
        h = hashlib.sha256(b"ctograph.RoadGraph/1")
        names = ("xy", "indptr", "indices", "lengths") + (("speeds",) if self.has_speeds else ())
        for name in names:
            a = getattr(self, name)
            h.update(f"{name}{a.shape}".encode())
            h.update(a.tobytes())
        return h.hexdigest()

    @property
    def has_speeds(self) -> bool:
        """Whether the graph states a speed per road (:attr:`speeds`)."""
        return self.speeds is not None

    @functools.cached_property
    def csr(self) -> Graph:
        """The arrays the kernels walk, as one record ``Graph(xy, indptr, indices, lengths)``."""
        return Graph(self.xy, self.indptr, self.indices, self.lengths)

    @property
    def n_vertices(self) -> int:
        return int(self.xy.shape[0])

    @property
    def n_edges(self) -> int:
        return int(self.edges.shape[0])

    @property
    def degree(self) -> np.ndarray:
        """Vertex degrees, shape (V,), int64."""
        return np.diff(self.indptr)

    @property
    def edge_lengths(self) -> np.ndarray:
        """Length of each undirected edge of :attr:`edges`, shape (E,), float64."""
        d = self.xy[self.edges[:, 1]] - self.xy[self.edges[:, 0]]
        return np.hypot(d[:, 0], d[:, 1])

    @property
    def total_length(self) -> float:
        return float(self.edge_lengths.sum())

    def slot(self, u: int, v: int) -> int:
        """CSR slot of the directed edge ``u -> v``; raises KeyError if absent."""
        row = self.indices[self.indptr[u] : self.indptr[u + 1]]
        k = int(np.searchsorted(row, v))
        if k >= row.size or row[k] != v:
            raise KeyError(f"no edge {u} -> {v}")
        return int(self.indptr[u]) + k

    def to_networkx(self):
        """The graph as a ``networkx.Graph`` with ``x``, ``y`` node attributes."""
        import networkx as nx

        g = nx.Graph()
        for i, (x, y) in enumerate(self.xy):
            g.add_node(i, x=float(x), y=float(y))
        for (u, v), length in zip(self.edges, self.edge_lengths, strict=True):
            g.add_edge(int(u), int(v), length=float(length))
        return g

    def __repr__(self) -> str:
        return f"RoadGraph(n_vertices={self.n_vertices}, n_edges={self.n_edges})"


_ARRAYS = {
    "xy": np.float64,
    "indptr": np.int64,
    "indices": np.int64,
    "lengths": np.float64,
    "edges": np.int64,
}


def _frozen(a, dtype) -> np.ndarray:
    """``a`` as a C-contiguous read-only array of ``dtype``, copied unless it owns its data."""
    out = np.ascontiguousarray(a, dtype=dtype)
    if out.flags.writeable and not out.flags.owndata:
        out = out.copy()
    out.setflags(write=False)
    return out


def from_edges(xy, edges, notes=(), speeds=None, **meta) -> RoadGraph:
    """Build a :class:`RoadGraph` from coordinates and an undirected edge list.

    Duplicate edges and self-proper are removed. The caller guarantees that the
    graph is connected and that no edge has zero length.

    Parameters
    ----------
    xy : array_like of shape (V, 2)
        Vertex coordinates.
    edges : array_like of shape (E, 2), int
        Undirected edges, each once or more, in any orientation.
    notes : sequence of str
        :attr:`RoadGraph.notes`.
    speeds : array_like of shape (E,), optional
        Speed of each given edge (field units per second), the same both ways; of
        repeated edges the first given counts.
    **meta
        ``extent``, ``crs``, ``origin``, ``attribution`` of :class:`RoadGraph`.
    """
    xy = np.array(xy, dtype=np.float64, order="C")
    edges = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    edges = np.sort(edges, axis=1)
    n = xy.shape[0]
    # unique on scalar keys u * n + v: same (sorted) result as unique(axis=0), 5x faster
    proper = edges[:, 0] != edges[:, 1]
    keys, first = np.unique((edges[:, 0] * n + edges[:, 1])[proper], return_index=True)
    edges = np.column_stack([keys // n, keys % n])
    directed = np.concatenate([edges, edges[:, ::-1]])
    order = np.lexsort((directed[:, 1], directed[:, 0]))
    directed = directed[order]
    slot_speeds = None
    if speeds is not None:
        per_edge = np.asarray(speeds, dtype=np.float64).reshape(-1)[proper][first]
        slot_speeds = np.concatenate([per_edge, per_edge])[order]
    indptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(directed[:, 0], minlength=n), out=indptr[1:])
    indices = np.ascontiguousarray(directed[:, 1])
    d = xy[indices] - xy[directed[:, 0]]
    lengths = np.hypot(d[:, 0], d[:, 1])
    return RoadGraph(
        xy=xy,
        indptr=indptr,
        indices=indices,
        lengths=np.ascontiguousarray(lengths),
        edges=np.ascontiguousarray(edges),
        notes=tuple(notes),
        speeds=slot_speeds,
        **meta,
    )


def delaunay(n_vertices: int, width: float, height: float, rng, max_tries: int = 100) -> RoadGraph:
    """The default generator: Delaunay triangulation of uniform random points.

    ``n_vertices`` points are drawn i.i.d. uniform in ``[0, width] x [0, height]``
    and joined by the edges of their Delaunay triangulation
    (``scipy.spatial.Delaunay``). A degenerate draw (duplicate or collinear
    points) is redrawn, at most ``max_tries`` times.

    Parameters
    ----------
    n_vertices : int
        Number of vertices, >= 3.
    width, height : float
        Field size, field units.
    rng : numpy.random.Generator
        The graph stream.
    """
    from scipy.spatial import Delaunay, QhullError

    if n_vertices < 3:
        raise GraphError(f"n_vertices={n_vertices}: must be >= 3 for a Delaunay graph")
    for _ in range(max_tries):
        xy = rng.uniform((0.0, 0.0), (width, height), size=(n_vertices, 2))
        if np.unique(xy, axis=0).shape[0] < n_vertices:
            continue
        try:
            tri = Delaunay(xy)
        except QhullError:
            continue
        if tri.coplanar.size:  # a point left out of the triangulation
            continue
        s = tri.simplices
        edges = np.concatenate([s[:, [0, 1]], s[:, [1, 2]], s[:, [0, 2]]])
        return from_edges(xy, edges, extent=(float(width), float(height)))
    raise GraphError(
        f"could not draw a non-degenerate Delaunay graph of {n_vertices} vertices "
        f"in {max_tries} tries; use more vertices or a larger field"
    )
