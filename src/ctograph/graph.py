"""The road graph (docs/model.md §1), stored as flat arrays.

A :class:`RoadGraph` is undirected, connected, with straight edges whose
length is their Euclidean length. Adjacency is kept in CSR form so that the
compiled loops walk it without touching Python objects: the neighbours of
vertex ``u`` are ``indices[indptr[u]:indptr[u + 1]]`` and the length of the
edge to each of them is the matching entry of ``lengths``. Neighbours are
sorted by vertex index, which fixes the meaning of "the k-th neighbour".
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from pathlib import Path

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
    """

    xy: np.ndarray
    indptr: np.ndarray
    indices: np.ndarray
    lengths: np.ndarray
    edges: np.ndarray
    notes: tuple[str, ...] = field(default=())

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


def from_edges(xy, edges, notes=()) -> RoadGraph:
    """Build a :class:`RoadGraph` from coordinates and an undirected edge list.

    Duplicate edges and self-loops are removed. The caller guarantees that the
    graph is connected and that no edge has zero length.

    Parameters
    ----------
    xy : array_like of shape (V, 2)
        Vertex coordinates.
    edges : array_like of shape (E, 2), int
        Undirected edges, each once or more, in any orientation.
    """
    xy = np.ascontiguousarray(xy, dtype=np.float64)
    edges = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    edges = np.sort(edges, axis=1)
    edges = edges[edges[:, 0] != edges[:, 1]]
    n = xy.shape[0]
    # unique on scalar keys u * n + v: same (sorted) result as unique(axis=0), 5x faster
    keys = np.unique(edges[:, 0] * n + edges[:, 1])
    edges = np.column_stack([keys // n, keys % n])
    directed = np.concatenate([edges, edges[:, ::-1]])
    order = np.lexsort((directed[:, 1], directed[:, 0]))
    directed = directed[order]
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
        return from_edges(xy, edges)
    raise GraphError(
        f"could not draw a non-degenerate Delaunay graph of {n_vertices} vertices "
        f"in {max_tries} tries; use more vertices or a larger field"
    )


def _number(value, what: str) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise GraphError(f"{what}: coordinate {value!r} is not a number") from None
    if not np.isfinite(x):
        raise GraphError(f"{what}: coordinate {value!r} is not finite")
    return x


def from_graphml(path, width: float, height: float) -> RoadGraph:
    """Load a road graph from a GraphML file whose nodes carry ``x`` and ``y``.

    The graph is made undirected and simple (self-loops and zero-length edges
    are dropped), only its largest connected component is kept, and it is
    scaled uniformly (aspect ratio kept) to fit ``[0, width] x [0, height]``,
    centred along the dimension it does not fill. What was dropped is said in
    :attr:`RoadGraph.notes`.

    Raises
    ------
    GraphError
        Missing, empty or malformed file, nodes without numeric ``x``/``y``,
        or fewer than 2 vertices / no edge left.
    """
    import networkx as nx

    path = Path(path)
    if not path.is_file():
        raise GraphError(f"graph file {str(path)!r} does not exist")
    if path.stat().st_size == 0:
        raise GraphError(f"graph file {str(path)!r} is empty")
    try:
        g = nx.read_graphml(path)
    except Exception as exc:  # ElementTree, networkx and KeyError flavours
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise GraphError(f"graph file {str(path)!r} is not valid GraphML: {first}") from None
    if g.number_of_nodes() == 0:
        raise GraphError(f"graph file {str(path)!r} has no nodes")
    nodes = list(g.nodes)
    coords = np.empty((len(nodes), 2))
    for i, node in enumerate(nodes):
        data = g.nodes[node]
        if "x" not in data or "y" not in data:
            raise GraphError(
                f"graph file {str(path)!r}: node {node!r} has no 'x'/'y' attributes "
                "(every node needs numeric x and y)"
            )
        coords[i] = (_number(data["x"], f"node {node!r}"), _number(data["y"], f"node {node!r}"))
    index = {node: i for i, node in enumerate(nodes)}
    simple = nx.Graph()
    simple.add_nodes_from(range(len(nodes)))
    n_zero = 0
    for a, b in g.to_undirected().edges():
        i, j = index[a], index[b]
        if i == j:
            continue
        if np.array_equal(coords[i], coords[j]):
            n_zero += 1
            continue
        simple.add_edge(i, j)
    if simple.number_of_edges() == 0:
        raise GraphError(f"graph file {str(path)!r} has no edge of positive length")
    components = sorted(nx.connected_components(simple), key=len, reverse=True)
    keep = np.array(sorted(c for c in components[0]), dtype=np.int64)
    notes = []
    dropped_v = len(nodes) - keep.size
    if dropped_v:
        kept_e = simple.subgraph(keep.tolist()).number_of_edges()
        notes.append(
            f"kept the largest connected component: {keep.size} of {len(nodes)} vertices, "
            f"{kept_e} of {simple.number_of_edges()} edges ({dropped_v} vertices dropped)"
        )
    if n_zero:
        notes.append(f"dropped {n_zero} zero-length edges")
    remap = -np.ones(len(nodes), dtype=np.int64)
    remap[keep] = np.arange(keep.size)
    sub = simple.subgraph(keep.tolist())
    edges = np.array([(remap[a], remap[b]) for a, b in sub.edges()], dtype=np.int64)
    xy = coords[keep]
    lo = xy.min(axis=0)
    span = xy.max(axis=0) - lo
    scale = min(
        width / span[0] if span[0] > 0 else np.inf,
        height / span[1] if span[1] > 0 else np.inf,
    )
    xy = (xy - lo) * scale
    xy += (np.array([width, height]) - span * scale) / 2.0
    np.clip(xy, (0.0, 0.0), (width, height), out=xy)
    return from_edges(xy, edges, notes)
