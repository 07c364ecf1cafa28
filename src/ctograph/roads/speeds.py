"""Road speeds: OpenStreetMap ``maxspeed`` values read, and missing ones filled in.

Every reader states, per road, the speed its source gives (km/h, NaN where it
gives none) and the road's ``highway`` class (``""`` where unknown);
:func:`fill_speeds` then completes them as osmnx's ``add_edge_speeds`` does:

1. a road with a stated speed keeps it;
2. a road without one gets the mean of the stated speeds of its ``highway``
   class in the same map;
3. a class with no stated speed at all gets :data:`DEFAULT_KPH` of its class
   (the mean of all stated speeds of the map for a class not in the table);
4. a map that states no speed on any road has no speeds (``None``): its
   targets drive at the scenario's ``target_speed`` everywhere.

``maxspeed`` values (:func:`parse_maxspeed`): a number is km/h (``"50"``),
``"30 mph"`` / ``"20 knots"`` are converted, a list (``"30;50"``, or osmnx's
``"['30', '50']"``) is the mean of its entries, and the implicit values of
the ``XX:zone`` style (``"FI:urban"``, ``"DE:rural"``, ``"RU:motorway"``,
``"DE:zone30"``, ``"FI:living_street"``) are read by :data:`ZONE_KPH`, the
country's own value where :data:`COUNTRY_KPH` lists it. ``"none"``,
``"signals"``, ``"variable"`` and anything else not understood count as not
stated.
"""

from __future__ import annotations

import math
import re

import numpy as np

__all__ = [
    "COUNTRY_KPH",
    "DEFAULT_KPH",
    "KPH",
    "ZONE_KPH",
    "fill_speeds",
    "parse_highway",
    "parse_maxspeed",
]

#: m/s in one km/h.
KPH = 1.0 / 3.6
_MPH = 1.609344
_KNOT = 1.852

#: km/h of a road class whose map states no speed for any road of that class (a
#: rounded European urban reading of each class; osmnx leaves this to its caller).
DEFAULT_KPH = {
    "motorway": 100.0, "motorway_link": 60.0, "trunk": 80.0, "trunk_link": 50.0,
    "primary": 50.0, "primary_link": 40.0, "secondary": 50.0, "secondary_link": 40.0,
    "tertiary": 40.0, "tertiary_link": 30.0, "unclassified": 40.0, "residential": 30.0,
    "living_street": 20.0, "road": 40.0, "busway": 40.0, "service": 20.0,
}  # fmt: skip
#: km/h of the implicit ``XX:<zone>`` values, for a country :data:`COUNTRY_KPH` lacks.
ZONE_KPH = {
    "urban": 50.0, "rural": 90.0, "trunk": 100.0, "motorway": 120.0,
    "living_street": 20.0, "walk": 7.0, "school": 30.0, "bicycle_road": 30.0,
}  # fmt: skip
#: The countries' own implicit values where they differ from :data:`ZONE_KPH`.
COUNTRY_KPH = {
    ("FI", "rural"): 80.0, ("FI", "motorway"): 120.0, ("DE", "rural"): 100.0,
    ("DE", "motorway"): 130.0, ("AT", "rural"): 100.0, ("AT", "motorway"): 130.0,
    ("FR", "rural"): 80.0, ("FR", "motorway"): 130.0, ("IT", "motorway"): 130.0,
    ("RU", "urban"): 60.0, ("RU", "rural"): 90.0, ("RU", "motorway"): 110.0,
    ("UA", "urban"): 50.0, ("UA", "motorway"): 130.0, ("SE", "rural"): 70.0,
    ("SE", "motorway"): 110.0, ("NO", "rural"): 80.0, ("NO", "motorway"): 110.0,
    ("GB", "nsl_single"): 60 * _MPH, ("GB", "nsl_dual"): 70 * _MPH,
    ("GB", "motorway"): 70 * _MPH, ("GB", "urban"): 30 * _MPH,
}  # fmt: skip

_NUMBER = re.compile(r"^\s*(\d+(?:\.\d+)?)\s*(km/h|kmh|kph|mph|knots)?\s*$", re.IGNORECASE)
_ZONE = re.compile(r"^\s*([A-Za-z]{2}):(?:zone:?)?([A-Za-z_]+|\d+)\s*$")


def _one(text: str) -> float:
    m = _NUMBER.match(text)
    if m is not None:
        value = float(m.group(1))
        unit = (m.group(2) or "").lower()
        return value * (_MPH if unit == "mph" else _KNOT if unit == "knots" else 1.0)
    m = _ZONE.match(text)
    if m is not None:
        country, zone = m.group(1).upper(), m.group(2).lower()
        if zone.isdigit():  # "DE:zone30", "DE:zone:30"
            return float(zone)
        if zone.startswith("zone") and zone[4:].isdigit():
            return float(zone[4:])
        return COUNTRY_KPH.get((country, zone), ZONE_KPH.get(zone, math.nan))
    return math.nan


def _items(value) -> list:
    if isinstance(value, list | tuple):
        return list(value)
    text = str(value).strip()
    if text.startswith("[") and text.endswith("]"):  # osmnx writes lists as their repr
        return [t.strip().strip("'\"") for t in text[1:-1].split(",")]
    return text.split(";")


def parse_maxspeed(value) -> float:
    """km/h of an OpenStreetMap ``maxspeed`` value (module docstring); NaN if not stated.

    Examples: ``"50"`` -> 50, ``"30 mph"`` -> 48.28, ``"30;50"`` -> 40,
    ``"FI:urban"`` -> 50, ``"none"`` -> NaN.
    """
    if value is None:
        return math.nan
    if isinstance(value, int | float) and not isinstance(value, bool):
        x = float(value)
        return x if math.isfinite(x) and x > 0 else math.nan
    speeds = [s for s in (_one(str(t)) for t in _items(value) if str(t).strip()) if s > 0]
    return float(np.mean(speeds)) if speeds else math.nan


def parse_highway(value) -> str:
    """The road class of a ``highway`` value: the first of a list; ``""`` if none."""
    if value is None:
        return ""
    items = [str(t).strip() for t in _items(value) if str(t).strip()]
    return items[0] if items else ""


def fill_speeds(kph: np.ndarray, highway: tuple[str, ...]) -> np.ndarray | None:
    """Per road km/h, missing ones filled (module docstring, rules 1-4); None if none stated.

    Parameters
    ----------
    kph : ndarray of shape (E,), float64
        The speed each road's source states, km/h; NaN where none.
    highway : tuple of E str
        Each road's ``highway`` class, ``""`` where unknown.

    Returns
    -------
    ndarray of shape (E,), float64, or None
        km/h of every road, all finite and > 0.
    """
    kph = np.asarray(kph, dtype=np.float64)
    stated = np.isfinite(kph) & (kph > 0)
    if not stated.any():
        return None
    out = np.where(stated, kph, np.nan)
    overall = float(kph[stated].mean())
    classes = np.array(highway, dtype=object)
    for cls in sorted(set(highway)):
        mine = classes == cls
        missing = mine & ~stated
        if not missing.any():
            continue
        known = mine & stated
        if known.any():
            out[missing] = float(kph[known].mean())
        else:
            out[missing] = DEFAULT_KPH.get(cls, overall)
    return out
