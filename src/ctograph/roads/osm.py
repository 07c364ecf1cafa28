"""OpenStreetMap files (``.osm``, ``.osm.bz2``, ``.osm.gz``, ``.osm.pbf``) through pyosmium.

Only drivable roads are read, by osmnx's ``network_type="drive"`` rule:
ways whose ``highway`` is one of :data:`DRIVE`, that are not areas, not
closed to motor vehicles or to the public (``access=private``/``no``) and
not parking aisles, driveways or emergency accesses. A way is split at
every node it shares with another kept way (the junctions) and at its
ends; the nodes in between are its shape, so curved roads keep their
length. Each piece keeps its way's ``highway`` class and ``maxspeed``
(:func:`ctograph.roads.speeds.parse_maxspeed`; missing ones are filled in by
the builder, :func:`ctograph.roads.speeds.fill_speeds`). pyosmium
(``osmium``) comes with the ``roads`` extra.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ctograph.graph import GraphError
from ctograph.roads.network import Network
from ctograph.roads.speeds import parse_maxspeed

__all__ = ["ATTRIBUTION", "DRIVE", "read_osm"]

ATTRIBUTION = "(c) OpenStreetMap contributors"
DRIVE = frozenset(
    {
        "motorway", "motorway_link", "trunk", "trunk_link", "primary", "primary_link",
        "secondary", "secondary_link", "tertiary", "tertiary_link", "unclassified",
        "residential", "living_street", "road", "busway",
    }
)  # fmt: skip
_NO = frozenset({"no", "private"})
_SERVICE_EXCLUDED = frozenset(
    {"alley", "driveway", "emergency_access", "parking", "parking_aisle", "private"}
)


def is_drivable(tags) -> bool:
    """Whether a way with these tags (a mapping) is a drivable road."""
    if tags.get("highway") not in DRIVE or tags.get("area") == "yes":
        return False
    if tags.get("access") in _NO or tags.get("motor_vehicle") == "no":
        return False
    if tags.get("motorcar") == "no" or tags.get("service") in _SERVICE_EXCLUDED:
        return False
    return True


def read_osm(path) -> Network:
    """The drivable roads of an OpenStreetMap file as a geographic Network (module docstring)."""
    path = Path(path)
    source = f"graph file {str(path)!r}"
    try:
        import osmium
    except ImportError:
        raise GraphError(
            f"{source}: reading OpenStreetMap files needs pyosmium (pip install 'ctograph[roads]')"
        ) from None

    ways: list[list[int]] = []
    tags: list[tuple[str, float]] = []  # per way: highway class, stated km/h (NaN: none)
    where: dict[int, tuple[float, float]] = {}

    class Handler(osmium.SimpleHandler):
        def way(self, w):
            if not is_drivable(w.tags):
                return
            refs = []
            for n in w.nodes:
                if not n.location.valid():
                    continue
                refs.append(n.ref)
                where[n.ref] = (n.location.lon, n.location.lat)
            if len(refs) >= 2:
                ways.append(refs)
                tags.append((w.tags.get("highway"), parse_maxspeed(w.tags.get("maxspeed"))))

    try:
        Handler().apply_file(str(path), locations=True)
    except RuntimeError as exc:  # osmium's own errors (bad format, truncated file)
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else "unreadable"
        raise GraphError(f"{source} is not a valid OpenStreetMap file: {first}") from None
    if not ways:
        raise GraphError(f"{source} has no drivable road (highway=residential, primary, ...)")
    uses: dict[int, int] = {}
    for refs in ways:
        for r in refs:
            uses[r] = uses.get(r, 0) + 1
        uses[refs[0]] += 1  # the ends of a way are junctions too
        uses[refs[-1]] += 1
    junctions = sorted(r for r, c in uses.items() if c > 1)
    index = {r: i for i, r in enumerate(junctions)}
    xy = np.array([where[r] for r in junctions], dtype=np.float64)
    pairs, shapes, kph, highway = [], [], [], []
    for refs, (cls, speed) in zip(ways, tags, strict=True):
        start = 0
        for k in range(1, len(refs)):
            if refs[k] in index:
                piece = refs[start : k + 1]
                pairs.append((index[piece[0]], index[piece[-1]]))
                shapes.append(
                    np.array([where[r] for r in piece], dtype=np.float64)
                    if len(piece) > 2
                    else None
                )
                kph.append(speed)
                highway.append(cls)
                start = k
    return Network(
        xy=xy,
        edges=np.array(pairs, dtype=np.int64),
        shapes=tuple(shapes),
        lengths=np.full(len(pairs), np.nan),
        crs="EPSG:4326",
        geographic=True,
        source=source,
        notes=(f"read {len(ways)} drivable OpenStreetMap ways",),
        attribution=ATTRIBUTION,
        kph=np.array(kph, dtype=np.float64) if np.isfinite(kph).any() else None,
        highway=tuple(highway),
    )
