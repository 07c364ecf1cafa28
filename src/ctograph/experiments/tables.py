"""The report as tables, in no format: what every writer (Markdown, LaTeX, terminal) shows.

:func:`build_tables` turns :class:`~ctograph.experiments.results.Results`
into

- one :class:`Table` per section (the Table 1 layout): for each controller a
  group of rows ``ours`` (mean ± sd), ``paper`` and ``diff`` (when the sweep
  compares), ``share`` (when bounds are stored); then the group ``bound`` and
  ``start-aware`` of rho* and rho*-start;
- one :class:`Table` of paired differences per section: for each pair of the
  sweep (every controller against the baseline, or the neighbours of its
  ranking) the rows ``ours`` (mean [95 % interval]) and ``paper``;
- for a grid sweep, a :class:`Grid` of every cell.

The mark :data:`MARK_ORDER` (not above the controller before it) and the
verdict "reversed" appear only where the sweep declares the order it
expects (``ranking``); the published rows only where it compares with a
table (``compare``).

A cell of a table is a value that keeps its meaning (:class:`MeanSd`,
:class:`Signed`, :class:`Paired`) or plain text; each writer decides how it
looks. The text pieces shared by the writers (titles, the seeds, the
controllers) are here too.
"""

from __future__ import annotations

from dataclasses import dataclass

from ctograph.experiments.results import Results
from ctograph.experiments.summary import (
    BOUND_LABEL,
    BOUND_START_LABEL,
    paired_rows,
    table_rows,
)
from ctograph.experiments.sweep import Sweep
from ctograph.roads import shipped_attribution

__all__ = [
    "MARK_ORDER",
    "MARK_REVERSED",
    "MARK_UNRESOLVED",
    "Grid",
    "MeanSd",
    "Paired",
    "Row",
    "Signed",
    "Table",
    "Tables",
    "base_text",
    "build_tables",
    "map_credit",
    "controllers_text",
    "paired_legend",
    "pairs_text",
    "ranking_text",
    "section_title",
    "seeds_text",
    "value_text",
]

#: Titles of the paper's three sections.
TITLES = {
    "sensor_range": "Sensor range (SR)",
    "target_speed": "Relative velocity (RV)",
    "update_rate": "Update rate (UR)",
}
MARK_ORDER = "†"  # ours not above the controller before it in the declared ranking
MARK_REVERSED = "✗"
MARK_UNRESOLVED = "~"


# -------------------------------------------------------------------- cells
@dataclass(frozen=True)
class MeanSd:
    """``mean ± sd``: the mean with ``digits`` decimals, the sd with 3.

    ``flagged``: ours is not above the controller before it (:data:`MARK_ORDER`).
    A NaN sd shows the mean alone, a NaN mean a dash.
    """

    mean: float
    sd: float
    digits: int = 3
    flagged: bool = False


@dataclass(frozen=True)
class Signed:
    """A signed number (a difference) with ``digits`` decimals; a dash if NaN."""

    value: float
    digits: int = 3


@dataclass(frozen=True)
class Paired:
    """A paired difference: ``mean [low, high]`` over ``n`` seeds and its verdict.

    ``verdict``: None (the ordering holds, or nothing to say), ``"reversed"``
    (the ranking expects the pair's order and the interval is below 0) or
    ``"unresolved"`` (it contains 0).
    """

    n: int
    mean: float
    low: float
    high: float
    verdict: str | None


Cell = MeanSd | Signed | Paired | str


# ------------------------------------------------------------------- tables
#: Row kinds that open a group of rows (and carry its label).
OPENING = ("ours", "bound")


@dataclass(frozen=True)
class Row:
    """One row: ``what`` of ``series``, one cell per column.

    Attributes
    ----------
    series : str
        A controller's label, a pair ``"a → b"``, ``rho*`` or ``rho*-start``.
    what : str
        ``ours``, ``paper``, ``diff``, ``share``, ``bound`` or ``start-aware``.
    cells : tuple
    """

    series: str
    what: str
    cells: tuple[Cell, ...]

    @property
    def opens_group(self) -> bool:
        """Whether the row starts a group (a controller's, a pair's, the bounds')."""
        return self.what in OPENING

    @property
    def label(self) -> str:
        """The first column in the two-column layout: the series on a group's first row."""
        return self.series if self.opens_group else ""


@dataclass(frozen=True)
class Table:
    """One section's table: ``stub`` heads the label column, ``columns`` the values."""

    title: str
    stub: str
    columns: tuple[str, ...]
    rows: tuple[Row, ...]


@dataclass(frozen=True)
class Grid:
    """Every cell of a grid sweep: the varied fields, then mean ± sd per controller (and bound)."""

    head: tuple[str, ...]
    rows: tuple[tuple[Cell, ...], ...]


@dataclass(frozen=True)
class Tables:
    """Every table of a report.

    Attributes
    ----------
    results : Results
    paper : bool
        Whether the tables hold the rows of the published values.
    sections, paired : tuple of Table
    grid : Grid or None
    """

    results: Results
    paper: bool
    sections: tuple[Table, ...]
    paired: tuple[Table, ...]
    grid: Grid | None


def build_tables(results: Results, paper: bool = True) -> Tables:
    """The tables of ``results``; ``paper=False`` leaves the published values out."""
    paper = paper and results.sweep.compare is not None
    sweep = results.sweep
    grid = _grid(results) if sweep.mode == "grid" and len(sweep.vary) > 1 else None
    sections, paired = _section_tables(results, paper), _paired_tables(results, paper)
    return Tables(results, paper, sections, paired, grid)


def _section_tables(results: Results, paper: bool) -> tuple[Table, ...]:
    rows = {(r["section"], r["value"], r["controller"]): r for r in table_rows(results)}
    bounds = results.has_bounds
    tables = []
    for sec in results.sections():
        out = []
        for ctrl in results.sweep.controllers:
            found = [rows[(sec.parameter, v, ctrl.label)] for v in sec.values]
            ours = (MeanSd(r["mean"], r["sd"], flagged=r["above_previous"] is False) for r in found)
            out.append(Row(ctrl.label, "ours", tuple(ours)))
            if paper:
                published = (MeanSd(r["paper_mean"], r["paper_sd"], 2) for r in found)
                out.append(Row(ctrl.label, "paper", tuple(published)))
                out.append(Row(ctrl.label, "diff", tuple(Signed(r["diff"]) for r in found)))
            if bounds:
                share = (MeanSd(r["share_mean"], r["share_sd"]) for r in found)
                out.append(Row(ctrl.label, "share", tuple(share)))
        if bounds:
            for label, what in ((BOUND_LABEL, "bound"), (BOUND_START_LABEL, "start-aware")):
                found = [rows[(sec.parameter, v, label)] for v in sec.values]
                out.append(Row(label, what, tuple(MeanSd(r["mean"], r["sd"]) for r in found)))
        head = tuple(value_text(v) for v in sec.values)
        tables.append(Table(section_title(sec.parameter), "controller", head, tuple(out)))
    return tuple(tables)


def _paired_tables(results: Results, paper: bool) -> tuple[Table, ...]:
    rows = {(r["section"], r["value"], r["lower"], r["upper"]): r for r in paired_rows(results)}
    ctrls = results.sweep.controllers
    tables = []
    for sec in results.sections():
        out = []
        for lo, hi in results.sweep.pairs:
            pair = f"{ctrls[lo].label} → {ctrls[hi].label}"
            found = [rows[(sec.parameter, v, ctrls[lo].label, ctrls[hi].label)] for v in sec.values]
            out.append(Row(pair, "ours", tuple(_paired(r) for r in found)))
            if paper:
                out.append(Row(pair, "paper", tuple(Signed(r["paper_diff"], 2) for r in found)))
        head = tuple(value_text(v) for v in sec.values)
        tables.append(Table(section_title(sec.parameter), "pair", head, tuple(out)))
    return tuple(tables)


def _paired(r: dict) -> Paired:
    verdict = None
    if r["resolved"] is False:
        verdict = "unresolved"
    elif r["holds"] is False:
        verdict = "reversed"
    return Paired(r["n"], r["mean"], r["ci_low"], r["ci_high"], verdict)


def _grid(results: Results) -> Grid:
    sweep = results.sweep
    names = [name for name, _ in sweep.vary]
    _, mean, sd = results.stats()
    head = names + [c.label for c in sweep.controllers]
    ceilings = []
    if results.has_bounds:
        head += [BOUND_LABEL, BOUND_START_LABEL]
        ceilings = [results.bound_stats(), results.bound_stats(start=True)]
    rows = []
    for cell in sweep.cells:
        c = cell.index
        row: list[Cell] = [value_text(getattr(cell.scenario, f)) for f in names]
        row += [MeanSd(mean[c, k], sd[c, k]) for k in range(len(sweep.controllers))]
        row += [MeanSd(bmean[c], bsd[c]) for _, bmean, bsd in ceilings]
        rows.append(tuple(row))
    return Grid(tuple(head), tuple(rows))


# --------------------------------------------------------------------- text
def section_title(parameter: str) -> str:
    """The title of the section varying ``parameter`` (the paper's, for SR, RV and UR)."""
    return TITLES.get(parameter, parameter)


def value_text(v) -> str:
    """A swept value as text: floats in their shortest form (``0.25``, ``5``)."""
    if isinstance(v, float):
        return f"{v:g}"
    return str(v)


def seeds_text(seeds: tuple[int, ...]) -> str:
    """``20 seeds (0..19)``, or the seeds listed if they are not a range."""
    if len(seeds) > 1 and seeds == tuple(range(seeds[0], seeds[0] + len(seeds))):
        return f"{len(seeds)} seeds ({seeds[0]}..{seeds[-1]})"
    return f"{len(seeds)} seed{'s' if len(seeds) != 1 else ''} ({', '.join(map(str, seeds))})"


def map_credit(sweep: Sweep) -> str:
    """The credit a shipped map's data requires, if a world of the sweep is on one; else ``""``."""
    credits = sorted({shipped_attribution(cell.scenario.graph) for cell in sweep.cells} - {""})
    return "Map data " + "; ".join(credits) + " (ODbL)" if credits else ""


def base_text(sweep: Sweep) -> str:
    """The base scenario as ``field=value, ...``."""
    return ", ".join(f"{k}={value_text(v)}" for k, v in sweep.base.to_dict().items())


def controllers_text(sweep: Sweep) -> str:
    """The controllers with their parameters: ``label = algorithm (p=v, ...); ...``."""
    parts = []
    for c in sweep.controllers:
        params = ", ".join(f"{k}={value_text(v)}" for k, v in c.params.items())
        name = c.label if c.label == c.algorithm else f"{c.label} = {c.algorithm}"
        parts.append(f"{name} ({params})" if params else name)
    return "; ".join(parts)


def ranking_text(sweep: Sweep) -> str:
    """The declared ranking: ``kmeans → hc → ...`` (empty if the sweep declares none)."""
    return " → ".join(sweep.ranking)


def pairs_text(sweep: Sweep) -> str:
    """What the paired differences compare, in words."""
    if sweep.baseline is None and sweep.ranking:
        return f"neighbours in the ranking {ranking_text(sweep)}"
    base = sweep.baseline if sweep.baseline is not None else sweep.controllers[0].label
    return f"each controller against {base}"


def paired_legend(sweep: Sweep, marks: tuple[str, str] = (MARK_REVERSED, MARK_UNRESOLVED)) -> str:
    """The meaning of the paired differences' marks (``marks``: reversed, unresolved)."""
    reversed_, unresolved = marks
    text = f"{unresolved}: not resolved (the interval contains 0)"
    if sweep.ranking:
        text = (
            f"{reversed_}: the ranking {ranking_text(sweep)} expects the pair's order and the "
            f"interval is below 0 (reversed); " + text
        )
    return text
