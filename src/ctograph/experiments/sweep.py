"""Sweep files: the model of an experiment, its validation, and its expansion into runs.

A sweep file (TOML) names a base scenario, the parameters to vary, the
controllers and the seeds::

    name = "sr-sweep"
    mode = "one-at-a-time"          # or "grid"; default "one-at-a-time"
    compare = "table1"              # optional: the paper's Table 1, or a CSV path
    seeds = { start = 0, count = 20 }   # or a list: seeds = [0, 1, 2]

    [base]                          # Scenario fields; model defaults (§1-§5) for the rest
    n_steps = 1500
    update_rate = 0.25

    [vary]                          # field (or sr / rv / ur) -> values
    sensor_range = [5, 10, 15, 20, 25]

    [[controllers]]
    name = "kmeans"

    [[controllers]]
    name = "hchp"
    label = "hchp-h5"               # optional, default the name
    params = { horizon = 5 }        # optional, the controller's defaults for the rest

``one-at-a-time`` varies each parameter alone around the base, as the paper
does: the cells are the base with one field changed, and a configuration that
appears in several sections (the base itself, usually) is one cell, run once
per seed and controller. ``grid`` runs the Cartesian product of all values.

A run is fixed by ``(scenario, seed)`` and identified by :func:`run_key`.
Everything is validated when the file is read, before anything runs; errors are
:class:`~ctograph.constraints.ConfigError` with a one-line message naming the
file and the entry.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import tomllib
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

from ctograph.config import ALIASES, Scenario, resolve_paths
from ctograph.constraints import ConfigError
from ctograph.controllers import ControllerSpec
from ctograph.experiments.published import BUILTIN_COMPARE, read_published
from ctograph.experiments.shipped import shipped_text

__all__ = [
    "Cell",
    "SweepController",
    "MODES",
    "Section",
    "Sweep",
    "Task",
    "cell_key",
    "load_sweep",
    "parse_sweep",
    "run_key",
    "table1_sweep",
]

MODES = ("one-at-a-time", "grid")

_TOP_KEYS = (
    "name",
    "description",
    "mode",
    "compare",
    "seeds",
    "base",
    "vary",
    "controllers",
    "keep_counts",
)
_CONTROLLER_KEYS = ("name", "label", "params")
#: Keys of a controller that belong in [[controllers]], not among the scenario's fields.
_CONTROLLER_FIELDS = ("algorithm", "params")
_KEY_LEN = 16


# --------------------------------------------------------------------- keys
def _digest(text: str, n: int = _KEY_LEN) -> str:
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:n]


def run_key(scenario: Scenario, controller: ControllerSpec, seed: int) -> str:
    """Stable identifier of one run: 16 hex digits of sha256(canonical JSON, seed).

    The JSON holds the scenario's :meth:`~ctograph.Scenario.identity` (its
    fields; a road map by the digest of its content, not its path) and the
    controller's name (``algorithm``) and parameters. The same world,
    controller and seed give the same key in every process and on every
    machine; any change of a field, of a map file's content, a controller
    parameter or the seed gives another key.
    """
    params = dict(controller.params)
    if params.get("predictor") == "uniform":  # added after 0.2: stored keys stay what they were
        del params["predictor"]
    d = {**scenario.identity(), "algorithm": controller.name, "params": params}
    text = json.dumps(d, sort_keys=True, separators=(",", ":"))
    return _digest(f"{text}#seed={int(seed)}")


def cell_key(scenario: Scenario) -> str:
    """Identifier of a configuration without its controller (12 hex digits)."""
    return _digest(json.dumps(scenario.identity(), sort_keys=True, separators=(",", ":")), 12)


# -------------------------------------------------------------------- model
@dataclass(frozen=True)
class SweepController:
    """One controller of a sweep.

    Attributes
    ----------
    label : str
        Name shown in tables and stored in the ``controller`` column.
    algorithm : str
        Registered controller name.
    params : dict
        Its validated parameters, defaults filled in.
    """

    label: str
    algorithm: str
    params: dict[str, Any] = field(default_factory=dict)

    @property
    def spec(self) -> ControllerSpec:
        """The controller as a value (name and parameters)."""
        return ControllerSpec(self.algorithm, self.params)

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {"name": self.algorithm}
        if self.label != self.algorithm:
            d["label"] = self.label
        if self.params:
            d["params"] = dict(self.params)
        return d


@dataclass(frozen=True)
class Cell:
    """One configuration of the sweep, without its controller.

    Attributes
    ----------
    index : int
        Position in :attr:`Sweep.cells` (the table order).
    key : str
        :func:`cell_key` of the scenario.
    scenario : Scenario
        The configuration, with the default controller.
    changes : dict
        The fields that differ from the sweep's base, and their values.
    """

    index: int
    key: str
    scenario: Scenario
    changes: dict[str, Any]

    @property
    def label(self) -> str:
        if not self.changes:
            return "base"
        return ", ".join(f"{k}={_fmt_value(v)}" for k, v in self.changes.items())


@dataclass(frozen=True)
class Section:
    """A one-parameter slice of the sweep: ``parameter`` takes ``values`` in ``cells``."""

    parameter: str
    values: tuple[Any, ...]
    cells: tuple[int, ...]


@dataclass(frozen=True)
class Task:
    """One run: world ``scenario``, controller ``spec`` and ``seed``, stored under ``key``."""

    key: str
    cell: int
    controller: int
    seed: int
    scenario: Scenario
    spec: ControllerSpec
    keep_counts: bool = False  #: store the run's per-step counts (the sweep's ``keep_counts``)


@dataclass(frozen=True, eq=False)
class Sweep:
    """A validated sweep (build it with :func:`load_sweep` or :func:`parse_sweep`).

    Attributes
    ----------
    name : str
    description : str
    mode : {"one-at-a-time", "grid"}
    base : Scenario
        The base configuration (default controller).
    vary : tuple of (str, tuple)
        Field name and its values (coerced), in file order.
    controllers : tuple of SweepController
        In file order, which is also the ranking used for paired differences.
    seeds : tuple of int
    compare : str or None
        ``"table1"`` or the absolute path of a CSV of published values.
    keep_counts : bool
        Store each run's per-step counts too (``ctograph results DIR --over-time``).
    """

    name: str
    description: str
    mode: str
    base: Scenario
    vary: tuple[tuple[str, tuple[Any, ...]], ...]
    controllers: tuple[SweepController, ...]
    seeds: tuple[int, ...]
    compare: str | None = None
    cells: tuple[Cell, ...] = ()
    sections: tuple[Section, ...] = ()
    keep_counts: bool = False

    # ----------------------------------------------------------- expansion
    @cached_property
    def tasks(self) -> tuple[Task, ...]:
        """Every run, in table order: by cell, then controller, then seed."""
        out = []
        for cell in self.cells:
            for k, ctrl in enumerate(self.controllers):
                spec = ctrl.spec
                for seed in self.seeds:
                    key = run_key(cell.scenario, spec, seed)
                    out.append(Task(key, cell.index, k, seed, cell.scenario, spec,
                                    self.keep_counts))  # fmt: skip
        return tuple(out)

    @cached_property
    def keys(self) -> dict[str, Task]:
        """Run key -> task."""
        return {t.key: t for t in self.tasks}

    @property
    def n_runs(self) -> int:
        return len(self.cells) * len(self.controllers) * len(self.seeds)

    def with_changes(
        self, *, seeds: tuple[int, ...] | None = None, n_steps: int | None = None
    ) -> Sweep:
        """The same sweep with other seeds and/or another number of steps."""
        d = self.to_dict()
        if seeds is not None:
            d["seeds"] = _seeds_to_data(tuple(seeds))
        if n_steps is not None:
            d["base"]["n_steps"] = n_steps
        return parse_sweep(d, source=f"sweep {self.name!r}")

    # --------------------------------------------------------- conversions
    def to_dict(self) -> dict[str, Any]:
        """Plain data that :func:`parse_sweep` reads back into the same sweep."""
        d: dict[str, Any] = {"name": self.name}
        if self.description:
            d["description"] = self.description
        d["mode"] = self.mode
        if self.compare is not None:
            d["compare"] = self.compare
        d["seeds"] = _seeds_to_data(self.seeds)
        d["base"] = self.base.to_dict()
        d["vary"] = {name: list(values) for name, values in self.vary}
        d["controllers"] = [c.to_dict() for c in self.controllers]
        if self.keep_counts:
            d["keep_counts"] = True
        return d

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"))

    def to_toml(self) -> str:
        """The sweep as a sweep file (TOML)."""
        d = self.to_dict()
        lines = []
        for key in ("name", "description", "mode", "compare", "seeds", "keep_counts"):
            if key in d:
                lines.append(f"{key} = {_toml_value(d[key])}")
        lines += ["", "[base]"] + [f"{k} = {_toml_value(v)}" for k, v in d["base"].items()]
        if d["vary"]:
            lines += ["", "[vary]"] + [f"{k} = {_toml_value(v)}" for k, v in d["vary"].items()]
        for c in d["controllers"]:
            lines += ["", "[[controllers]]"] + [f"{k} = {_toml_value(v)}" for k, v in c.items()]
        return "\n".join(lines) + "\n"

    def __repr__(self) -> str:
        return (
            f"Sweep(name={self.name!r}, mode={self.mode!r}, cells={len(self.cells)}, "
            f"controllers={[c.label for c in self.controllers]}, seeds={len(self.seeds)}, "
            f"runs={self.n_runs})"
        )


# ------------------------------------------------------------------ parsing
def load_sweep(path) -> Sweep:
    """Read and validate a sweep file (TOML)."""
    path = Path(path)
    source = f"sweep file {str(path)!r}"
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise ConfigError(f"{source}: no such file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{source}: cannot be read ({exc})") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{source}: not valid TOML ({exc})") from None
    data.setdefault("name", path.stem)
    return parse_sweep(data, source=source, root=path.parent)


def table1_sweep() -> Sweep:
    """The paper's Table 1 experiment (docs/model.md §8), as shipped in the package."""
    data = tomllib.loads(shipped_text("table1.toml"))
    return parse_sweep(data, source="sweep file 'ctograph/data/table1.toml'")


def parse_sweep(data: dict[str, Any], source: str = "sweep", root: Path | None = None) -> Sweep:
    """Validate plain sweep data (as read from TOML) and expand it into cells.

    Parameters
    ----------
    data : dict
        Top-level keys ``name``, ``description``, ``mode``, ``compare``,
        ``seeds``, ``base``, ``vary``, ``controllers``.
    source : str
        Named at the start of every error message.
    root : Path, optional
        Directory that a relative ``compare`` or ``graph`` path is taken from.

    Raises
    ------
    ConfigError
        One line naming ``source``, the entry and what is allowed.
    """

    def fail(msg: str):
        raise ConfigError(f"{source}: {msg}")

    if not isinstance(data, dict):
        fail("must be a table")
    unknown = [k for k in data if k not in _TOP_KEYS]
    if unknown:
        fail(f"unknown key {unknown[0]!r} (allowed: {', '.join(_TOP_KEYS)})")

    name = data.get("name", "sweep")
    if not isinstance(name, str) or not name.strip() or "/" in name or name.strip() != name:
        fail(f"name={name!r}: must be a non-empty string without '/' or surrounding spaces")
    description = data.get("description", "")
    if not isinstance(description, str):
        fail(f"description={description!r}: must be a string")
    mode = data.get("mode", "one-at-a-time")
    if mode not in MODES:
        fail(f"mode={mode!r}: must be one of {', '.join(repr(m) for m in MODES)}")

    compare = _parse_compare(data.get("compare"), root, fail)
    seeds = _parse_seeds(data.get("seeds"), fail)
    base_data, vary_data = _resolve_graph_paths(data.get("base", {}), data.get("vary", {}), root)
    base = _parse_base(base_data, fail)
    vary = _parse_vary(vary_data, base, fail)
    controllers = _parse_controllers(data.get("controllers"), base, fail)
    cells, sections = _expand(mode, base, vary)
    keep_counts = data.get("keep_counts", False)
    if not isinstance(keep_counts, bool):
        fail(f"keep_counts={keep_counts!r}: must be true or false")
    return Sweep(
        name=name,
        description=description,
        mode=mode,
        base=base,
        vary=vary,
        controllers=controllers,
        seeds=seeds,
        compare=compare,
        cells=cells,
        sections=sections,
        keep_counts=keep_counts,
    )


def _resolve_graph_paths(base, vary, root):
    """``base`` and ``vary`` with relative graph paths taken from ``root`` (the file's folder)."""
    if root is None:
        return base, vary
    if isinstance(base, dict):
        base = resolve_paths(base, root)
    if isinstance(vary, dict) and isinstance(vary.get("graph"), list):
        graphs = [resolve_paths({"graph": g}, root)["graph"] for g in vary["graph"]]
        vary = {**vary, "graph": graphs}
    return base, vary


def _parse_compare(value, root, fail):
    if value is None:
        return None
    if not isinstance(value, str) or not value.strip():
        fail(f"compare={value!r}: must be 'table1' or the path of a CSV file")
    if value in BUILTIN_COMPARE:
        return value
    path = Path(value)
    if not path.is_absolute() and root is not None:
        path = Path(root) / path
    if not path.is_file():
        fail(f"compare={value!r}: no such file (must be 'table1' or the path of a CSV file)")
    read_published(path)  # validates the columns, raises ConfigError
    return str(path.resolve())


def _parse_seeds(value, fail) -> tuple[int, ...]:
    how = "a list of distinct integers >= 0, or a table {start = 0, count = 20}"
    if value is None:
        fail(f"seeds: missing (must be {how})")

    def is_int(x):
        return isinstance(x, int) and not isinstance(x, bool)

    if isinstance(value, list):
        if not value:
            fail(f"seeds=[]: must be {how}")
        for i, s in enumerate(value):
            if not is_int(s) or s < 0:
                fail(f"seeds[{i}]={s!r}: must be an integer >= 0")
        if len(set(value)) != len(value):
            dup = next(s for s in value if value.count(s) > 1)
            fail(f"seeds: {dup} appears twice (seeds must be distinct)")
        return tuple(value)
    if isinstance(value, dict):
        unknown = [k for k in value if k not in ("start", "count", "stop")]
        if unknown:
            fail(f"seeds: unknown key {unknown[0]!r} (allowed: start, count, stop)")
        start = value.get("start", 0)
        if not is_int(start) or start < 0:
            fail(f"seeds.start={start!r}: must be an integer >= 0")
        if ("count" in value) == ("stop" in value):
            fail("seeds: give exactly one of count and stop (stop is excluded)")
        if "count" in value:
            count = value["count"]
            if not is_int(count) or count < 1:
                fail(f"seeds.count={count!r}: must be an integer >= 1")
            return tuple(range(start, start + count))
        stop = value["stop"]
        if not is_int(stop) or stop <= start:
            fail(f"seeds.stop={stop!r}: must be an integer > start={start}")
        return tuple(range(start, stop))
    fail(f"seeds={value!r}: must be {how}")


def _seeds_to_data(seeds: tuple[int, ...]):
    if len(seeds) > 1 and seeds == tuple(range(seeds[0], seeds[0] + len(seeds))):
        return {"start": seeds[0], "count": len(seeds)}
    return list(seeds)


def _parse_base(value, fail) -> Scenario:
    if not isinstance(value, dict):
        fail("base: must be a table of scenario fields")
    for name in _CONTROLLER_FIELDS:
        if name in value:
            fail(f"base.{name}: controllers are given in [[controllers]], not in [base]")
    data = {ALIASES.get(k, k): v for k, v in value.items()}
    try:
        return Scenario.from_dict(data, source="base")
    except ConfigError as exc:
        fail(_prefixed("base", exc))


def _prefixed(where: str, exc: ConfigError) -> str:
    msg = str(exc)
    return msg if msg.startswith(where) else f"{where}: {msg}"


def _parse_vary(value, base: Scenario, fail) -> tuple[tuple[str, tuple[Any, ...]], ...]:
    if not isinstance(value, dict):
        fail("vary: must be a table of field = [values]")
    allowed = [f for f in Scenario.field_names() if f not in (*_CONTROLLER_FIELDS, "graph_digest")]
    out = []
    seen = set()
    for raw, values in value.items():
        name = ALIASES.get(raw, raw)
        if name in _CONTROLLER_FIELDS:
            fail(f"vary.{raw}: controllers are given in [[controllers]], not in [vary]")
        if name not in allowed:
            fail(f"vary.{raw}: not a scenario field (allowed: {', '.join(allowed)}, sr, rv, ur)")
        if name in seen:
            fail(f"vary.{raw}: {name} is varied twice")
        seen.add(name)
        if not isinstance(values, list) or not values:
            fail(f"vary.{raw}={values!r}: must be a non-empty list of values")
        coerced = []
        for i, v in enumerate(values):
            if isinstance(v, list | dict):
                fail(f"vary.{raw}[{i}]={v!r}: must be a single value")
            try:
                coerced.append(getattr(base.replace(**{name: v}), name))
            except ConfigError as exc:
                fail(f"vary.{raw}[{i}]: {exc}")
        for i, v in enumerate(coerced):
            if v in coerced[:i]:
                fail(f"vary.{raw}[{i}]={values[i]!r}: appears twice")
        out.append((name, tuple(coerced)))
    return tuple(out)


def _parse_controllers(value, base: Scenario, fail) -> tuple[SweepController, ...]:
    how = 'a non-empty list of [[controllers]] tables with name = "..." (or of names)'
    if not isinstance(value, list) or not value:
        fail(f"controllers: {'missing' if value is None else repr(value)} (must be {how})")
    out: list[SweepController] = []
    for i, entry in enumerate(value):
        where = f"controllers[{i}]"
        if isinstance(entry, str):
            entry = {"name": entry}
        if not isinstance(entry, dict):
            fail(f'{where}={entry!r}: must be a table with name = "..." or a name')
        unknown = [k for k in entry if k not in _CONTROLLER_KEYS]
        if unknown:
            fail(f"{where}: unknown key {unknown[0]!r} (allowed: {', '.join(_CONTROLLER_KEYS)})")
        if "name" not in entry:
            fail(f"{where}: missing name (a registered controller)")
        params = entry.get("params", {})
        if not isinstance(params, dict):
            fail(f"{where}.params={params!r}: must be a table of controller parameters")
        try:
            cspec = ControllerSpec(entry["name"], params)
        except ConfigError as exc:
            fail(f"{where}: {exc}")
        label = entry.get("label", cspec.name)
        if not isinstance(label, str) or not label.strip() or label.strip() != label:
            fail(f"{where}.label={label!r}: must be a non-empty string without surrounding spaces")
        spec = SweepController(label, cspec.name, dict(cspec.params))
        for j, other in enumerate(out):
            if other.label == spec.label:
                fail(f"{where}: label {label!r} is also controllers[{j}]'s (give a label)")
            if (other.algorithm, other.params) == (spec.algorithm, spec.params):
                fail(f"{where}: same controller and parameters as controllers[{j}]")
        out.append(spec)
    return tuple(out)


def _expand(mode: str, base: Scenario, vary) -> tuple[tuple[Cell, ...], tuple[Section, ...]]:
    fields = list(Scenario.field_names())
    cells: dict[str, Cell] = {}

    def cell_of(changes: dict[str, Any]) -> int:
        scenario = base.replace(**changes) if changes else base
        key = cell_key(scenario)
        if key not in cells:
            diff = {
                f: getattr(scenario, f) for f in fields if getattr(scenario, f) != getattr(base, f)
            }
            cells[key] = Cell(len(cells), key, scenario, diff)
        return cells[key].index

    sections = []
    if not vary:
        cell_of({})
    elif mode == "one-at-a-time":
        for name, values in vary:
            idx = tuple(cell_of({name: v}) for v in values)
            sections.append(Section(name, values, idx))
    else:
        names = [name for name, _ in vary]
        index = {}
        for combo in itertools.product(*(values for _, values in vary)):
            index[combo] = cell_of(dict(zip(names, combo, strict=True)))
        # Slices through the base: one section per field whose others sit at the base.
        for j, (name, values) in enumerate(vary):
            others = [getattr(base, n) for n in names]
            if any(others[i] not in vary[i][1] for i in range(len(names)) if i != j):
                continue
            idx = []
            for v in values:
                combo = list(others)
                combo[j] = v
                idx.append(index[tuple(combo)])
            sections.append(Section(name, values, tuple(idx)))
    return tuple(cells.values()), tuple(sections)


# ---------------------------------------------------------------- formatting
def _fmt_value(v) -> str:
    if isinstance(v, float):
        return f"{v:g}"
    return str(v)


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            raise ValueError(f"cannot write {v!r} to TOML")
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + " }"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")
