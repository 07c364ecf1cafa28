"""The report on the terminal (rich tables): ``ctograph results`` and the summary after a sweep."""

from __future__ import annotations

from ctograph.experiments.markdown import cell_text
from ctograph.experiments.results import Results
from ctograph.experiments.tables import (
    MARK_ORDER,
    Grid,
    Row,
    Table,
    build_tables,
    paired_legend,
    pairs_text,
    ranking_text,
    seeds_text,
)

__all__ = ["print_report"]


def print_report(results: Results, brief: bool = False, console=None) -> None:
    """Print the tables: ours (and, unless ``brief``, the published values and the pairs).

    Parameters
    ----------
    results : Results
    brief : bool, default False
        Only our numbers (and the bounds): the summary after a sweep.
    console : rich.console.Console, optional
        Where to print; standard output by default.
    """
    from rich.console import Console

    console = Console() if console is None else console
    sweep = results.sweep
    tables = build_tables(results, paper=not brief)
    console.print(
        f"[bold]{sweep.name}[/]: rho mean ± sd over {seeds_text(sweep.seeds)}; "
        f"{results.n_stored} of {sweep.n_runs} runs stored"
    )
    for table in tables.sections:
        console.print(_section(table, tables.paper))
    if tables.grid is not None:
        console.print(_grid(tables.grid))
    if sweep.ranking:
        console.print(f"{MARK_ORDER} not above the controller before it ({ranking_text(sweep)})")
    if results.has_bounds:
        console.print(
            f"rho*: exact ceiling (teleporting observers); rho*-start: start-aware; "
            f"{results.n_bounds} of {results.n_worlds} worlds. share: mean over seeds of "
            "rho / rho*-start."
        )
    if brief or len(sweep.controllers) < 2:
        return
    for table in tables.paired:
        console.print(_pairs(table))
    console.print(
        f"mean over seeds of rho(upper) − rho(lower) [95 % t interval], {pairs_text(sweep)}; "
        f"{paired_legend(sweep)}"
    )


def _columns(table: Table, title: str, stub_columns: list[str]):
    from rich.table import Table as RichTable

    out = RichTable(title=title, title_justify="left")
    for name in stub_columns:
        out.add_column(name)
    for name in table.columns:
        out.add_column(name, justify="right")
    return out


def _section(table: Table, paper: bool):
    """A section's rich table: two label columns with the published rows, else one."""
    out = _columns(table, table.title, [table.stub, ""] if paper else [table.stub])
    rows = table.rows
    for i, row in enumerate(rows):
        cells = [cell_text(c) for c in row.cells]
        if row.what in ("bound", "start-aware"):
            style = "bold" if row.what == "bound" else ""
            first = [row.label, row.what] if paper else [row.series]
            out.add_row(*first, *cells, style=style)
        elif paper:  # a line under each controller's group
            last = i + 1 == len(rows) or rows[i + 1].opens_group
            out.add_row(row.label, row.what, *cells, style=_style(row), end_section=last)
        else:
            first = row.series if row.what == "ours" else f"  {row.what}"
            out.add_row(first, *cells, style=_style(row, paper=False))
    return out


def _style(row: Row, paper: bool = True) -> str | None:
    if row.what == "paper" or (row.what == "share" and not paper):
        return "dim"
    return None


def _grid(grid: Grid):
    """Every cell of a grid sweep: the varied fields, then mean ± sd of each controller."""
    from rich.table import Table as RichTable

    out = RichTable(title="All cells", title_justify="left")
    for name in grid.head:
        out.add_column(name, justify="right", no_wrap=True)
    for row in grid.rows:
        out.add_row(*(cell_text(c) for c in row))
    return out


def _pairs(table: Table):
    """The paired differences of a section (ours only)."""
    out = _columns(table, f"Paired differences, {table.title}", [table.stub])
    for row in table.rows:
        if row.what == "ours":
            out.add_row(row.series, *(cell_text(c) for c in row.cells))
    return out
