"""The world of a run: :class:`Scenario` (docs/model.md §1-§5).

A Scenario holds every parameter of the world with the model's defaults: the
field, the road graph, the observers and targets, the sensor, the update
schedule and the length of the run. It says nothing about the controller,
which is a value of its own (:class:`ctograph.ControllerSpec`). It is
validated once, on construction; everything downstream assumes a valid
Scenario. A run is fixed by ``(scenario, controller, seed)``.
"""

from __future__ import annotations

import dataclasses
import json
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ctograph.constraints import Boolean, ConfigError, Interval, Options, check

__all__ = ["ALIASES", "CONSTRAINTS", "ConfigError", "Scenario"]

#: The paper's names of some fields, accepted on the command line.
ALIASES = {"sr": "sensor_range", "rv": "target_speed", "ur": "update_rate"}

#: Sanity limits: far beyond any map or team this simulator is meant for, and small enough
#: that nothing overflows, hangs or asks for more memory than a machine has.
MAX_LENGTH = 1e9  # field units: a million kilometres, in metres
MAX_OBSERVERS = 100_000
MAX_TARGETS = 10_000_000
MAX_VERTICES = 1_000_000
MAX_STEPS = 100_000_000
MIN_UPDATE_RATE = 1e-9

_LENGTH_WHY = "at most 1e9: a million kilometres in metres"
_SPEED_WHY = "at most 1e9 per step"

CONSTRAINTS = {
    "width": (Interval(float, 0.0, MAX_LENGTH, low_open=True, why=_LENGTH_WHY),
              "W, field units, model §1"),
    "height": (Interval(float, 0.0, MAX_LENGTH, low_open=True, why=_LENGTH_WHY),
               "H, field units, model §1"),
    "n_observers": (
        Interval(int, 1, MAX_OBSERVERS, why="planning costs grow with N; the planners are "
                 "measured up to 1,000"),
        "N, model §3",
    ),
    "n_targets": (
        Interval(int, 1, MAX_TARGETS, why="a target's state takes about 100 bytes per run"),
        "M, model §2",
    ),
    "n_vertices": (
        Interval(int, 3, MAX_VERTICES, why="a Delaunay graph of 10^6 vertices takes seconds "
                 "to draw"),
        "vertices of the delaunay graph, model §1",
    ),
    "sensor_range": (Interval(float, 0.0, MAX_LENGTH, low_open=True, why=_LENGTH_WHY),
                     "SR, field units, model §3"),
    "target_speed": (Interval(float, 0.0, MAX_LENGTH, why=_SPEED_WHY),
                     "RV, field units per step, model §2"),
    "observer_speed": (
        Interval(float, 0.0, MAX_LENGTH, low_open=True, why=_SPEED_WHY),
        "observer maximum speed, field units per step, model §3",
    ),
    "update_rate": (
        Interval(float, MIN_UPDATE_RATE, 1.0, why="below 1e-9 the update period 1/UR would "
                 "overflow the step counter"),
        "UR, model §4",
    ),
    "update": (Options(("periodic", "lossy")), "update mode, model §4"),
    "n_steps": (
        Interval(int, 1, MAX_STEPS, why="the per-step counts alone take 8 bytes a step"),
        "T, steps, model §5",
    ),
    "u_turns": (Boolean(), "whether targets may turn back at a vertex, model §2"),
}  # fmt: skip


@dataclass(frozen=True)
class Scenario:
    """Every parameter of the world of one simulation (docs/model.md's letters).

    Parameters
    ----------
    width, height : float, default 150.0
        Field size W x H, field units (model §1).
    n_observers : int, default 12
        Number of observers N (model §3).
    n_targets : int, default 24
        Number of targets M (model §2).
    n_vertices : int, default 40
        Vertices of the ``delaunay`` road graph (model §1); ignored for a file.
    graph : str, default "delaunay"
        ``"delaunay"`` or the path of a GraphML file whose nodes carry ``x``/``y``.
    sensor_range : float, default 15.0
        SR: an observer sees a target within this distance, field units.
    target_speed : float, default 0.5
        RV: distance a target travels along the graph per step, field units.
    observer_speed : float, default 1.0
        Maximum distance an observer flies per step, field units.
    update_rate : float, default 0.25
        UR in (0, 1]: periodic updates every P = floor(1 / UR + 1/2) steps, or the
        per-observer probability of receiving each command (lossy).
    update : {"periodic", "lossy"}, default "periodic"
        How commands reach the observers (model §4).
    n_steps : int, default 1500
        T, number of simulated steps.
    u_turns : bool, default True
        Whether a target may pick the vertex it came from (degree > 1).
    """

    width: float = 150.0
    height: float = 150.0
    n_observers: int = 12
    n_targets: int = 24
    n_vertices: int = 40
    graph: str = "delaunay"
    sensor_range: float = 15.0
    target_speed: float = 0.5
    observer_speed: float = 1.0
    update_rate: float = 0.25
    update: str = "periodic"
    n_steps: int = 1500
    u_turns: bool = True

    def __post_init__(self):
        for name, (constraint, note) in CONSTRAINTS.items():
            object.__setattr__(self, name, check(name, getattr(self, name), constraint, note))
        if not isinstance(self.graph, str | Path) or not str(self.graph).strip():
            raise ConfigError(
                f"graph={self.graph!r}: must be 'delaunay' or the path of a GraphML file"
            )
        graph = str(self.graph).strip()
        if graph != "delaunay" and not Path(graph).is_file():
            raise ConfigError(
                f"graph={graph!r}: no such file (must be 'delaunay' or an existing GraphML file)"
            )
        object.__setattr__(self, "graph", graph)

    # ----------------------------------------------------------------- derived
    @property
    def period(self) -> int:
        """P = floor(1 / UR + 1/2), steps between periodic updates (model §4)."""
        return max(1, math.floor(1.0 / self.update_rate + 0.5))

    # ------------------------------------------------------------ conversions
    def replace(self, **changes) -> Scenario:
        """A copy with some fields changed (validated again)."""
        changes = {ALIASES.get(k, k): v for k, v in changes.items()}
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able dict of every field."""
        return dataclasses.asdict(self)

    def to_json(self) -> str:
        """Canonical JSON (sorted keys): the basis of run keys."""
        return json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"))

    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in dataclasses.fields(cls))

    @classmethod
    def from_dict(cls, data: dict[str, Any], source: str = "scenario") -> Scenario:
        """Build from a dict of field names; unknown keys are an error."""
        if not isinstance(data, dict):
            raise ConfigError(f"{source}: must be a table of scenario fields")
        names = cls.field_names()
        unknown = sorted(set(data) - set(names))
        if unknown:
            raise ConfigError(f"{source}: unknown key {unknown[0]!r} (allowed: {', '.join(names)})")
        return cls(**data)

    @classmethod
    def from_toml(cls, path) -> Scenario:
        """Read a scenario file: TOML whose keys are field names."""
        where = f"config={str(path)!r}"
        return cls.from_dict(read_toml(path, where), source=where)


#: Largest configuration file read, bytes: far more than any scenario or sweep needs.
MAX_CONFIG_BYTES = 10_000_000


def read_toml(path, where: str) -> dict[str, Any]:
    """The table of a TOML file; ConfigError (one line, starting with ``where``) if it is not one.

    Refuses what is not a regular file (a directory, a device such as /dev/zero, a
    FIFO), files over ``MAX_CONFIG_BYTES``, undecodable text, invalid or too deeply
    nested TOML.
    """
    path = Path(path)
    if not path.exists():
        raise ConfigError(f"{where}: no such file")
    if not path.is_file():
        what = "a directory" if path.is_dir() else "not a regular file"
        raise ConfigError(f"{where}: is {what} (a TOML file is needed)")
    try:
        size = path.stat().st_size
        if size > MAX_CONFIG_BYTES:
            raise ConfigError(f"{where}: {size:,} bytes, over the {MAX_CONFIG_BYTES:,} read")
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise ConfigError(f"{where}: not UTF-8 text") from None
    except OSError as exc:
        raise ConfigError(f"{where}: cannot be read ({exc.strerror or exc})") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{where}: not valid TOML ({exc})") from None
    except RecursionError:
        raise ConfigError(f"{where}: not valid TOML (nested too deeply)") from None
