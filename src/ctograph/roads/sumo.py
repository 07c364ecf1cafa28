"""SUMO road networks (``.net.xml``, ``.net.xml.gz``) through sumolib.

SUMO nets are projected already (metres). Internal edges (inside junctions)
and edges no passenger car may use are left out; an edge's shape is its
polyline. The two directions of a street are two SUMO edges, usually with
shapes drawn apart: for each pair of junctions the roads kept are as many as
the busier direction has, with that direction's shapes and speeds (an
edge's speed is its fastest lane's, SUMO's ``speed``, in m/s). sumolib comes
with the ``roads`` extra.
"""

from __future__ import annotations

import gzip
from pathlib import Path

import numpy as np

from ctograph.graph import GraphError
from ctograph.roads.network import Network

__all__ = ["read_sumo"]


def read_sumo(path) -> Network:
    """The roads of a SUMO network file as a Network (module docstring)."""
    path = Path(path)
    source = f"graph file {str(path)!r}"
    try:
        import sumolib
    except ImportError:
        raise GraphError(
            f"{source}: reading SUMO networks needs sumolib (pip install 'ctograph[roads]')"
        ) from None
    opener = gzip.open if path.name.lower().endswith(".gz") else open
    try:
        with opener(path, "rb") as f:
            head = f.read(1 << 16)
    except (OSError, EOFError) as exc:
        raise GraphError(f"{source} cannot be read ({exc})") from None
    if b"<!DOCTYPE" in head or b"<!ENTITY" in head:
        raise GraphError(f"{source} declares a document type or entities (refused)")
    try:
        net = sumolib.net.readNet(str(path), withInternal=False)
    except Exception as exc:  # noqa: BLE001 - sax, gzip and sumolib's own errors alike
        text = str(exc).strip()
        first = text.splitlines()[0] if text else type(exc).__name__
        raise GraphError(f"{source} is not a valid SUMO network: {first}") from None
    nodes = net.getNodes()
    if not nodes:
        raise GraphError(f"{source} has no junctions")
    index = {n.getID(): i for i, n in enumerate(nodes)}
    xy = np.array([n.getCoord()[:2] for n in nodes], dtype=np.float64)
    by_pair: dict[tuple[int, int], list] = {}
    for edge in net.getEdges(withInternal=False):
        if edge.getFunction() == "internal" or not edge.allows("passenger"):
            continue
        u, v = index[edge.getFromNode().getID()], index[edge.getToNode().getID()]
        shape = np.array([p[:2] for p in edge.getShape()], dtype=np.float64)
        by_pair.setdefault((u, v), []).append(
            (
                shape if shape.shape[0] > 2 else None,
                3.6 * max(float(lane.getSpeed()) for lane in edge.getLanes()),
            )
        )
    pairs, shapes, kph = [], [], []
    for (u, v), forward in by_pair.items():
        backward = by_pair.get((v, u), [])
        if u > v and len(backward) >= len(forward):
            continue  # this pair is taken from the other direction
        if u < v and len(backward) > len(forward):
            continue
        for shape, speed in forward:
            if shape is not None:
                shape = shape.copy()
                shape[0], shape[-1] = xy[u], xy[v]
            pairs.append((u, v))
            shapes.append(shape)
            kph.append(speed if speed > 0 else np.nan)
    proj = str(getattr(net, "_location", {}).get("projParameter", "") or "")
    crs = proj if proj not in ("", "!") else ""
    return Network(
        xy=xy,
        edges=np.array(pairs, dtype=np.int64).reshape(-1, 2),
        shapes=tuple(shapes),
        lengths=np.full(len(pairs), np.nan),
        crs=crs,
        geographic=False,
        source=source,
        notes=(f"read {len(pairs)} roads of a SUMO network",),
        kph=np.array(kph, dtype=np.float64) if np.isfinite(kph).any() else None,
        highway=("",) * len(pairs),
    )
