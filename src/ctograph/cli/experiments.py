"""Command-line commands of the experiment layer: ``sweep``, ``table1``, ``results``, ``bound``.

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
_Backend = Annotated[
    str,
    typer.Option(
        "--backend",
        help="Where runs execute: local (this process and forked workers; loky off Linux), "
        "loky (fresh worker processes) or dask.",
    ),
]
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
_WithBound = Annotated[
    bool,
    typer.Option(
        "--bound", help="Also compute rho*, the ceiling no controller can exceed, of every world."
    ),
]


def register(app: typer.Typer) -> None:
    """Add the commands ``sweep``, ``table1``, ``results`` and ``bound`` to ``app``."""
    app.command("sweep")(sweep)
    app.command("table1")(table1)
    app.command("results")(results)
    app.command("bound")(bound)


def _stored_bounds(out, sweep_obj):
    """The bound rows stored in ``out`` for ``sweep_obj``, or None if there are none."""
    from ctograph.experiments.bounds import BOUNDS, read_bounds

    if not (Path(out) / BOUNDS).is_dir():
        return None
    return read_bounds(out, sweep_obj)


def _execute(
    sweep_obj, out, jobs, backend, scheduler, fresh, quiet, chunk_size, figures, with_bound=False
):
    from ctograph.experiments.bounds import compute_bounds, remove_bounds
    from ctograph.experiments.report import Results, write_report
    from ctograph.experiments.runner import resolve_jobs, run_sweep
    from ctograph.experiments.store import Store

    if with_bound:
        resolve_jobs(jobs)  # the bounds run locally, whatever the backend of the runs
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
    if fresh:
        remove_bounds(out)  # start over: the bounds too
    bound_run = compute_bounds(out, jobs=jobs, quiet=quiet) if with_bound else None
    results = Results.from_table(
        sweep_obj, Store(Path(out), sweep_obj).read(), bounds=_stored_bounds(out, sweep_obj)
    )
    write_report(results, out, figures=figures)
    if not quiet:
        _print_text(results, brief=True)
        print(done.describe(), file=sys.stderr)
        if bound_run is not None:
            print(bound_run.describe(), file=sys.stderr)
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
    with_bound: _WithBound = False,
) -> None:
    """Run a sweep file: every cell x controller x seed, resumable; then its report.

    Runs already in the store are skipped, so the same command after an
    interruption finishes the sweep. The store (Parquet, one row per run) and
    the report go to --out (default results/<name>). With --bound, rho* of
    every world is computed and stored too (as `ctograph bound DIR`).
    """
    from ctograph.experiments.sweep import load_sweep

    sweep_obj = load_sweep(spec)
    out = Path("results") / sweep_obj.name if out is None else out
    _execute(
        sweep_obj, out, jobs, backend, scheduler, fresh, quiet, chunk_size, figures, with_bound
    )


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
    with_bound: _WithBound = False,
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
    _execute(
        sweep_obj, out, jobs, backend, scheduler, fresh, quiet, chunk_size, figures, with_bound
    )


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
        _bound_row_labels,
        _by_cell,
        _mean_sd,
        _num,
        _paired_cell,
        _row_values,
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
    bounds = res.has_bounds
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
            share = _row_values(cells, sec, ctrl.label, _mean_sd, "share_") if bounds else []
            if has_paper:
                table.add_row(ctrl.label, "ours", *rows["ours"])
                table.add_row("", "paper", *rows["paper"], style="dim")
                table.add_row("", "diff", *rows["diff"], end_section=not bounds)
                if bounds:
                    table.add_row("", "share", *share, end_section=True)
            else:
                table.add_row(ctrl.label, *rows["ours"])
                if bounds:
                    table.add_row("  share", *share, style="dim")
        for label, name, what in _bound_row_labels(res):
            vals = _row_values(cells, sec, label, _mean_sd)
            first = [name, what] if has_paper else [label]
            table.add_row(*first, *vals, style="bold" if name else "")
        console.print(table)
    if len(sweep.controllers) > 1:
        console.print(
            f"{MARK_ORDER} not above the controller before it "
            f"({' → '.join(c.label for c in sweep.controllers)})"
        )
    if bounds:
        n_worlds = len(sweep.cells) * len(sweep.seeds)
        console.print(
            f"rho*: exact ceiling (teleporting observers); rho*-start: start-aware; "
            f"{res.n_bounds} of {n_worlds} worlds. share: mean over seeds of rho / rho*-start."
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


# -------------------------------------------------------------------- bound
_BOUND_OPTIONS = {
    # bound() parameter -> Scenario field
    "observers": "n_observers",
    "targets": "n_targets",
    "vertices": "n_vertices",
    "steps": "n_steps",
    "sensor_range": "sensor_range",
    "target_speed": "target_speed",
    "observer_speed": "observer_speed",
    "update_rate": "update_rate",
    "width": "width",
    "height": "height",
    "u_turns": "u_turns",
    "graph": "graph",
}


def bound(
    directory: Annotated[
        Path | None,
        typer.Argument(
            help="A sweep's store directory: bound all its worlds and rewrite its report.",
            show_default=False,
        ),
    ] = None,
    config: Annotated[
        Path | None, typer.Option(help="Scenario TOML file (without DIR).", show_default=False)
    ] = None,
    seed: Annotated[
        int | None, typer.Option(help="One seed (without DIR) [default: 0].", show_default=False)
    ] = None,
    seeds: Annotated[
        int | None,
        typer.Option(help="Seeds 0..N-1 (without DIR), instead of --seed.", show_default=False),
    ] = None,
    observers: Annotated[int | None, typer.Option(help="N, number of observers.")] = None,
    targets: Annotated[int | None, typer.Option(help="M, number of targets.")] = None,
    vertices: Annotated[int | None, typer.Option(help="Vertices of the road graph.")] = None,
    steps: Annotated[int | None, typer.Option(help="T, number of steps.")] = None,
    sensor_range: Annotated[
        float | None, typer.Option("--sensor-range", "--sr", help="SR, field units.")
    ] = None,
    target_speed: Annotated[
        float | None, typer.Option("--target-speed", "--rv", help="RV, field units per step.")
    ] = None,
    observer_speed: Annotated[
        float | None, typer.Option(help="Observer maximum speed, field units per step.")
    ] = None,
    update_rate: Annotated[
        float | None,
        typer.Option("--update-rate", "--ur", help="UR (accepted; rho* does not depend on it)."),
    ] = None,
    width: Annotated[float | None, typer.Option(help="W, field width.")] = None,
    height: Annotated[float | None, typer.Option(help="H, field height.")] = None,
    u_turns: Annotated[
        bool | None, typer.Option("--u-turns/--no-u-turns", help="Whether targets may turn back.")
    ] = None,
    graph: Annotated[str | None, typer.Option(help="'delaunay' or a GraphML file.")] = None,
    jobs: Annotated[
        int | None,
        typer.Option(
            "--jobs",
            "-j",
            help="Local worker processes; -1 = all cores [default: -1 with DIR, else 1].",
            show_default=False,
        ),
    ] = None,
    fresh: Annotated[
        bool, typer.Option("--fresh", help="With DIR: delete the stored bounds first.")
    ] = False,
    quiet: _Quiet = False,
    figures: _Figures = True,
    as_json: Annotated[bool, typer.Option("--json", help="Print the result as JSON.")] = False,
) -> None:
    """rho*: per step, the most targets N disks of radius SR can cover, averaged over the run.

    An exact ceiling no controller can exceed on the same world (same scenario
    and seed): observers able to teleport. rho*-start is the tighter,
    start-aware bound (observers leave their start at their maximum speed).

    With DIR (a sweep's store): computes and stores the bounds of every cell
    and seed of the sweep (DIR/bounds, resumable) and rewrites the report,
    which gains the rows rho* and rho*-start and each controller's share of
    rho*-start (mean over seeds of rho / rho*-start). Without DIR: one
    configuration (defaults < --config < options) on --seed or --seeds,
    printing rho* and rho*-start per seed and their mean and sd.
    """
    options = dict(locals())
    overrides = {field: options[name] for name, field in _BOUND_OPTIONS.items()}
    if directory is not None:
        given = [f"--{n.replace('_', '-')}" for n in ("config", "seed", "seeds", *_BOUND_OPTIONS)
                 if options[n] is not None]  # fmt: skip
        if given:
            raise ConfigError(
                f"{given[0]}: not with DIR (the sweep stored in DIR fixes its worlds and seeds)"
            )
        _bound_store(directory, -1 if jobs is None else jobs, fresh, quiet, figures, as_json)
        return
    if fresh:
        raise ConfigError("--fresh: only with DIR (nothing is stored without it)")
    # One world takes tens of milliseconds: worker processes pay off only for many seeds.
    _bound_scenario(config, overrides, seed, seeds, 1 if jobs is None else jobs, as_json)


def _bound_store(directory: Path, jobs: int, fresh: bool, quiet: bool, figures: bool, as_json):
    import json

    from ctograph.experiments.bounds import compute_bounds
    from ctograph.experiments.report import Results, write_report

    done = compute_bounds(directory, jobs=jobs, quiet=quiet or as_json, fresh=fresh)
    res = Results.from_store(directory)
    write_report(res, directory, figures=figures)
    if as_json:
        _, star, star_sd = res.bound_stats()
        n, start, start_sd = res.bound_stats(start=True)
        cells = [
            {
                "cell": c.label,
                "cell_key": c.key,
                "n": int(n[c.index]),
                "rho_star_mean": _finite(star[c.index]),
                "rho_star_sd": _finite(star_sd[c.index]),
                "rho_star_start_mean": _finite(start[c.index]),
                "rho_star_start_sd": _finite(start_sd[c.index]),
            }
            for c in res.sweep.cells
        ]
        out = {
            "sweep": res.sweep.name,
            "root": str(directory),
            "n_worlds": done.n_worlds,
            "n_computed": done.n_done,
            "wall_seconds": done.wall_seconds,
            "cells": cells,
        }
        sys.stdout.write(json.dumps(out) + "\n")
        return
    if not quiet:
        _print_text(res, brief=True)
        print(done.describe(), file=sys.stderr)
        print(f"report: {Path(directory) / 'report.md'}", file=sys.stderr)


def _finite(x) -> float | None:
    x = float(x)
    return x if x == x and abs(x) != float("inf") else None


def _bound_scenario(config, overrides, seed, seeds, jobs, as_json) -> None:
    import json

    import numpy as np

    from ctograph.experiments.bounds import scenario_bounds
    from ctograph.experiments.runner import resolve_jobs
    from ctograph.runconfig import build_run

    resolve_jobs(jobs)
    if seed is not None and seeds is not None:
        raise ConfigError("--seed and --seeds: give one of them")
    if seeds is not None and seeds < 1:
        raise ConfigError(f"seeds={seeds}: must be an integer >= 1")
    if seed is not None and seed < 0:
        raise ConfigError(f"seed={seed}: must be an integer >= 0")
    scenario, _ = build_run(config, overrides)
    seed_list = list(range(seeds)) if seeds is not None else [0 if seed is None else seed]
    rows = scenario_bounds(scenario, seed_list, jobs=jobs)
    star = np.array([r["rho_star"] for r in rows])
    start = np.array([r["rho_star_start"] for r in rows])

    def sd(x):
        return float(x.std(ddof=1)) if len(x) > 1 else None

    if as_json:
        out = {
            "scenario": scenario.to_dict(),
            "seeds": seed_list,
            "rho_star": star.tolist(),
            "rho_star_start": start.tolist(),
            "mean": {"rho_star": float(star.mean()), "rho_star_start": float(start.mean())},
            "sd": {"rho_star": sd(star), "rho_star_start": sd(start)},
            "wall_seconds": [r["wall_seconds"] for r in rows],
            "version": rows[0]["version"],
        }
        sys.stdout.write(json.dumps(out) + "\n")
        return
    s = scenario
    print(
        f"rho* (exact ceiling on rho): N={s.n_observers} observers, SR={s.sensor_range:g}, "
        f"M={s.n_targets} targets, RV={s.target_speed:g}, T={s.n_steps} steps, "
        f"{s.n_vertices} vertices"
    )
    print(f"{'seed':>6}  {'rho*':>7}  {'rho*-start':>10}")
    for r in rows:
        print(f"{r['seed']:>6}  {r['rho_star']:7.4f}  {r['rho_star_start']:10.4f}")
    if len(rows) > 1:
        print(f"{'mean':>6}  {star.mean():7.4f}  {start.mean():10.4f}")
        print(f"{'sd':>6}  {sd(star):7.4f}  {sd(start):10.4f}")
    print(
        "rho*: teleporting observers; rho*-start: only targets within SR + (t+1) v of an "
        f"observer's start (v = {s.observer_speed:g}); sd with ddof = 1."
    )
