"""The configuration of one run: a world and a controller, from a TOML file and overrides.

A run file is TOML. Its top-level keys are fields of :class:`ctograph.Scenario`
(the world); an optional ``[controller]`` table names the controller and sets
its parameters::

    n_observers = 12
    sensor_range = 15.0      # SR, field units
    graph = "roads/city.graphml"   # relative paths: from this file's folder

    [controller]
    name = "hc"
    n_candidates = 200

Values given on the command line override the file, which overrides the
defaults; everything is validated once, by ``Scenario`` and ``ControllerSpec``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ctograph.config import Scenario, read_toml, resolve_paths
from ctograph.constraints import ConfigError
from ctograph.controllers import DEFAULT_CONTROLLER, ControllerSpec

__all__ = ["build_run", "parse_params", "read_run_file"]


def read_run_file(path) -> tuple[dict[str, Any], dict[str, Any]]:
    """The world fields and the ``[controller]`` table of a run file (both unvalidated).

    A relative ``graph`` path is taken from the run file's folder.
    """
    path = Path(path)
    where = f"config={str(path)!r}"
    data = read_toml(path, where)
    controller = data.pop("controller", {})
    if not isinstance(controller, dict):
        raise ConfigError(f"{where}: 'controller' must be a table (name = ..., parameters)")
    names = Scenario.field_names()
    unknown = sorted(set(data) - set(names))
    if unknown:
        raise ConfigError(
            f"{where}: unknown key {unknown[0]!r} (allowed: {', '.join(names)}, "
            "and a [controller] table)"
        )
    return resolve_paths(data, path.parent), dict(controller)


def parse_params(items: list[str] | None) -> dict[str, str]:
    """``["name=value", ...]`` -> dict; ConfigError on a malformed item."""
    out = {}
    for item in items or []:
        name, sep, value = item.partition("=")
        if not sep or not name.strip():
            raise ConfigError(f"--param {item!r}: must be name=value")
        out[name.strip().replace("-", "_")] = value.strip()
    return out


def build_run(
    config: Path | None,
    world: dict[str, Any],
    algorithm: str | None = None,
    params: dict[str, Any] | None = None,
) -> tuple[Scenario, ControllerSpec]:
    """Scenario and controller from defaults < run file < overrides, validated once.

    Parameters
    ----------
    config : path, optional
        A run file (module docstring).
    world : dict
        Scenario fields given as overrides (``None`` values are ignored).
    algorithm : str, optional
        Controller name; if it differs from the file's, the file's controller
        parameters do not apply.
    params : dict, optional
        Controller parameters overriding the file's.
    """
    base, controller = read_run_file(config) if config is not None else ({}, {})
    given = {k: v for k, v in world.items() if v is not None}
    scenario = Scenario.from_dict({**base, **given}, source="options")
    name = controller.pop("name", None)
    if algorithm is not None and algorithm != name:
        name, controller = algorithm, {}
    spec = ControllerSpec(name or DEFAULT_CONTROLLER, {**controller, **(params or {})})
    return scenario, spec
