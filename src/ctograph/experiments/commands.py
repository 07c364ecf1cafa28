"""Command-line commands of the experiment layer: ``sweep``, ``table1``, ``results``.

:func:`register` adds them to the main ``ctograph`` typer app. Bad input
raises :class:`~ctograph.constraints.ConfigError` (one line; the main CLI
prints it and exits with status 2) before anything is written.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated

import typer

from ctograph.constraints import ConfigError

__all__ = ["register"]

FORMATS = ("text", "markdown", "latex", "csv")
QUICK_SEEDS = 5
QUICK_STEPS = 500

_Out = Annotated[
    Path | None, typer.Option("--out", "-o", help="Store and report directory.", show_default=False)
]
_Jobs = Annotated[
    int, typer.Option("--jobs", "-j", help="Local worker processes; -1 = all cores, 1 = no pool.")
]
_Backend = Annotated[str, typer.Option("--backend", help="Where runs execute: local or dask.")]
_Scheduler = Annotated[
    str | None,
    typer.Option(
        "--scheduler", help="Dask scheduler address (tcp://host:8786), with --backend dask."
    ),
]
_Quiet = Annotated[bool, typer.Option("--quiet", "-q", help="No progress bar, no summary.")]
_Fresh = Annotated[bool, typer.Option("--fresh", help="Delete the stored runs and start over.")]
_Chunk = Annotated[
    int | None,
    typer.Option("--chunk-size", help="Runs per task and per stored part (default: auto)."),
]
_Figures = Annotated[bool, typer.Option("--figures/--no-figures", help="Write the PNG figures.")]


def register(app: typer.Typer) -> None:
    """Add the commands ``sweep``, ``table1`` and ``results`` to ``app``."""
    app.command("sweep")(sweep)
    app.command("table1")(table1)
    app.command("results")(results)


def _execute(sweep_obj, out, jobs, backend, scheduler, fresh, quiet, chunk_size, figures):
    from ctograph.experiments.report import Results, write_report
    from ctograph.experiments.runner import run_sweep
    from ctograph.experiments.store import Store

    done = run_sweep(
        sweep_obj,
        out,
        jobs=jobs,
        backend=backend,
        scheduler=scheduler,
        fresh=fresh,
        quiet=quiet,
        chunk_size=chunk_size,
    )
    results = Results.from_table(sweep_obj, Store(Path(out), sweep_obj).read())
    write_report(results, out, figures=figures)
    if not quiet:
        _print_text(results, brief=True)
        print(done.describe(), file=sys.stderr)
        print(f"report: {Path(out) / 'report.md'} (.tex, .csv, paired.csv"
              f"{', figures/' if figures else ''})", file=sys.stderr)  # fmt: skip


def sweep(
    spec: Annotated[Path, typer.Argument(help="Sweep file (TOML).", show_default=False)],
    out: _Out = None,
    jobs: _Jobs = -1,
    backend: _Backend = "local",
    scheduler: _Scheduler = None,
    fresh: _Fresh = False,
    quiet: _Quiet = False,
    chunk_size: _Chunk = None,
    figures: _Figures = True,
) -> None:
    """Run a sweep file: every cell x controller x seed, resumable; then its report.

    Runs already in the store are skipped, so the same command after an
    interruption finishes the sweep. The store (Parquet, one row per run) and
    the report go to --out (default results/<name>).
    """
    from ctograph.experiments.sweep import load_sweep

    sweep_obj = load_sweep(spec)
    out = Path("results") / sweep_obj.name if out is None else out
    _execute(sweep_obj, out, jobs, backend, scheduler, fresh, quiet, chunk_size, figures)


def table1(
    seeds: Annotated[
        int | None, typer.Option("--seeds", help="Seeds per cell (0..N-1) [default: 20].")
    ] = None,
    quick: Annotated[
        bool,
        typer.Option(
            "--quick", help=f"A first look: {QUICK_SEEDS} seeds and {QUICK_STEPS} steps per run."
        ),
    ] = False,
    out: _Out = None,
    jobs: _Jobs = -1,
    backend: _Backend = "local",
    scheduler: _Scheduler = None,
    fresh: _Fresh = False,
    quiet: _Quiet = False,
    chunk_size: _Chunk = None,
    figures: _Figures = True,
    show_spec: Annotated[
        bool, typer.Option("--show-spec", help="Print the sweep file and exit.")
    ] = False,
) -> None:
    """The paper's Table 1 (SPEC.md 8): 13 cells x 4 controllers x 20 seeds = 1,040 runs.

    Writes the store and the report (Markdown, LaTeX, CSV, figures) to --out
    (default results/table1, or results/table1-quick with --quick).
    """
    from ctograph.experiments.sweep import shipped_text, table1_sweep

    if seeds is not None and (isinstance(seeds, bool) or seeds < 1):
        raise ConfigError(f"seeds={seeds!r}: must be an integer >= 1")
    sweep_obj = table1_sweep()
    changes = {}
    if quick:
        changes = {"seeds": tuple(range(QUICK_SEEDS)), "n_steps": QUICK_STEPS}
    if seeds is not None:
        start = sweep_obj.seeds[0]
        changes["seeds"] = tuple(range(start, start + seeds))
    if changes:
        sweep_obj = sweep_obj.with_changes(**changes)
    if show_spec:
        text = shipped_text("table1.toml") if not changes else sweep_obj.to_toml()
        sys.stdout.write(text)
        return
    if out is None:
        out = Path("results") / ("table1-quick" if quick else "table1")
    _execute(sweep_obj, out, jobs, backend, scheduler, fresh, quiet, chunk_size, figures)


def results(
    directory: Annotated[
        Path, typer.Argument(help="A sweep's store directory.", show_default=False)
    ],
    fmt: Annotated[
        str, typer.Option("--format", "-f", help="text, markdown, latex or csv.")
    ] = "text",
) -> None:
    """Print the summary table of a stored sweep (complete or not).

    The rows themselves read directly: pandas.read_parquet("DIR/runs"), or in
    DuckDB SELECT * FROM 'DIR/runs/*.parquet'.
    """
    from ctograph.experiments.report import Results, _csv_text, table_rows, to_latex, to_markdown

    if fmt not in FORMATS:
        raise ConfigError(f"format={fmt!r}: must be one of {', '.join(FORMATS)}")
    res = Results.from_store(directory)
    if fmt == "markdown":
        sys.stdout.write(to_markdown(res))
    elif fmt == "latex":
        sys.stdout.write(to_latex(res))
    elif fmt == "csv":
        sys.stdout.write(_csv_text(table_rows(res)))
    else:
        _print_text(res, brief=False)


def _print_text(res, brief: bool) -> None:
    """The tables on the terminal (rich): ours, and with ``brief=False`` the paper and diff."""
    from rich.console import Console
    from rich.table import Table

    from ctograph.experiments.report import (
        MARK_ORDER,
        MARK_REVERSED,
        MARK_UNRESOLVED,
        _by_cell,
        _mean_sd,
        _num,
        _paired_cell,
        _seeds_line,
        _value,
        paired_rows,
        section_title,
        table_rows,
    )

    sweep = res.sweep
    console = Console()
    cells = _by_cell(table_rows(res), ("section", "value", "controller"))
    has_paper = sweep.compare is not None and not brief
    console.print(
        f"[bold]{sweep.name}[/]: rho mean ± sd over {_seeds_line(sweep.seeds)}; "
        f"{res.n_stored} of {sweep.n_runs} runs stored"
    )
    for sec in res.sections():
        table = Table(title=section_title(sec.parameter), title_justify="left")
        table.add_column("controller")
        if has_paper:
            table.add_column("")
        for v in sec.values:
            table.add_column(_value(v), justify="right")
        for ctrl in sweep.controllers:
            rows = {"ours": [], "paper": [], "diff": []}
            for v in sec.values:
                r = cells[(sec.parameter, v, ctrl.label)]
                mark = MARK_ORDER if r["above_previous"] is False else ""
                rows["ours"].append(_mean_sd(r["mean"], r["sd"]) + mark)
                rows["paper"].append(_mean_sd(r["paper_mean"], r["paper_sd"], 2))
                rows["diff"].append(_num(r["diff"], signed=True))
            if has_paper:
                table.add_row(ctrl.label, "ours", *rows["ours"])
                table.add_row("", "paper", *rows["paper"], style="dim")
                table.add_row("", "diff", *rows["diff"], end_section=True)
            else:
                table.add_row(ctrl.label, *rows["ours"])
        console.print(table)
    if len(sweep.controllers) > 1:
        console.print(
            f"{MARK_ORDER} not above the controller before it "
            f"({' → '.join(c.label for c in sweep.controllers)})"
        )
    if brief or len(sweep.controllers) < 2:
        return
    pairs = _by_cell(paired_rows(res), ("section", "value", "lower"))
    ctrls = sweep.controllers
    for sec in res.sections():
        table = Table(
            title=f"Paired differences, {section_title(sec.parameter)}", title_justify="left"
        )
        table.add_column("pair")
        for v in sec.values:
            table.add_column(_value(v), justify="right")
        for k in range(1, len(ctrls)):
            cells_ = [_paired_cell(pairs[(sec.parameter, v, ctrls[k - 1].label)])
                      for v in sec.values]  # fmt: skip
            table.add_row(f"{ctrls[k - 1].label} → {ctrls[k].label}", *cells_)
        console.print(table)
    console.print(
        f"mean over seeds of rho(upper) − rho(lower) [95 % t interval]; "
        f"{MARK_REVERSED} reversed (interval below 0), {MARK_UNRESOLVED} unresolved (contains 0)"
    )
