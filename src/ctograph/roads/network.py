"""A road network as its source states it, before it becomes a RoadGraph.

Every reader (GraphML, OpenStreetMap, SUMO, networkx) produces a
:class:`Network`; :func:`ctograph.roads.build.build` turns any Network into a
:class:`~ctograph.graph.RoadGraph`. :func:`from_records` is the one place that
reads node and edge attributes (``x``/``y`` or ``lon``/``lat``, ``geometry``,
``length``, the graph's ``crs``), for the GraphML reader (attribute values
as text) and the networkx reader (Python values) alike.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ctograph.graph import GraphError
from ctograph.roads.projection import is_geographic
from ctograph.roads.speeds import parse_highway, parse_maxspeed

__all__ = ["Network", "from_records", "parse_linestring"]

#: Node attribute pairs read as coordinates, in order of preference; the second pair is
#: longitude/latitude whatever the graph's crs says.
_XY = ("x", "y")
_LONLAT = (("lon", "lat"), ("longitude", "latitude"))


@dataclass(frozen=True, eq=False)
class Network:
    """Nodes, roads and their shapes in source coordinates.

    Attributes
    ----------
    xy : ndarray of shape (V, 2), float64
        Node coordinates: metres (or the source's flat unit), or longitude and
        latitude in degrees when :attr:`geographic`.
    edges : ndarray of shape (E, 2), int64
        Roads as pairs of node indices (direction ignored, repeats allowed).
    shapes : tuple of (ndarray of shape (K, 2) or None)
        Per road: its polyline from ``xy[u]`` to ``xy[v]`` (both included), or
        ``None`` for a straight road.
    lengths : ndarray of shape (E,), float64
        The length the source states for each road (metres), NaN where none.
    crs : str
        The source's coordinate reference system, ``""`` when it names none.
    geographic : bool
        Whether :attr:`xy` and the shapes are longitude/latitude.
    source : str
        What was read, for messages (e.g. ``"graph file 'city.graphml'"``).
    notes : tuple of str
        What the reader dropped or assumed.
    attribution : str
        Credit owed to the data, e.g. "(c) OpenStreetMap contributors".
    kph : ndarray of shape (E,), float64, optional
        The speed the source states for each road, km/h, NaN where none
        (:mod:`ctograph.roads.speeds`); ``None``: the source states no speeds.
    highway : tuple of str
        Each road's ``highway`` class (``""`` where unknown); empty if no road has one.
    """

    xy: np.ndarray
    edges: np.ndarray
    shapes: tuple
    lengths: np.ndarray
    crs: str = ""
    geographic: bool = False
    source: str = "network"
    notes: tuple[str, ...] = field(default=())
    attribution: str = ""
    kph: np.ndarray | None = None
    highway: tuple[str, ...] = ()

    @property
    def n_nodes(self) -> int:
        return int(self.xy.shape[0])

    @property
    def n_edges(self) -> int:
        return int(self.edges.shape[0])


def _number(value, where: str) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError, OverflowError):
        raise GraphError(f"{where}: {value!r} is not a number") from None
    if not math.isfinite(x):
        raise GraphError(f"{where}: {value!r} is not finite")
    return x


_LINESTRING = re.compile(r"^\s*LINESTRING\s*\((.*)\)\s*$", re.IGNORECASE | re.DOTALL)


def parse_linestring(text: str, where: str) -> np.ndarray:
    """The (K, 2) points of a WKT ``LINESTRING (x y, x y, ...)`` (osmnx's ``geometry``)."""
    m = _LINESTRING.match(text)
    if m is None:
        raise GraphError(f"{where}: geometry {text[:40]!r} is not a WKT LINESTRING")
    points = []
    for pair in m.group(1).split(","):
        parts = pair.split()
        if len(parts) < 2:
            raise GraphError(f"{where}: geometry point {pair.strip()!r} has no x and y")
        points.append((_number(parts[0], where), _number(parts[1], where)))
    if len(points) < 2:
        raise GraphError(f"{where}: geometry has fewer than 2 points")
    return np.array(points, dtype=np.float64)


def _shape(value, where: str) -> np.ndarray | None:
    if value is None:
        return None
    if isinstance(value, str):
        return parse_linestring(value, where) if value.strip() else None
    coords = getattr(value, "coords", value)  # a shapely LineString, or a list of points
    try:
        pts = np.array([(_number(p[0], where), _number(p[1], where)) for p in coords])
    except (TypeError, IndexError):
        raise GraphError(f"{where}: geometry {value!r} is not a sequence of (x, y)") from None
    if pts.shape[0] < 2:
        raise GraphError(f"{where}: geometry has fewer than 2 points")
    return pts


def _orient(pts: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``pts`` running from ``a`` to ``b``, its ends set to exactly ``a`` and ``b``."""
    forward = np.hypot(*(pts[0] - a)) + np.hypot(*(pts[-1] - b))
    backward = np.hypot(*(pts[-1] - a)) + np.hypot(*(pts[0] - b))
    if backward < forward:
        pts = pts[::-1]
    pts = pts.copy()
    pts[0], pts[-1] = a, b
    return pts


def from_records(
    nodes: Iterable[tuple[Any, dict]],
    edges: Iterable[tuple[Any, Any, dict]],
    graph_attrs: dict,
    source: str,
) -> Network:
    """A Network from node records ``(id, attrs)`` and edge records ``(u, v, attrs)``.

    Node coordinates are ``x``/``y`` (longitude/latitude if the graph's ``crs``
    attribute names a geographic system) or else ``lon``/``lat``
    (``longitude``/``latitude``). An edge's ``geometry`` (WKT text, a shapely
    LineString or a sequence of points) gives its shape, ``length`` its stated
    length, ``speed_kph`` (osmnx's) or else ``maxspeed`` its speed (km/h;
    :func:`~ctograph.roads.speeds.parse_maxspeed`), ``highway`` its class.
    Node ids must be distinct; an edge must name existing nodes.

    Raises
    ------
    GraphError
        One line naming ``source`` and the node or edge at fault.
    """
    crs = str(graph_attrs.get("crs", "") or "").strip()
    geographic = is_geographic(crs)
    index: dict[Any, int] = {}
    coords = []
    lonlat_used = False
    for node, data in nodes:
        if node in index:
            raise GraphError(f"{source}: node id {node!r} appears twice (node ids must be unique)")
        where = f"{source}: node {node!r}"
        if "x" in data and "y" in data:
            keys = _XY
        else:
            keys = next((k for k in _LONLAT if k[0] in data and k[1] in data), None)
            if keys is None:
                raise GraphError(
                    f"{where} has no 'x'/'y' attributes (every node needs numeric x and y, "
                    "or lon and lat)"
                )
            lonlat_used = True
        index[node] = len(coords)
        coords.append((_number(data[keys[0]], where), _number(data[keys[1]], where)))
    if not coords:
        raise GraphError(f"{source} has no nodes")
    xy = np.array(coords, dtype=np.float64)
    pairs, shapes, lengths, kph, highway = [], [], [], [], []
    for a, b, data in edges:
        where = f"{source}: edge {a!r} - {b!r}"
        try:
            u, v = index[a], index[b]
        except KeyError as exc:
            raise GraphError(
                f"{where} names node {exc.args[0]!r}, which is not in the file"
            ) from None
        pts = _shape(data.get("geometry"), where)
        shapes.append(None if pts is None else _orient(pts, xy[u], xy[v]))
        length = data.get("length")
        lengths.append(np.nan if length is None else _number(length, f"{where}: length"))
        pairs.append((u, v))
        speed = _speed(data, where)
        kph.append(speed)
        highway.append(parse_highway(data.get("highway")))
    notes = ()
    if lonlat_used and not geographic:
        geographic = True
        notes = ("nodes carry lon/lat: read as degrees of WGS 84",)
        crs = crs or "EPSG:4326"
    return Network(
        xy=xy,
        edges=np.array(pairs, dtype=np.int64).reshape(-1, 2),
        shapes=tuple(shapes),
        lengths=np.array(lengths, dtype=np.float64),
        crs=crs,
        geographic=geographic,
        source=source,
        notes=notes,
        attribution=str(graph_attrs.get("attribution", "") or ""),
        kph=np.array(kph, dtype=np.float64) if any(np.isfinite(kph)) else None,
        highway=tuple(highway) if any(highway) else (),
    )


def _speed(data: dict, where: str) -> float:
    """km/h an edge record states: ``speed_kph`` (a number), else ``maxspeed``; NaN if none."""
    value = data.get("speed_kph")
    if value is not None and str(value).strip() not in ("", "nan"):
        x = _number(value, f"{where}: speed_kph")
        if x <= 0:
            raise GraphError(f"{where}: speed_kph={value!r} must be > 0")
        return x
    return parse_maxspeed(data.get("maxspeed"))
