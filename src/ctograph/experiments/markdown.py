"""The report as Markdown (report.md): the Table 1 layout, then the paired differences."""

from __future__ import annotations

import math

from ctograph.experiments.results import Results
from ctograph.experiments.tables import (
    MARK_ORDER,
    MARK_REVERSED,
    MARK_UNRESOLVED,
    Cell,
    Grid,
    MeanSd,
    Paired,
    Signed,
    Table,
    base_text,
    build_tables,
    controllers_text,
    map_credit,
    paired_legend,
    pairs_text,
    ranking_text,
    seeds_text,
)

__all__ = ["DASH", "cell_text", "to_markdown"]

DASH = "–"


def number_text(x: float, digits: int = 3, signed: bool = False) -> str:
    """``x`` with ``digits`` decimals (``+`` or ``-`` first if ``signed``); a dash if NaN."""
    if x is None or not math.isfinite(x):
        return DASH
    return f"{x:+.{digits}f}" if signed else f"{x:.{digits}f}"


def cell_text(cell: Cell) -> str:
    """A table cell as plain text (Markdown and the terminal)."""
    if isinstance(cell, MeanSd):
        if not math.isfinite(cell.mean):
            text = DASH
        elif not math.isfinite(cell.sd):
            text = number_text(cell.mean, cell.digits)
        else:
            text = f"{number_text(cell.mean, cell.digits)} ± {number_text(cell.sd)}"
        return text + (MARK_ORDER if cell.flagged else "")
    if isinstance(cell, Signed):
        return number_text(cell.value, cell.digits, signed=True)
    if isinstance(cell, Paired):
        if cell.n == 0:
            return DASH
        mark = {"unresolved": f" {MARK_UNRESOLVED}", "reversed": f" {MARK_REVERSED}"}
        ci = ""
        if math.isfinite(cell.low):
            ci = f" [{number_text(cell.low, signed=True)}, {number_text(cell.high, signed=True)}]"
        return f"{number_text(cell.mean, signed=True)}{ci}{mark.get(cell.verdict, '')}"
    return str(cell)


def md(text: str) -> str:
    """``text`` safe in a Markdown table cell (a ``|`` would end the cell)."""
    return str(text).replace("|", "\\|")


def what_text(row, paper: bool) -> str:
    """The second column: the row's kind; nothing for ours when there is nothing else."""
    return "" if row.what == "ours" and not paper else row.what


def _table(table: Table, paper: bool = True) -> list[str]:
    out = ["| " + " | ".join([table.stub, "", *map(md, table.columns)]) + " |"]
    out.append("|:--|:--|" + "--:|" * len(table.columns))
    for row in table.rows:
        cells = [md(row.label), what_text(row, paper), *(md(cell_text(c)) for c in row.cells)]
        out.append("| " + " | ".join(cells) + " |")
    return out


def _grid(grid: Grid) -> list[str]:
    out = ["| " + " | ".join(map(md, grid.head)) + " |", "|" + "--:|" * len(grid.head)]
    return out + ["| " + " | ".join(md(cell_text(c)) for c in row) + " |" for row in grid.rows]


def bound_legend(results: Results) -> str:
    """What the bound rows and the share rows are (one paragraph)."""
    return (
        "rho*: exact ceiling on rho, the mean over steps of the largest number of "
        "targets N disks of radius SR can cover (teleporting observers), / M; "
        "rho*-start (start-aware): the same with only the targets an observer can "
        "reach from its start at its speed; mean ± sd over seeds, bounds of "
        f"{results.n_bounds} of {results.n_worlds} worlds stored "
        f"(ctograph {', '.join(results.bound_versions) or '?'}). share: mean over seeds of "
        "rho / rho*-start on the same world (cell and seed), ± sd."
    )


def to_markdown(results: Results) -> str:
    """The report as Markdown: Table 1 layout, then the paired differences."""
    sweep = results.sweep
    tables = build_tables(results)
    out = [f"# Sweep `{sweep.name}`", ""]
    if sweep.description:
        out += [sweep.description, ""]
    out += [
        f"rho = ANOT / M, mean ± sd (ddof = 1) over {seeds_text(sweep.seeds)} per cell; "
        f"{results.n_stored} of {sweep.n_runs} runs stored"
        f" (ctograph {', '.join(results.versions) or '?'}).",
        "",
        f"- Base: `{base_text(sweep)}`",
        f"- Controllers: {controllers_text(sweep)}",
    ]
    if map_credit(sweep):
        out.append(f"- {map_credit(sweep)}.")
    if tables.paper:
        out.append(f"- paper: the published values ({sweep.compare}); diff = ours − paper.")
    if sweep.ranking:
        out.append(
            f"- {MARK_ORDER}: ours is not above the controller before it in the ranking "
            f"{ranking_text(sweep)} (that ordering does not hold in ours)."
        )
    if results.has_bounds:
        out.append(f"- {bound_legend(results)}")
    for table in tables.sections:
        out += ["", f"## {md(table.title)}", "", *_table(table, tables.paper)]
    if tables.grid is not None:
        out += ["", "## All cells", "", *_grid(tables.grid)]
    if len(sweep.controllers) > 1:
        if sweep.ranking and sweep.baseline is None:
            legend = (
                f"No mark: the ordering {ranking_text(sweep)} holds in ours (the interval is "
                f"above 0); {MARK_REVERSED}: it is reversed (the interval is below 0); "
                f"{MARK_UNRESOLVED}: not resolved (the interval contains 0)."
            )
        else:
            legend = f"Pairs: {pairs_text(sweep)}. {paired_legend(sweep)}."
        out += [
            "",
            "## Paired differences",
            "",
            "rho(upper) − rho(lower) on the same seeds, hence identical worlds: mean over seeds "
            f"[95 % Student-t interval]. {legend}"
            + (" paper: the difference of the published means." if tables.paper else ""),
        ]
        for table in tables.paired:
            out += ["", f"### {md(table.title)}", "", *_table(table, tables.paper)]
    return "\n".join(out).rstrip() + "\n"
