"""networkx graphs (osmnx's MultiDiGraph included) read as a Network.

Nodes need ``x``/``y`` (or ``lon``/``lat``); osmnx's ``crs`` graph attribute
says whether they are degrees, and an edge's ``geometry`` (a shapely
LineString, WKT text or a list of points) and ``length`` are used as in a
GraphML file (:func:`~ctograph.roads.network.from_records`).
"""

from __future__ import annotations

from ctograph.graph import GraphError
from ctograph.roads.network import Network, from_records

__all__ = ["is_networkx", "read_networkx"]


def is_networkx(obj) -> bool:
    """Whether ``obj`` is a networkx graph (of any of its four classes)."""
    try:
        import networkx as nx
    except ImportError:  # pragma: no cover - networkx is a core dependency
        return False
    return isinstance(obj, nx.Graph)


def read_networkx(g) -> Network:
    """A Network from a networkx graph (module docstring)."""
    source = f"networkx graph ({g.number_of_nodes()} nodes, {g.number_of_edges()} edges)"
    if g.number_of_nodes() == 0:
        raise GraphError(f"{source} has no nodes")
    edges = g.edges(data=True)
    try:
        return from_records(g.nodes(data=True), edges, dict(g.graph), source)
    except TypeError as exc:
        raise GraphError(f"{source}: {exc}") from None
