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
import os
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ctograph import units
from ctograph.constraints import Boolean, ConfigError, Interval, Options, check
from ctograph.graph import RoadGraph

__all__ = [
    "ALIASES",
    "CONSTRAINTS",
    "ConfigError",
    "ROAD_CONSTRAINTS",
    "Scenario",
    "TRAFFIC_CONSTRAINTS",
    "resolve_paths",
]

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

# ---- real roads and physical units (docs/real-roads.md): fields added after 0.2 -----------
_UNSET = "0 leaves it unset"
ROAD_CONSTRAINTS = {
    "fit_field": (Boolean(), "rescale a road map into width x height instead of keeping metres"),
    "seconds_per_step": (Interval(float, 0.0, 1e6, why=_UNSET), "seconds a step lasts"),
    "observer_speed_mps": (Interval(float, 0.0, MAX_LENGTH, why=_UNSET),
                           "observer speed in m/s; sets observer_speed"),
    "target_speed_mps": (Interval(float, 0.0, MAX_LENGTH, why=_UNSET),
                         "target speed in m/s; sets target_speed"),
    "duration_s": (Interval(float, 0.0, 1e12, why=_UNSET),
                   "length of the run in seconds; sets n_steps"),
    "update_period_s": (Interval(float, 0.0, 1e12, why=_UNSET),
                        "seconds between periodic updates; sets update_rate"),
    "altitude": (Interval(float, 0.0, MAX_LENGTH, why=_UNSET),
                 "flying height in metres; with fov_deg sets sensor_range"),
    "fov_deg": (Interval(float, 0.0, 180.0, high_open=True, why=_UNSET),
                "the camera's full field of view in degrees; with altitude sets sensor_range"),
}  # fmt: skip
CONSTRAINTS.update(ROAD_CONSTRAINTS)

# ---- real traffic (docs/traffic.md): fields added after 0.2 ---------------------------------
TRAFFIC_CONSTRAINTS = {
    "target_motion": (Options(("random-walk", "trips", "sumo")),
                      "how targets move: uniform turns, shortest-path trips, or the vehicles of "
                      "a SUMO simulation of a .net.xml graph, model §2"),
    "road_speeds": (Options(("ignore", "map")),
                    "the road map's speeds: ignore them (every road at target_speed), or drive "
                    "trips at min(target_speed, the road's speed) and route by time, model §2"),
}  # fmt: skip
CONSTRAINTS.update(TRAFFIC_CONSTRAINTS)
#: Fields that enter a run's key only when they differ from their default, so that the keys
#: of runs stored before they existed stay what they were.
KEY_OPTIONAL = (*ROAD_CONSTRAINTS, "graph_digest", *TRAFFIC_CONSTRAINTS)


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
    graph : str, RoadGraph or networkx graph, default "delaunay"
        Where the road graph comes from (:mod:`ctograph.roads`): ``"delaunay"``,
        ``"helsinki"`` (shipped), or the path of a GraphML, OpenStreetMap or
        SUMO file; in Python also a networkx graph or a RoadGraph. A real map
        keeps its coordinates in metres and sets width and height (unless
        ``fit_field``).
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
    fit_field : bool, default False
        Rescale a road map into ``width`` x ``height`` instead of keeping its
        real extent (docs/model.md §1).
    seconds_per_step, observer_speed_mps, target_speed_mps, duration_s, update_period_s
        Physical units (:mod:`ctograph.units`): seconds per step, then speeds in
        m/s, the run's duration and the update period in seconds, each setting
        the model field it names. 0 leaves a field unset.
    altitude, fov_deg : float, default 0
        Flying height (m) and full camera field of view (degrees); together
        they set ``sensor_range`` to the footprint radius.
    graph_digest : str, default ""
        sha256 of the graph's source (its file's bytes), filled in on
        validation; given (as in a stored sweep), it is trusted and the file
        is not read until a world is built.
    target_motion : {"random-walk", "trips", "sumo"}, default "random-walk"
        How targets move (docs/traffic.md): uniform turns at every vertex,
        shortest-path trips to destinations drawn uniformly among the vertices, or
        the vehicles of a SUMO simulation.
    road_speeds : {"ignore", "map"}, default "ignore"
        Whether the map's per-road speeds count (docs/traffic.md, model §2): with
        ``"map"``, trips drive each road at min(RV, its speed) and route by travel
        time, the ``oracle`` predictor knows the speeds and ``learned`` learns them.
        Needs a graph with speeds, ``seconds_per_step`` and motion ``trips`` or
        ``sumo``.
    """

    width: float = 150.0
    height: float = 150.0
    n_observers: int = 12
    n_targets: int = 24
    n_vertices: int = 40
    graph: str | RoadGraph = "delaunay"
    sensor_range: float = 15.0
    target_speed: float = 0.5
    observer_speed: float = 1.0
    update_rate: float = 0.25
    update: str = "periodic"
    n_steps: int = 1500
    u_turns: bool = True
    # ---- real roads and physical units (ROAD_CONSTRAINTS) ----
    fit_field: bool = False
    seconds_per_step: float = 0.0
    observer_speed_mps: float = 0.0
    target_speed_mps: float = 0.0
    duration_s: float = 0.0
    update_period_s: float = 0.0
    altitude: float = 0.0
    fov_deg: float = 0.0
    graph_digest: str = ""
    # ---- real traffic (TRAFFIC_CONSTRAINTS) ----
    target_motion: str = "random-walk"
    road_speeds: str = "ignore"

    def __post_init__(self):
        for name, (constraint, note) in CONSTRAINTS.items():
            object.__setattr__(self, name, check(name, getattr(self, name), constraint, note))
        self._check_units()
        self._check_graph()
        self._check_motion()

    # ---------------------------------------------- real roads and units
    def _check_units(self) -> None:
        try:
            derived = units.to_model({k: getattr(self, k) for k in units.PHYSICAL})
        except ValueError as exc:
            raise ConfigError(str(exc)) from None
        for name, value in derived.items():
            given = getattr(self, name)
            default = _DEFAULTS[name]
            if given != default and given != value:
                twin = " and ".join(k for k, t in units.TWINS.items() if t == name)
                raise ConfigError(
                    f"{name}={given!r}: also set by {twin} (to {value:.6g}); give one of them"
                )
            constraint, note = CONSTRAINTS[name]
            object.__setattr__(self, name, check(name, value, constraint, note))

    def _check_graph(self) -> None:
        from ctograph import roads

        graph = self.graph
        if roads.is_networkx(graph):
            graph = roads.load(graph, self._fit())
        if isinstance(graph, RoadGraph):
            object.__setattr__(self, "graph", graph)
            object.__setattr__(self, "graph_digest", graph.digest)
            self._place(graph, roads)
            return
        if not isinstance(graph, str | os.PathLike) or not str(graph).strip():
            raise ConfigError(f"graph={graph!r}: must be {roads.allowed()}")
        graph = str(graph).strip()
        object.__setattr__(self, "graph", graph)
        digest = self.graph_digest
        if not isinstance(digest, str):
            raise ConfigError(f"graph_digest={digest!r}: must be a sha256 digest (64 hex digits)")
        if graph == "delaunay":
            if digest:
                raise ConfigError(f"graph_digest={digest!r}: a delaunay graph has none")
            return
        if digest:  # trusted (a stored sweep): World checks it against the file
            return
        if graph not in roads.SHIPPED:
            why = roads.check_source(graph)
            if why is not None:
                raise ConfigError(f"graph={graph!r}: {why} (must be {roads.allowed()})")
        object.__setattr__(self, "graph_digest", roads.source_digest(graph))
        self._place(roads.load(graph, self._fit()), roads)

    def _check_speeds(self) -> None:
        """``road_speeds = "map"``: trips or sumo, seconds per step, a graph with speeds."""
        if self.road_speeds != "map":
            return
        if self.target_motion == "random-walk":
            raise ConfigError(
                "road_speeds='map': needs target_motion 'trips' or 'sumo' (a random walk "
                "drives every road at target_speed, model §2)"
            )
        if self.seconds_per_step <= 0:
            raise ConfigError(
                "road_speeds='map': needs seconds_per_step > 0 to turn the map's speeds (per "
                "second) into distance per step"
            )
        if isinstance(self.graph, RoadGraph):
            has = self.graph.has_speeds
        elif self.graph == "delaunay":
            has = False
        else:
            from ctograph import roads
            from ctograph.graph import GraphError

            try:  # loaded already by _check_graph (memoised), unless the digest was trusted
                has = roads.load(self.graph, self._fit()).has_speeds
            except GraphError:  # a trusted stored digest whose file is gone: World says so
                return
        if not has:
            shown = self.graph if isinstance(self.graph, str) else "RoadGraph"
            raise ConfigError(
                f"road_speeds='map': graph={shown!r} states no road speeds (GraphML "
                "speed_kph or maxspeed, OpenStreetMap maxspeed, SUMO lane speeds); use "
                "road_speeds = 'ignore'"
            )

    def _check_motion(self) -> None:
        """``sumo`` needs the SUMO network itself, kept in metres, and seconds per step."""
        self._check_speeds()
        if self.target_motion != "sumo":
            return
        from ctograph import roads

        graph = self.graph
        if not isinstance(graph, str) or roads.kind_of(graph) != "sumo":
            shown = graph if isinstance(graph, str) else type(graph).__name__
            raise ConfigError(
                f"graph={shown!r}: target_motion='sumo' needs the path of the SUMO network the "
                "vehicles drive on (.net.xml or .net.xml.gz)"
            )
        if self.fit_field:
            raise ConfigError(
                "fit_field=True: target_motion='sumo' reads SUMO positions in metres; the map "
                "must keep its real size (fit_field = false)"
            )
        if self.seconds_per_step <= 0:
            raise ConfigError(
                "seconds_per_step: target_motion='sumo' needs the seconds a step lasts (SUMO's "
                "step length), e.g. seconds_per_step = 1"
            )

    def _fit(self) -> tuple[float, float] | None:
        return (self.width, self.height) if self.fit_field else None

    def _place(self, graph: RoadGraph, roads) -> None:
        """Take the field from a map kept in metres; check that the graph lies in the field."""
        if self.fit_field:
            return
        if graph.extent is not None:
            width, height = graph.extent
            given = (self.width, self.height)
            if given != (_DEFAULTS["width"], _DEFAULTS["height"]) and not (
                math.isclose(given[0], width, rel_tol=1e-9)
                and math.isclose(given[1], height, rel_tol=1e-9)
            ):
                raise ConfigError(
                    f"width={given[0]:g}, height={given[1]:g}: this road map keeps its real "
                    f"extent ({width:.6g} x {height:.6g} m); set fit_field = true to rescale "
                    "it into width x height"
                )
            object.__setattr__(self, "width", check("width", width, *CONSTRAINTS["width"]))
            object.__setattr__(self, "height", check("height", height, *CONSTRAINTS["height"]))
        xy = graph.xy
        if (xy < 0).any() or (xy[:, 0] > self.width).any() or (xy[:, 1] > self.height).any():
            raise ConfigError(
                f"graph: the RoadGraph's vertices leave the field [0, {self.width:g}] x "
                f"[0, {self.height:g}]; give width and height that hold them, or fit_field = true"
            )

    def identity(self) -> dict[str, Any]:
        """What fixes this scenario's worlds, as JSON-able data: the basis of run keys.

        :meth:`to_dict`, except that a road map appears as the digest of its
        content (with the builder's version), not its path: moving a file keeps
        its runs' keys, editing it makes new ones.
        """
        d = self.to_dict()
        if self.graph != "delaunay":
            from ctograph.roads.build import BUILDER_VERSION

            d["graph"] = f"roads/{BUILDER_VERSION}"
        return d

    # ----------------------------------------------------------------- derived
    @property
    def period(self) -> int:
        """P = floor(1 / UR + 1/2), steps between periodic updates (model §4)."""
        return max(1, math.floor(1.0 / self.update_rate + 0.5))

    # ------------------------------------------------------------ conversions
    def replace(self, **changes) -> Scenario:
        """A copy with some fields changed (validated again).

        A changed model field unsets the physical field that set it (and a
        changed physical field frees its model field); a changed graph or
        ``fit_field`` recomputes the map's digest and field.
        """
        changes = {ALIASES.get(k, k): v for k, v in changes.items()}
        given = set(changes)
        for physical, model in units.TWINS.items():
            if model in given and physical not in given:
                changes[physical] = _DEFAULTS[physical]
            if physical in given and model not in given:
                changes[model] = _DEFAULTS[model]
            if "seconds_per_step" in given and getattr(self, physical) and model not in given:
                changes[model] = _DEFAULTS[model]
        if {"graph", "fit_field"} & set(changes) and "graph_digest" not in changes:
            changes["graph_digest"] = ""
            if self.graph != "delaunay" and not self.fit_field:
                changes.setdefault("width", _DEFAULTS["width"])
                changes.setdefault("height", _DEFAULTS["height"])
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able dict of the fields.

        The fields added after 0.2 (:data:`KEY_OPTIONAL`) appear only when set,
        so that a scenario of 0.2 has the dict, the JSON and the run keys it
        had; a RoadGraph given in Python appears as ``"roadgraph:<digest>"``.
        """
        d = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        for name in KEY_OPTIONAL:
            if d[name] == _DEFAULTS[name]:
                del d[name]
        if isinstance(self.graph, RoadGraph):
            d["graph"] = f"roadgraph:{self.graph.digest[:16]}"
        return d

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
        """Read a scenario file: TOML whose keys are field names.

        A relative ``graph`` path is taken from the file's folder.
        """
        where = f"config={str(path)!r}"
        data = read_toml(path, where)
        return cls.from_dict(resolve_paths(data, Path(path).parent), source=where)


_DEFAULTS = {f.name: f.default for f in dataclasses.fields(Scenario)}


def resolve_paths(data: dict[str, Any], root) -> dict[str, Any]:
    """``data`` with a relative ``graph`` path taken from the folder ``root`` (made absolute).

    Names of graphs (``delaunay``, the shipped maps) and absolute paths are
    left as they are; so is anything that is not a string.
    """
    from ctograph.roads import SHIPPED

    graph = data.get("graph")
    if not isinstance(graph, str) or graph.strip() in ("delaunay", *SHIPPED):
        return data
    path = Path(graph.strip()).expanduser()
    if path.is_absolute():
        return data
    return {**data, "graph": os.path.abspath(Path(root) / path)}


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
