"""Metres and seconds: a scenario stated in physical units, converted once to the model's.

The model (docs/model.md) counts length in field units and time in steps. A
real map is kept in metres, so its field unit *is* the metre; a scenario
then states how long a step lasts (``seconds_per_step``) and may give its
speeds, duration and update period in seconds, and its sensor as a camera
(flying height and field of view) instead of a radius. :data:`PHYSICAL`
lists these fields; :func:`to_model` computes the model fields they fix,
once, when the :class:`~ctograph.Scenario` is validated; :func:`describe`
states a scenario back in its user's units.

Conversions (``dt = seconds_per_step``):

=====================  ==========================================  ========================
physical field          model field                                 rule
=====================  ==========================================  ========================
observer_speed_mps      observer_speed (m per step)                 ``v * dt``
target_speed_mps        target_speed (RV, m per step)               ``v * dt``
duration_s              n_steps (T)                                 ``max(1, round(t / dt))``
update_period_s         update_rate (UR)                            ``min(1, dt / t)``
altitude + fov_deg      sensor_range (SR, m)                        ``altitude * tan(fov / 2)``
=====================  ==========================================  ========================

The footprint rule is that of a camera looking straight down with a
circular field of view of full angle ``fov_deg``: it sees the disc of that
radius on flat ground.
"""

from __future__ import annotations

import math
from typing import Any

__all__ = ["PHYSICAL", "TWINS", "describe", "footprint_radius", "to_model"]

#: Physical fields (unset at 0) and the model field each one fixes.
TWINS = {
    "observer_speed_mps": "observer_speed",
    "target_speed_mps": "target_speed",
    "duration_s": "n_steps",
    "update_period_s": "update_rate",
    "altitude": "sensor_range",
    "fov_deg": "sensor_range",
}
PHYSICAL = ("seconds_per_step", *TWINS)
#: Physical fields that need ``seconds_per_step``.
_TIMED = ("observer_speed_mps", "target_speed_mps", "duration_s", "update_period_s")


def footprint_radius(altitude: float, fov_deg: float) -> float:
    """Radius (m) of the ground disc a camera looking down sees from ``altitude`` m (full angle)."""
    return altitude * math.tan(math.radians(fov_deg) / 2.0)


def to_model(values: dict[str, Any]) -> dict[str, Any]:
    """The model fields fixed by the physical fields set (non-zero) in ``values``.

    Raises
    ------
    ValueError
        With the one-line reason: a timed field without ``seconds_per_step``,
        or only one of ``altitude`` and ``fov_deg``.
    """
    dt = values["seconds_per_step"]
    out: dict[str, Any] = {}
    for name in _TIMED:
        if values[name] and not dt:
            raise ValueError(
                f"{name}={values[name]!r}: needs seconds_per_step > 0 (how long a step lasts)"
            )
    if values["observer_speed_mps"]:
        out["observer_speed"] = values["observer_speed_mps"] * dt
    if values["target_speed_mps"]:
        out["target_speed"] = values["target_speed_mps"] * dt
    if values["duration_s"]:
        out["n_steps"] = max(1, round(values["duration_s"] / dt))
    if values["update_period_s"]:
        out["update_rate"] = min(1.0, dt / values["update_period_s"])
    if bool(values["altitude"]) != bool(values["fov_deg"]):
        given = "altitude" if values["altitude"] else "fov_deg"
        raise ValueError(
            f"{given}={values[given]!r}: give both altitude (m) and fov_deg (the camera's full "
            "field of view) to set the sensor footprint, or neither"
        )
    if values["altitude"]:
        out["sensor_range"] = footprint_radius(values["altitude"], values["fov_deg"])
    return out


def describe(scenario) -> list[str]:
    """The scenario in its user's units, one line per quantity (empty in the model's units)."""
    dt = scenario.seconds_per_step
    if not dt:
        return []
    lines = [
        f"time: {scenario.n_steps} steps of {dt:g} s = {scenario.n_steps * dt:g} s",
        f"observers: {scenario.observer_speed / dt:.4g} m/s, sensor radius "
        f"{scenario.sensor_range:.4g} m"
        + (
            f" (from {scenario.altitude:g} m altitude, {scenario.fov_deg:g} deg field of view)"
            if scenario.altitude
            else ""
        ),
        f"targets: {scenario.target_speed / dt:.4g} m/s"
        + (" at most: each road at min(that, its speed)" if scenario.road_speeds == "map" else ""),
        f"updates: every {scenario.period * dt:g} s"
        if scenario.update == "periodic"
        else f"updates: lossy, each with probability {scenario.update_rate:g}",
        f"field: {scenario.width:.6g} x {scenario.height:.6g} m",
    ]
    return lines
