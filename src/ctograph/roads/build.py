"""The one builder from a :class:`~ctograph.roads.network.Network` to a RoadGraph.

In order (docs/model.md §1, "Road maps"):

1. Projection: a geographic network goes to its local UTM zone (metres).
2. Curved roads: a road with a shape becomes a chain of straight pieces
   through its points, so its length is the length of its polyline.
   Consecutive repeated points are dropped; a road left with no length is
   dropped; a closed road (a loop) is kept if it has at least two inner points.
3. Duplicates and parallel roads: a road that repeats another exactly (same
   polyline, either direction, same stated length) is the same road (the two
   directions of a two-way street): it is kept once. Other roads between the
   same two junctions are kept: straight ones that would coincide are split
   at their midpoint.
4. The largest connected component is kept (ties: the one holding the
   earliest node); vertices are the source's nodes in source order, then the
   inner points of the chains, road by road.
5. Speeds: each piece of a chain has its road's speed, the source's or,
   where it states none, filled in by :func:`ctograph.roads.speeds.fill_speeds`
   (the mean of its class, else a default per class); a source that states
   no speed gives a graph without speeds (``RoadGraph.speeds`` None).
6. Field: by default the graph keeps its real coordinates, shifted so that the
   field is its bounding box plus a margin of :data:`MARGIN` times its larger
   side on every side. With ``fit=(width, height)`` it is scaled uniformly
   into that field instead (aspect kept, centred along the axis it does not
   fill), as before real maps were kept in metres.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from ctograph.graph import GraphError, RoadGraph, from_edges
from ctograph.roads.network import Network
from ctograph.roads.projection import to_utm
from ctograph.roads.speeds import KPH, fill_speeds

__all__ = ["BUILDER_VERSION", "MARGIN", "MAX_SPAN", "MIN_SPAN", "build", "projected"]

#: Changes whenever the builder would make another graph of the same source (run keys
#: of maps include it).
BUILDER_VERSION = 1
#: Margin around a map's bounding box, as a fraction of its larger side.
MARGIN = 0.05
#: Largest and smallest extent of a map kept at its real size (metres); as config.MAX_LENGTH.
MAX_SPAN = 1e9
MIN_SPAN = 1e-3


def _project(net: Network) -> tuple[np.ndarray, list, str, list[str]]:
    shaped = [s for s in net.shapes if s is not None]
    if not net.geographic:
        return net.xy, list(net.shapes), net.crs, []
    points = np.concatenate([net.xy, *shaped]) if shaped else net.xy
    projected, crs = to_utm(points, net.crs, net.source)
    xy = projected[: net.n_nodes]
    shapes, at = [], net.n_nodes
    for s in net.shapes:
        if s is None:
            shapes.append(None)
        else:
            shapes.append(projected[at : at + s.shape[0]])
            at += s.shape[0]
    return xy, shapes, crs, [f"projected from {net.crs or 'EPSG:4326'} to {crs} (metres)"]


def projected(net: Network) -> Network:
    """``net`` in metres: a geographic network projected to its UTM zone, others as they are."""
    import dataclasses

    xy, shapes, crs, notes = _project(net)
    if not net.geographic:
        return net
    return dataclasses.replace(
        net, xy=xy, shapes=tuple(shapes), crs=crs, geographic=False, notes=(*net.notes, *notes)
    )


def _polylines(net: Network, xy: np.ndarray, shapes: list):
    """Per kept road: its points without consecutive repeats, and its stated length."""
    out = []
    n_zero = n_dup = 0
    seen = set()
    for e in range(net.n_edges):
        u, v = int(net.edges[e, 0]), int(net.edges[e, 1])
        pts = shapes[e] if shapes[e] is not None else xy[[u, v]]
        keep = np.ones(pts.shape[0], dtype=bool)
        keep[1:] = (pts[1:] != pts[:-1]).any(axis=1)
        pts = pts[keep]
        closed = u == v or np.array_equal(pts[0], pts[-1])
        if pts.shape[0] < 2 or (closed and pts.shape[0] < 4):
            n_zero += 1
            continue
        if (u, pts[0].tobytes()) > (v, pts[-1].tobytes()):
            u, v, pts = v, u, pts[::-1]
        stated = net.lengths[e]
        key = (u, v, pts.tobytes(), round(float(stated), 3) if np.isfinite(stated) else None)
        if key in seen:
            n_dup += 1
            continue
        seen.add(key)
        out.append((u, v, pts, stated, e))
    notes = []
    if n_zero:
        notes.append(f"dropped {n_zero} roads of zero length")
    if n_dup:
        notes.append(f"merged {n_dup} repeated roads (e.g. the two directions of a street)")
    return out, notes


def _chains(n_nodes: int, xy: np.ndarray, roads) -> tuple[np.ndarray, np.ndarray, int]:
    """Vertex coordinates, straight pieces of the chains, each piece's road (index into
    the source's edges), and how many were split."""
    points = [xy]
    pieces = []
    road_of = []
    next_id = n_nodes
    straight = set()
    n_split = 0
    for u, v, pts, _, e in roads:
        inner = pts[1:-1]
        if inner.shape[0] == 0 and (u, v) in straight:
            inner = 0.5 * (pts[:1] + pts[1:])
            n_split += 1
        elif inner.shape[0] == 0:
            straight.add((u, v))
        ids = np.arange(next_id, next_id + inner.shape[0])
        next_id += inner.shape[0]
        points.append(inner)
        chain = np.concatenate([[u], ids, [v]])
        pieces.append(np.column_stack([chain[:-1], chain[1:]]))
        road_of.append(np.full(chain.shape[0] - 1, e, dtype=np.int64))
    coords = np.concatenate(points)
    edges = np.concatenate(pieces) if pieces else np.empty((0, 2), dtype=np.int64)
    roads_of = np.concatenate(road_of) if road_of else np.empty(0, dtype=np.int64)
    return coords, edges.astype(np.int64), roads_of, n_split


def _largest_component(n: int, edges: np.ndarray) -> np.ndarray:
    """Vertices (sorted) of the largest component; ties go to the one of the lowest vertex."""
    adj = coo_matrix((np.ones(edges.shape[0]), (edges[:, 0], edges[:, 1])), shape=(n, n))
    _, labels = connected_components(adj, directed=False)
    sizes = np.bincount(labels)
    best = sizes.max()
    first_vertex = np.full(sizes.size, n)
    np.minimum.at(first_vertex, labels, np.arange(n))
    label = int(np.argmin(np.where(sizes == best, first_vertex, n)))
    return np.flatnonzero(labels == label)


def _fit(xy: np.ndarray, width: float, height: float) -> np.ndarray:
    """Scale uniformly into [0, width] x [0, height], centred; safe for any finite input.

    Returns the points and the scale (field units per source unit).
    """
    half = xy * 0.5  # no overflow in the differences below, even near +-1.8e308
    lo = half.min(axis=0)
    shifted = half - lo  # exact for subnormal inputs
    span = shifted.max(axis=0)
    top = float(span.max())
    if top == 0.0:
        raise GraphError("all vertices lie at one point")
    _, exponent = np.frexp(top)
    unit = np.ldexp(shifted, -int(exponent))  # exact power-of-two rescaling into [0, 1)
    uspan = np.ldexp(span, -int(exponent))
    scale = min(
        width / uspan[0] if uspan[0] > 0 else np.inf,
        height / uspan[1] if uspan[1] > 0 else np.inf,
    )
    out = unit * scale + (np.array([width, height]) - uspan * scale) / 2.0
    np.clip(out, (0.0, 0.0), (width, height), out=out)
    with np.errstate(over="ignore"):
        return out, float(np.ldexp(scale, -int(exponent)) * 0.5)


def build(net: Network, fit: tuple[float, float] | None = None) -> RoadGraph:
    """The RoadGraph of ``net`` (module docstring for each step).

    Parameters
    ----------
    net : Network
    fit : (width, height), optional
        Rescale into this field (field units); by default keep real metres.

    Raises
    ------
    GraphError
        No road of positive length, an extent beyond :data:`MAX_SPAN` or below
        :data:`MIN_SPAN` metres (without ``fit``), or points that cannot be told
        apart once scaled.
    """
    xy, shapes, crs, notes = _project(net)
    notes = list(net.notes) + notes
    roads, more = _polylines(net, xy, shapes)
    notes += more
    if not roads:
        raise GraphError(f"{net.source} has no edge of positive length")
    coords, edges, road_of, n_split = _chains(net.n_nodes, xy, roads)
    if n_split:
        notes.append(f"kept {n_split} parallel straight roads, each split at its midpoint")
    n_inner = coords.shape[0] - net.n_nodes
    keep = _largest_component(coords.shape[0], edges)
    if keep.size < coords.shape[0]:
        in_keep = np.zeros(coords.shape[0], dtype=bool)
        in_keep[keep] = True
        kept_nodes = int(in_keep[: net.n_nodes].sum())
        notes.append(
            f"kept the largest connected component: {kept_nodes} of {net.n_nodes} nodes "
            f"({net.n_nodes - kept_nodes} vertices dropped)"
        )
    remap = np.full(coords.shape[0], -1, dtype=np.int64)
    remap[keep] = np.arange(keep.size)
    edges = remap[edges]
    kept = (edges >= 0).all(axis=1)
    edges = edges[kept]
    road_of = road_of[kept]
    pts = coords[keep]
    if n_inner:
        notes.append(f"curved roads: {n_inner} shape points became vertices")
    meta: dict = {"crs": crs}
    if fit is None:
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        with np.errstate(over="ignore", invalid="ignore"):
            span = hi - lo
        top = float(np.max(span))
        if not np.isfinite(top) or top > MAX_SPAN:
            raise GraphError(
                f"{net.source}: the map spans more than {MAX_SPAN:g} m; "
                "set fit_field = true to rescale it into width x height"
            )
        if top < MIN_SPAN:
            raise GraphError(
                f"{net.source}: the map spans {top:.3g} m, less than {MIN_SPAN:g} m; "
                "set fit_field = true to rescale it into width x height"
            )
        margin = MARGIN * top
        origin = lo - margin
        field = span + 2.0 * margin
        pts = pts - origin
        np.clip(pts, 0.0, field, out=pts)
        meta.update(extent=(float(field[0]), float(field[1])), origin=tuple(map(float, origin)))
        notes.append(f"field {field[0]:.6g} x {field[1]:.6g} m: the bounding box plus a margin")
    else:
        try:
            pts, scale = _fit(pts, *fit)
        except GraphError as exc:
            raise GraphError(f"{net.source}: {exc}") from None
        meta.update(extent=(float(fit[0]), float(fit[1])), crs="")
    d = pts[edges[:, 1]] - pts[edges[:, 0]]
    if not (np.hypot(d[:, 0], d[:, 1]) > 0).all():
        raise GraphError(
            f"{net.source}: some distinct points coincide once placed in the field "
            "(coordinates too close together or too far apart to keep apart)"
        )
    if fit is None:
        notes += _length_note(roads)
        scale = 1.0
    kph = None if net.kph is None else fill_speeds(net.kph, net.highway or ("",) * net.n_edges)
    with np.errstate(over="ignore"):
        speeds = None if kph is None else kph[road_of] * KPH * scale
    if speeds is not None and not (np.isfinite(speeds) & (speeds > 0)).all():
        notes.append("road speeds dropped: they do not fit in the field's units once scaled")
        speeds = None
    if speeds is not None:  # field units per second: metres, or scaled with the map
        stated = np.isfinite(net.kph[road_of]).mean()
        notes.append(f"road speeds: {100 * stated:.1f} % of the pieces stated by the source")
    return from_edges(pts, edges, notes, speeds=speeds, attribution=net.attribution, **meta)


def _length_note(roads) -> list[str]:
    """Road length against the length the source states, over the roads that state one."""
    stated = np.array([r[3] for r in roads])
    ok = np.isfinite(stated)
    source_total = float(stated[ok].sum())
    if source_total <= 0:
        return []
    total = 0.0
    for (_, _, pts, _, _), has in zip(roads, ok, strict=True):
        if has:
            d = np.diff(pts, axis=0)
            total += float(np.hypot(d[:, 0], d[:, 1]).sum())
    change = 100.0 * (total - source_total) / source_total
    return [
        f"road length {total / 1e3:.4g} km against {source_total / 1e3:.4g} km stated by the "
        f"source ({change:+.2f} %)"
    ]
