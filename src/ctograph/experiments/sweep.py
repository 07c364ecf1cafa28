"""Sweep files: the model of an experiment, its validation, and its expansion into runs.

A sweep file (TOML) names a base scenario, the parameters to vary, the
controllers and the seeds::

    name = "sr-sweep"               # the store's folder: results/sr-sweep
    mode = "one-at-a-time"          # or "grid"; default "one-at-a-time"
    compare = "table1"              # optional: the paper's Table 1, or a CSV path
    seeds = { start = 0, count = 20 }   # or a list: seeds = [0, 1, 2]
    baseline = "kmeans"             # optional: paired differences against this label
    ranking = ["kmeans", "hchp"]    # optional: the order expected, weakest first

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

The paired differences compare every controller with ``baseline`` if it is
given, else the neighbours of ``ranking`` if it is given, else every
controller with the first. The report marks a controller that is not above
the one before it in ``ranking`` only where a ranking is declared.

A run is fixed by ``(scenario, seed)`` and identified by :func:`run_key`.
Everything is validated when the file is read, before anything runs or is
expanded; errors are :class:`~ctograph.constraints.ConfigError` with a one-line
message naming the file and the entry. The name is one folder name of safe
characters (it names the store), the labels ``rho*`` and ``rho*-start`` are
the bounds', seeds are below 2^63 (they are stored as 64-bit integers), and a
plan may hold at most :data:`MAX_CELLS` cells and :data:`MAX_RUNS` runs (what
is beyond is refused with its size, before anything is expanded). A sweep
shipped with the package (``table1``, ``table1-plus``) loads by its name.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import re
import tomllib
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any, NamedTuple

from ctograph.config import ALIASES, Scenario, read_toml, resolve_paths
from ctograph.constraints import ConfigError
from ctograph.controllers import ControllerSpec
from ctograph.experiments.published import BUILTIN_COMPARE, read_published
from ctograph.experiments.shipped import SHIPPED_SWEEPS, shipped_text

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
    "shipped_sweep",
    "table1_sweep",
]

MODES = ("one-at-a-time", "grid")

_TOP_KEYS = (
    "name", "description", "mode", "compare", "seeds", "base", "vary", "controllers",
    "baseline", "ranking", "keep_counts",
)  # fmt: skip
_CONTROLLER_KEYS = ("name", "label", "params")
#: Keys of a controller that belong in [[controllers]], not among the scenario's fields.
_CONTROLLER_FIELDS = ("algorithm", "params")
_KEY_LEN = 16

#: A sweep's name is the folder of its store (``results/<name>``): one path component of
#: these characters, not starting with a dot.
NAME_PATTERN = re.compile(r"[A-Za-z0-9_][A-Za-z0-9._+-]{0,99}")
#: Labels the report uses for the bounds' rows; no controller may take them.
RESERVED_LABELS = ("rho*", "rho*-start")
MAX_LABEL = 64
#: Seeds are stored as 64-bit integers.
MAX_SEED = 2**63 - 1
#: Limits of one sweep's plan: every run's key is held in memory while it plans (about
#: 0.3 kB a run) and the report has a row per cell and controller.
MAX_RUNS = 1_000_000
MAX_CELLS = 100_000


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
    parameter or the seed gives another key. A ``sumo`` run's key holds the
    installed libsumo's version too: SUMO's car following and routing change
    between its versions, so a stored run is not reused under another.
    """
    return _keyer(scenario, controller)(seed)


#: Controller parameters added after 0.2, with their defaults: a run at the default leaves
#: them out of its key, so that the keys stored before they existed stay what they were.
_ADDED_LATER = {"predictor": "uniform", "max_expansions": -1}


def _keyer(scenario: Scenario, controller: ControllerSpec):
    """``seed -> run_key(scenario, controller, seed)``, hashing the common prefix once."""
    params = {
        k: v for k, v in controller.params.items() if k not in _ADDED_LATER or _ADDED_LATER[k] != v
    }
    d = {**scenario.identity(), "algorithm": controller.name, "params": params}
    if scenario.target_motion == "sumo":  # SUMO's own models change between its versions
        from ctograph.sumo import sumo_version

        d["sumo"] = sumo_version()
    prefix = hashlib.sha256(
        (json.dumps(d, sort_keys=True, separators=(",", ":")) + "#seed=").encode("utf-8")
    )

    def key(seed: int) -> str:
        h = prefix.copy()
        h.update(str(int(seed)).encode("ascii"))
        return h.hexdigest()[:_KEY_LEN]

    return key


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


class Task(NamedTuple):
    """One run: world ``scenario``, controller ``spec`` and ``seed``, stored under ``key``.

    ``cell`` and ``controller`` are indices into :attr:`Sweep.cells` and
    :attr:`Sweep.controllers`.
    """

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
    baseline : str or None
        The label of the controller paired differences compare the others with.
    ranking : tuple of str
        Labels in the order the sweep expects, weakest first (the paper's ranking,
        say): the report marks a controller of it that is not above the one before.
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
    baseline: str | None = None
    ranking: tuple[str, ...] = ()
    keep_counts: bool = False

    # ----------------------------------------------------------- expansion
    @cached_property
    def tasks(self) -> tuple[Task, ...]:
        """Every run, in table order: by cell, then controller, then seed."""
        out = []
        specs = [ctrl.spec for ctrl in self.controllers]
        for cell in self.cells:
            for k, spec in enumerate(specs):
                key = _keyer(cell.scenario, spec)
                out.extend(
                    Task(key(seed), cell.index, k, seed, cell.scenario, spec, self.keep_counts)
                    for seed in self.seeds
                )
        return tuple(out)

    @cached_property
    def keys(self) -> dict[str, Task]:
        """Run key -> task."""
        return {t.key: t for t in self.tasks}

    @property
    def n_runs(self) -> int:
        return len(self.cells) * len(self.controllers) * len(self.seeds)

    @cached_property
    def _sections_of(self) -> tuple[tuple[str, ...], ...]:
        out: list[list[str]] = [[] for _ in self.cells]
        for sec in self.sections:
            for c in sec.cells:
                out[c].append(sec.parameter)
        return tuple(tuple(x) for x in out)

    def sections_of(self, cell: int) -> tuple[str, ...]:
        """The parameters of the sections cell ``cell`` is in (the base: all of them)."""
        return self._sections_of[cell]

    def label_index(self, label: str) -> int:
        """Index of the controller labelled ``label``."""
        return [c.label for c in self.controllers].index(label)

    @property
    def pairs(self) -> tuple[tuple[int, int], ...]:
        """(lower, upper) controller indices of the paired differences, in report order.

        Every controller against :attr:`baseline` if the sweep names one; else
        the neighbours of :attr:`ranking` if it declares one; else every
        controller against the first.
        """
        n = len(self.controllers)
        if self.baseline is None and self.ranking:
            idx = [self.label_index(label) for label in self.ranking]
            return tuple(zip(idx, idx[1:], strict=False))
        b = 0 if self.baseline is None else self.label_index(self.baseline)
        return tuple((b, k) for k in range(n) if k != b)

    def expected_above(self, k: int) -> int | None:
        """The controller that ``k`` is expected to beat (the one before it in the ranking)."""
        label = self.controllers[k].label
        if label not in self.ranking[1:]:
            return None
        return self.label_index(self.ranking[self.ranking.index(label) - 1])

    def expects(self, lower: int, upper: int) -> bool:
        """Whether the ranking expects ``upper`` above ``lower`` (neighbours in it)."""
        return self.expected_above(upper) == lower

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
        if self.baseline is not None:
            d["baseline"] = self.baseline
        if self.ranking:
            d["ranking"] = list(self.ranking)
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
        for key in ("name", "description", "mode", "compare", "baseline", "ranking", "seeds",
                    "keep_counts"):  # fmt: skip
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
    """Read and validate a sweep file (TOML), or a sweep shipped with the package by name.

    ``path`` names a file; if there is none of that name and it is the name of
    a shipped sweep (``table1``, ``table1-plus``), that one.
    """
    path = Path(path)
    if not path.exists() and str(path) in SHIPPED_SWEEPS:
        return shipped_sweep(str(path))
    source = f"sweep file {str(path)!r}"
    shipped = ", ".join(SHIPPED_SWEEPS)
    if not path.exists():
        if path.is_symlink():
            raise ConfigError(f"{source}: a broken symbolic link")
        raise ConfigError(f"{source}: no such file (nor a shipped sweep: {shipped})")
    data = read_toml(path, source)
    if "name" not in data:
        if not NAME_PATTERN.fullmatch(path.stem):
            raise ConfigError(
                f"{source}: the file's name {path.stem!r} is not a sweep name (letters, digits, "
                "'.', '_', '+', '-'): give one with name = \"...\""
            )
        data["name"] = path.stem
    return parse_sweep(data, source=source, root=path.parent)


def shipped_sweep(name: str) -> Sweep:
    """A sweep shipped in ``ctograph/data`` by name (``table1``, ``table1-plus``)."""
    if name not in SHIPPED_SWEEPS:
        raise ConfigError(f"sweep={name!r}: not a shipped sweep ({', '.join(SHIPPED_SWEEPS)})")
    file = SHIPPED_SWEEPS[name]
    data = tomllib.loads(shipped_text(file))
    return parse_sweep(data, source=f"sweep file 'ctograph/data/{file}'")


def table1_sweep() -> Sweep:
    """The paper's Table 1 experiment (docs/model.md §8), as shipped in the package."""
    return shipped_sweep("table1")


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
        fail(f"unknown key {_short(unknown[0])} (allowed: {', '.join(_TOP_KEYS)})")

    name = data.get("name", "sweep")
    if not isinstance(name, str) or not NAME_PATTERN.fullmatch(name):
        fail(
            f"name={_short(name)}: must be one folder name of at most 100 letters, digits, "
            "'.', '_', '+' or '-', not starting with '.' (it names the store results/<name>)"
        )
    description = data.get("description", "")
    if not isinstance(description, str):
        fail(f"description={_short(description)}: must be a string")
    mode = data.get("mode", "one-at-a-time")
    if mode not in MODES:
        fail(f"mode={mode!r}: must be one of {', '.join(repr(m) for m in MODES)}")

    compare = _parse_compare(data.get("compare"), root, fail)
    seeds = _parse_seeds(data.get("seeds"), fail)
    base_data, vary_data = _resolve_graph_paths(data.get("base", {}), data.get("vary", {}), root)
    base = _parse_base(base_data, fail)
    vary = _parse_vary(vary_data, base, fail)
    controllers = _parse_controllers(data.get("controllers"), base, fail)
    labels = [c.label for c in controllers]
    baseline = data.get("baseline")
    if baseline is not None and (not isinstance(baseline, str) or baseline not in labels):
        fail(
            f"baseline={_short(baseline)}: must be the label of a controller ({', '.join(labels)})"
        )
    ranking = _parse_ranking(data.get("ranking"), labels, fail)
    keep_counts = data.get("keep_counts", False)
    if not isinstance(keep_counts, bool):
        fail(f"keep_counts={_short(keep_counts)}: must be true or false")
    _check_plan(mode, vary, len(controllers), len(seeds), fail)
    cells, sections = _expand(mode, base, vary)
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
        baseline=baseline,
        ranking=ranking,
        keep_counts=keep_counts,
    )


def _short(value, n: int = 60) -> str:
    """``repr(value)``, cut to ``n`` characters (an error line stays one short line)."""
    text = repr(value)
    return text if len(text) <= n else f"{text[: n - 3]}..."


def _parse_ranking(value, labels: list[str], fail) -> tuple[str, ...]:
    if value is None:
        return ()
    how = "a list of two or more distinct controller labels, weakest first"
    if not isinstance(value, list) or len(value) < 2:
        fail(f"ranking={_short(value)}: must be {how}")
    for i, label in enumerate(value):
        if not isinstance(label, str) or label not in labels:
            fail(f"ranking[{i}]={_short(label)}: not a controller's label ({', '.join(labels)})")
    if len(set(value)) != len(value):
        fail(f"ranking: {next(x for x in value if value.count(x) > 1)!r} appears twice")
    return tuple(value)


def _check_plan(mode: str, vary, n_controllers: int, n_seeds: int, fail) -> None:
    """Refuse a plan too large to hold, before expanding it."""
    sizes = [len(values) for _, values in vary]
    if mode == "grid":
        n_cells = math.prod(sizes)
    else:
        n_cells = max(1, sum(sizes) - max(0, len(sizes) - 1))  # the base counted once
    n_runs = n_cells * n_controllers * n_seeds
    what = f"{n_cells:,} cells x {n_controllers} controllers x {n_seeds:,} seeds = {n_runs:,} runs"
    if n_cells > MAX_CELLS:
        fail(f"{what}: more than {MAX_CELLS:,} cells (the report has a row per cell); "
             "split it into several sweeps")  # fmt: skip
    if n_runs > MAX_RUNS:
        fail(f"{what}: more than {MAX_RUNS:,} runs in one sweep (each run's key is held in "
             "memory while it plans); split it into several sweeps")  # fmt: skip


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
        fail(f"compare={_short(value)}: must be 'table1' or the path of a CSV file")
    if value in BUILTIN_COMPARE:
        return value
    path = Path(value)
    if not path.is_absolute() and root is not None:
        path = Path(root) / path
    if not path.exists() and not path.is_symlink():
        fail(f"compare={_short(value)}: no such file (must be 'table1' or the path of a CSV file)")
    try:
        read_published(path)  # validates the file and its columns
    except ConfigError as exc:
        fail(str(exc))
    return str(path.resolve())


def _parse_seeds(value, fail) -> tuple[int, ...]:
    how = "a list of distinct integers >= 0, or a table {start = 0, count = 20}"
    seed_rule = "an integer in [0, 2^63 - 1] (seeds are stored as 64-bit integers)"
    if value is None:
        fail(f"seeds: missing (must be {how})")

    def is_seed(x):
        return isinstance(x, int) and not isinstance(x, bool) and 0 <= x <= MAX_SEED

    if isinstance(value, list):
        if not value:
            fail(f"seeds=[]: must be {how}")
        if len(value) > MAX_RUNS:
            fail(f"seeds: {len(value):,} seeds, more than the {MAX_RUNS:,} runs of a sweep")
        for i, s in enumerate(value):
            if not is_seed(s):
                fail(f"seeds[{i}]={_short(s)}: must be {seed_rule}")
        if len(set(value)) != len(value):
            seen = set()
            dup = next(s for s in value if s in seen or seen.add(s))
            fail(f"seeds: {dup} appears twice (seeds must be distinct)")
        return tuple(value)
    if isinstance(value, dict):
        unknown = [k for k in value if k not in ("start", "count", "stop")]
        if unknown:
            fail(f"seeds: unknown key {_short(unknown[0])} (allowed: start, count, stop)")
        start = value.get("start", 0)
        if not is_seed(start):
            fail(f"seeds.start={_short(start)}: must be {seed_rule}")
        if ("count" in value) == ("stop" in value):
            fail("seeds: give exactly one of count and stop (stop is excluded)")
        if "count" in value:
            count = value["count"]
            if isinstance(count, bool) or not isinstance(count, int) or count < 1:
                fail(f"seeds.count={_short(count)}: must be an integer >= 1")
            stop = start + count
        else:
            stop = value["stop"]
            if isinstance(stop, bool) or not isinstance(stop, int) or stop <= start:
                fail(f"seeds.stop={_short(stop)}: must be an integer > start={start}")
        if stop - 1 > MAX_SEED:
            fail(f"seeds: the last seed {stop - 1} is above 2^63 - 1 (seeds are stored as "
                 "64-bit integers)")  # fmt: skip
        if stop - start > MAX_RUNS:
            fail(f"seeds: {stop - start:,} seeds, more than the {MAX_RUNS:,} runs a sweep may "
                 "hold (each run's key is held in memory while it plans)")  # fmt: skip
        return tuple(range(start, stop))
    fail(f"seeds={_short(value)}: must be {how}")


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
            fail(
                f"vary.{_short(raw)[1:-1]}: not a scenario field "
                f"(allowed: {', '.join(allowed)}, sr, rv, ur)"
            )
        if name in seen:
            fail(f"vary.{raw}: {name} is varied twice")
        seen.add(name)
        if not isinstance(values, list) or not values:
            fail(f"vary.{raw}={_short(values)}: must be a non-empty list of values")
        if len(values) > MAX_CELLS:
            fail(f"vary.{raw}: {len(values):,} values, more than the {MAX_CELLS:,} cells of a "
                 "sweep (the report has a row per cell)")  # fmt: skip
        coerced: dict[Any, int] = {}
        for i, v in enumerate(values):
            if isinstance(v, list | dict):
                fail(f"vary.{raw}[{i}]={_short(v)}: must be a single value")
            try:
                x = getattr(base.replace(**{name: v}), name)
            except ConfigError as exc:
                fail(f"vary.{raw}[{i}]: {exc}")
            if x in coerced:
                fail(f"vary.{raw}[{i}]={_short(v)}: appears twice")
            coerced[x] = i
        out.append((name, tuple(coerced)))
    return tuple(out)


def _parse_controllers(value, base: Scenario, fail) -> tuple[SweepController, ...]:
    how = 'a non-empty list of [[controllers]] tables with name = "..." (or of names)'
    if not isinstance(value, list) or not value:
        fail(f"controllers: {'missing' if value is None else _short(value)} (must be {how})")
    out: list[SweepController] = []
    for i, entry in enumerate(value):
        where = f"controllers[{i}]"
        if isinstance(entry, str):
            entry = {"name": entry}
        if not isinstance(entry, dict):
            fail(f'{where}={_short(entry)}: must be a table with name = "..." or a name')
        unknown = [k for k in entry if k not in _CONTROLLER_KEYS]
        if unknown:
            fail(
                f"{where}: unknown key {_short(unknown[0])} "
                f"(allowed: {', '.join(_CONTROLLER_KEYS)})"
            )
        if "name" not in entry:
            fail(f"{where}: missing name (a registered controller)")
        params = entry.get("params", {})
        if not isinstance(params, dict):
            fail(f"{where}.params={_short(params)}: must be a table of controller parameters")
        try:
            cspec = ControllerSpec(entry["name"], params)
        except ConfigError as exc:
            fail(f"{where}: {exc}")
        label = entry.get("label", cspec.name)
        if (
            not isinstance(label, str) or not label.strip() or label.strip() != label
            or len(label) > MAX_LABEL or not label.isprintable()
        ):  # fmt: skip
            fail(f"{where}.label={_short(label)}: must be a name of at most {MAX_LABEL} printable "
                 "characters without surrounding spaces")  # fmt: skip
        if label in RESERVED_LABELS:
            fail(f"{where}.label={label!r}: reserved for the bounds' rows "
                 f"({', '.join(RESERVED_LABELS)}); give another label")  # fmt: skip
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
