"""Command-line commands of the experiment layer: ``sweep``, ``table1``, ``results``, ``bound``.

:func:`register` adds them to the main ``ctograph`` typer app. Their options
are data (:class:`~ctograph.cli.options.Opt`): those the three commands that
compute share are stated once, in :data:`SHARED`. Bad input raises
:class:`~ctograph.constraints.ConfigError` (one line; the main CLI prints it
and exits with status 2) before anything is written. The store's warnings
(a torn or copied part set aside) and notes (fewer workers than --jobs) are
one line each, ``ctograph: warning: ...``; a worker process that dies ends
the command with one line and status 1, the runs stored before kept.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import sys
import warnings
from pathlib import Path

import typer

try:  # typer >= 0.26 vendors click
    from typer._click.exceptions import ClickException
except ImportError:  # pragma: no cover - older typer on real click
    from click.exceptions import ClickException

from ctograph.cli.notice import compile_notice
from ctograph.cli.options import (
    CONFIG_OPTION,
    SCENARIO_OPTIONS,
    Opt,
    options_command,
    scenario_overrides,
)
from ctograph.constraints import ConfigError

__all__ = ["SHARED", "register"]

QUICK_SEEDS = 5
QUICK_STEPS = 500

#: Options shared by ``sweep``, ``table1`` and ``bound``, by name.
SHARED = {
    o.name: o
    for o in (
        Opt("out", str | None, None, ("--out", "-o"), "Store and report directory."),
        Opt("jobs", int, -1, ("--jobs", "-j"),
            "Local worker processes; -1 = all cores, 1 = no pool."),
        Opt("backend", str, "local", ("--backend",),
            "Where runs execute: local (worker processes forked from this one; loky off "
            "Linux), loky (fresh worker processes) or dask."),
        Opt("scheduler", str | None, None, ("--scheduler",),
            "Dask scheduler address (tcp://host:8786), with --backend dask."),
        Opt("fresh", bool, False, ("--fresh",), "Delete the stored runs and start over."),
        Opt("quiet", bool, False, ("--quiet", "-q"), "No progress bar, no summary."),
        Opt("chunk_size", int | None, None, ("--chunk-size",),
            "Runs per task and per stored part (default: auto)."),
        Opt("figures", bool, True, ("--figures/--no-figures",), "Write the PNG figures."),
        Opt("with_bound", bool, False, ("--bound",),
            "Also compute rho*, the ceiling no controller can exceed, of every world (model §9)."),
        Opt("reuse", list[Path] | None, None, ("--reuse",),
            "Copy the runs of identical run keys from these stores (or folders of stores, "
            "such as results) instead of running them (repeatable)."),
        Opt("oversubscribe", bool, False, ("--oversubscribe",),
            "Allow more local workers than cores (by default --jobs is capped at the cores)."),
    )
}  # fmt: skip


def _shared(*names: str) -> tuple[Opt, ...]:
    return tuple(SHARED[n] for n in names)


#: The options of a command that runs a sweep (``sweep``, ``table1``).
RUN_OPTIONS = _shared(
    "out", "jobs", "backend", "scheduler", "fresh", "quiet", "chunk_size", "figures",
    "with_bound", "reuse", "oversubscribe",
)  # fmt: skip
SWEEP_OPTIONS = (
    Opt("spec", Path, ..., (), "Sweep file (TOML), or a shipped sweep: table1, table1-plus."),
    *RUN_OPTIONS,
)
TABLE1_OPTIONS = (
    Opt("seeds", int | None, None, ("--seeds",), "Seeds per cell (0..N-1) [default: 20]."),
    Opt("quick", bool, False, ("--quick",),
        f"A first look: {QUICK_SEEDS} seeds and {QUICK_STEPS} steps per run."),
    *RUN_OPTIONS,
    Opt("show_spec", bool, False, ("--show-spec",), "Print the sweep file and exit."),
)  # fmt: skip
RESULTS_OPTIONS = (
    Opt("directory", Path, ..., (), "A sweep's store directory."),
    Opt("fmt", str, "text", ("--format", "-f"), "text, markdown, latex or csv."),
    Opt("over_time", bool, False, ("--over-time",),
        "Also draw the observed fraction over time, a band over seeds per controller, one "
        "figure per cell in DIR/figures/over-time/ (needs keep_counts = true in the sweep)."),
)  # fmt: skip
#: ``bound`` without DIR takes a world: these options, which DIR excludes.
WORLD_OPTIONS = (
    dataclasses.replace(CONFIG_OPTION, help="Scenario TOML file (without DIR)."),
    Opt("seed", int | None, None, ("--seed",), "One seed (without DIR) [default: 0]."),
    Opt("seeds", int | None, None, ("--seeds",), "Seeds 0..N-1 (without DIR), instead of --seed."),
    *SCENARIO_OPTIONS,
)
BOUND_OPTIONS = (
    Opt("directory", Path | None, None, (),
        "A sweep's store directory: bound all its worlds and rewrite its report."),
    *WORLD_OPTIONS,
    dataclasses.replace(SHARED["jobs"], type=int | None, default=None,
                        help="Local worker processes; -1 = all cores [default: -1 with DIR, "
                        "else 1]."),
    dataclasses.replace(SHARED["fresh"], help="With DIR: delete the stored bounds first."),
    *_shared("quiet", "figures"),
    Opt("as_json", bool, False, ("--json",), "Print the result as JSON."),
)  # fmt: skip


def register(app: typer.Typer) -> None:
    """Add the commands ``sweep``, ``table1``, ``results`` and ``bound`` to ``app``."""
    options_command(app, SWEEP_OPTIONS)(_guarded(sweep))
    options_command(app, TABLE1_OPTIONS)(_guarded(table1))
    options_command(app, RESULTS_OPTIONS)(_guarded(results))
    options_command(app, BOUND_OPTIONS)(_guarded(bound))


class WorkerDied(ClickException):
    """A worker process died: one line, status 1 (the runs stored before are kept)."""

    exit_code = 1


def _guarded(command):
    """``command`` with the store's warnings as one line each and a dead worker as one line."""

    @functools.wraps(command)
    def run(o):
        from ctograph.experiments.execute import ExecutionNote, WorkerError
        from ctograph.experiments.parts import StoreWarning

        def show(message, category, *args, **kwargs):
            if issubclass(category, StoreWarning | ExecutionNote):
                kind = "note" if issubclass(category, ExecutionNote) else "warning"
                print(f"ctograph: {kind}: {' '.join(str(message).split())}", file=sys.stderr)
            else:
                default(message, category, *args, **kwargs)

        with warnings.catch_warnings():
            default = warnings.showwarning
            warnings.showwarning = show
            warnings.simplefilter("always", StoreWarning)
            warnings.simplefilter("once", ExecutionNote)
            try:
                return command(o)
            except WorkerError as exc:
                raise WorkerDied(str(exc)) from None

    return run


def _compiling(label: str, quiet: bool):
    """The context the kernels are loaded in: a notice while numba compiles them."""
    return lambda: compile_notice(label, quiet=quiet)


def _run_and_report(sweep_obj, o) -> None:
    """Run the missing runs of ``sweep_obj`` into ``o.out`` (and its bounds); write the report."""
    from ctograph.experiments.bounds import compute_bounds
    from ctograph.experiments.execute import resolve_jobs
    from ctograph.experiments.report import write_report
    from ctograph.experiments.results import Results
    from ctograph.experiments.runner import run_sweep
    from ctograph.experiments.terminal import print_report

    if o.with_bound:
        resolve_jobs(o.jobs)  # the bounds run locally, whatever the backend of the runs
    names = ", ".join(dict.fromkeys(c.algorithm for c in sweep_obj.controllers))
    with warnings.catch_warnings():
        if o.quiet:
            from ctograph.experiments.execute import ExecutionNote

            warnings.simplefilter("ignore", ExecutionNote)
        done = run_sweep(
            sweep_obj, o.out, jobs=o.jobs, backend=o.backend, scheduler=o.scheduler,
            fresh=o.fresh, quiet=o.quiet, chunk_size=o.chunk_size,
            compiling=_compiling(names, o.quiet), reuse=o.reuse or (),
            oversubscribe=o.oversubscribe,
        )  # fmt: skip
    bound_run = None
    if o.with_bound:
        bound_run = compute_bounds(o.out, jobs=o.jobs, quiet=o.quiet,
                                   compiling=_compiling("rho*", o.quiet),
                                   oversubscribe=o.oversubscribe)  # fmt: skip
    res = Results.from_store(o.out, sweep_obj)
    write_report(res, o.out, figures=o.figures)
    if not o.quiet:
        print_report(res, brief=True)
        print(done.describe(), file=sys.stderr)
        if bound_run is not None:
            print(bound_run.describe(), file=sys.stderr)
        print(f"report: {Path(o.out) / 'report.md'} (.tex, .csv, paired.csv"
              f"{', figures/' if o.figures else ''})", file=sys.stderr)  # fmt: skip


def sweep(o) -> None:
    """Run a sweep file: every cell x controller x seed, resumable; then its report.

    SPEC is a sweep file, or the name of a sweep shipped in the package
    (table1, table1-plus). Runs already in the store are skipped, so the same
    command after an interruption finishes the sweep; with --reuse, runs that
    other stores hold under the same run key are copied instead of run. The
    store (Parquet, one row per run) and the report go to --out (default
    results/<name>). With --bound, rho* of every world is computed and stored
    too (as `ctograph bound DIR`).
    """
    from ctograph.experiments.sweep import load_sweep

    sweep_obj = load_sweep(o.spec)
    o.out = _out(o.out, Path("results") / sweep_obj.name)
    _run_and_report(sweep_obj, o)


def _out(given: str | None, default: Path) -> Path:
    """The store directory: --out, or ``default``; an empty --out is refused."""
    if given is None:
        return default
    if not given.strip():
        raise ConfigError(f"out={given!r}: must name a directory")
    return Path(given)


def table1(o) -> None:
    """The paper's Table 1 (model §8): 13 cells x 4 controllers x 20 seeds = 1,040 runs.

    Writes the store and the report (Markdown, LaTeX, CSV, figures) to --out
    (default results/table1, or results/table1-quick with --quick).
    """
    from ctograph.experiments.shipped import shipped_text
    from ctograph.experiments.sweep import table1_sweep

    if o.seeds is not None and o.seeds < 1:
        raise ConfigError(f"seeds={o.seeds!r}: must be an integer >= 1")
    sweep_obj = table1_sweep()
    changes = {}
    if o.quick:
        changes = {"seeds": tuple(range(QUICK_SEEDS)), "n_steps": QUICK_STEPS}
    if o.seeds is not None:
        start = sweep_obj.seeds[0]
        changes["seeds"] = tuple(range(start, start + o.seeds))
    if changes:
        sweep_obj = sweep_obj.with_changes(**changes)
    if o.show_spec:
        sys.stdout.write(shipped_text("table1.toml") if not changes else sweep_obj.to_toml())
        return
    o.out = _out(o.out, Path("results") / ("table1-quick" if o.quick else "table1"))
    _run_and_report(sweep_obj, o)


def results(o) -> None:
    """Print the summary table of a stored sweep (complete or not).

    The rows themselves read directly: pandas.read_parquet("DIR/runs"), or in
    DuckDB SELECT * FROM 'DIR/runs/*.parquet'.
    """
    from ctograph.experiments.report import FORMATS, show
    from ctograph.experiments.results import Results

    if o.fmt not in FORMATS:
        raise ConfigError(f"format={o.fmt!r}: must be one of {', '.join(FORMATS)}")
    results_of = Results.from_store(o.directory)
    if o.over_time:
        from ctograph.experiments.counts import write_over_time

        written, without = write_over_time(o.directory)
    show(results_of, o.fmt)
    if o.over_time:
        note = f" ({without} stored runs without counts left out)" if without else ""
        figures = f"{len(written)} figure{'' if len(written) == 1 else 's'}"
        print(f"over time: {figures} in {written[0].parent}{note}", file=sys.stderr)


# -------------------------------------------------------------------- bound
def bound(o) -> None:
    """rho*: per step, the most targets N disks of radius SR can cover, averaged over the run.

    An exact ceiling no controller can exceed on the same world (same scenario
    and seed): observers able to teleport (model §9). rho*-start is the
    tighter, start-aware bound (observers leave their start at their maximum
    speed).

    With DIR (a sweep's store): computes and stores the bounds of every cell
    and seed of the sweep (DIR/bounds, resumable) and rewrites the report,
    which gains the rows rho* and rho*-start and each controller's share of
    rho*-start (mean over seeds of rho / rho*-start). Without DIR: one
    configuration (defaults < --config < options) on --seed or --seeds,
    printing rho* and rho*-start per seed and their mean and sd.
    """
    if o.directory is not None:
        given = [opt.decls[0].split("/")[0] for opt in WORLD_OPTIONS
                 if getattr(o, opt.name) is not None]  # fmt: skip
        if given:
            raise ConfigError(
                f"{given[0]}: not with DIR (the sweep stored in DIR fixes its worlds and seeds)"
            )
        _bound_store(o, -1 if o.jobs is None else o.jobs)
        return
    if o.fresh:
        raise ConfigError("--fresh: only with DIR (nothing is stored without it)")
    # One world takes tens of milliseconds: worker processes pay off only for many seeds.
    _bound_scenario(o, 1 if o.jobs is None else o.jobs)


def _bound_store(o, jobs: int) -> None:
    from ctograph.experiments.bounds import compute_bounds
    from ctograph.experiments.report import write_report
    from ctograph.experiments.results import Results
    from ctograph.experiments.terminal import print_report

    quiet = o.quiet or o.as_json
    done = compute_bounds(o.directory, jobs=jobs, quiet=quiet, fresh=o.fresh,
                          compiling=_compiling("rho*", quiet))  # fmt: skip
    res = Results.from_store(o.directory)
    write_report(res, o.directory, figures=o.figures)
    if o.as_json:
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
            "root": str(o.directory),
            "n_worlds": done.n_worlds,
            "n_computed": done.n_done,
            "wall_seconds": done.wall_seconds,
            "cells": cells,
        }
        sys.stdout.write(json.dumps(out) + "\n")
        return
    if not o.quiet:
        print_report(res, brief=True)
        print(done.describe(), file=sys.stderr)
        print(f"report: {Path(o.directory) / 'report.md'}", file=sys.stderr)


def _finite(x) -> float | None:
    x = float(x)
    return x if x == x and abs(x) != float("inf") else None


def _bound_scenario(o, jobs: int) -> None:
    import numpy as np

    from ctograph.experiments.bounds import scenario_bounds
    from ctograph.experiments.execute import resolve_jobs
    from ctograph.runconfig import build_run

    resolve_jobs(jobs)
    if o.seed is not None and o.seeds is not None:
        raise ConfigError("--seed and --seeds: give one of them")
    if o.seeds is not None and o.seeds < 1:
        raise ConfigError(f"seeds={o.seeds}: must be an integer >= 1")
    if o.seed is not None and o.seed < 0:
        raise ConfigError(f"seed={o.seed}: must be an integer >= 0")
    scenario, _ = build_run(o.config, scenario_overrides(o))
    seed_list = list(range(o.seeds)) if o.seeds is not None else [0 if o.seed is None else o.seed]
    rows = scenario_bounds(scenario, seed_list, jobs=jobs)
    star = np.array([r["rho_star"] for r in rows])
    start = np.array([r["rho_star_start"] for r in rows])

    def sd(x):
        return float(x.std(ddof=1)) if len(x) > 1 else None

    if o.as_json:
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
