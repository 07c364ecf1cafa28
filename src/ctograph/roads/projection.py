"""Longitude/latitude to metres: the local UTM zone, through pyproj.

A geographic map is never read as flat: its points go to the Universal
Transverse Mercator zone of the map's centre (WGS 84, EPSG 326zz north of
the equator, 327zz south of it), where distances are true to within 0.1 %
over a zone. pyproj comes with the ``roads`` extra
(``pip install 'ctograph[roads]'``); a projected map needs nothing extra.
"""

from __future__ import annotations

import math

import numpy as np

from ctograph.graph import GraphError

__all__ = ["is_geographic", "to_utm", "utm_epsg"]

_GEOGRAPHIC_NAMES = {
    "epsg:4326",
    "wgs84",
    "wgs 84",
    "crs84",
    "ogc:crs84",
    "urn:ogc:def:crs:ogc:1.3:crs84",
    "urn:ogc:def:crs:epsg::4326",
    "+init=epsg:4326",
    "epsg:4258",
    "epsg:4269",
}
_NEEDS = "needs pyproj (pip install 'ctograph[roads]')"


def is_geographic(crs: str) -> bool:
    """Whether ``crs`` (any text pyproj understands) is longitude/latitude.

    Common names are recognised without pyproj; anything else is asked of
    pyproj when it is installed, and taken as projected otherwise.
    """
    name = crs.strip().lower()
    if not name:
        return False
    if name in _GEOGRAPHIC_NAMES or "+proj=longlat" in name or "+proj=latlong" in name:
        return True
    try:
        from pyproj import CRS
        from pyproj.exceptions import CRSError
    except ImportError:
        return False
    try:
        return bool(CRS.from_user_input(crs).is_geographic)
    except CRSError:
        return False


def utm_epsg(lon: float, lat: float) -> int:
    """EPSG code of the WGS 84 UTM zone holding ``(lon, lat)`` (degrees)."""
    zone = min(60, int(math.floor((lon + 180.0) / 6.0)) + 1)
    return (32600 if lat >= 0 else 32700) + zone


def to_utm(lonlat: np.ndarray, crs: str, where: str) -> tuple[np.ndarray, str]:
    """Project (K, 2) longitude/latitude points to the UTM zone of their centre.

    Parameters
    ----------
    lonlat : ndarray of shape (K, 2), float64
        Longitude, latitude in degrees of ``crs`` (WGS 84 when ``crs`` is empty).
    crs : str
        The source's geographic reference system.
    where : str
        Named in errors.

    Returns
    -------
    xy : ndarray of shape (K, 2), float64
        Easting, northing in metres.
    crs : str
        ``"EPSG:326zz"`` or ``"EPSG:327zz"``.
    """
    lon, lat = lonlat[:, 0], lonlat[:, 1]
    if (np.abs(lon) > 180.0).any() or (np.abs(lat) > 90.0).any():
        raise GraphError(
            f"{where}: coordinates are said to be longitude/latitude but some lie outside "
            "[-180, 180] x [-90, 90]"
        )
    if (lat < -80.0).any() or (lat > 84.0).any():
        raise GraphError(f"{where}: UTM covers latitudes -80 to 84 degrees; this map lies beyond")
    try:
        from pyproj import CRS, Transformer
        from pyproj.exceptions import CRSError
    except ImportError:
        raise GraphError(f"{where}: is in longitude/latitude; projecting it {_NEEDS}") from None
    centre_lon = 0.5 * (float(lon.min()) + float(lon.max()))
    centre_lat = 0.5 * (float(lat.min()) + float(lat.max()))
    code = utm_epsg(centre_lon, centre_lat)
    try:
        source = CRS.from_user_input(crs or "EPSG:4326")
    except CRSError as exc:
        raise GraphError(f"{where}: crs {crs!r} is not understood ({exc})") from None
    transformer = Transformer.from_crs(source, CRS.from_epsg(code), always_xy=True)
    x, y = transformer.transform(lon, lat)
    xy = np.column_stack([np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)])
    if not np.isfinite(xy).all():
        raise GraphError(f"{where}: some points cannot be projected to EPSG:{code}")
    return xy, f"EPSG:{code}"
