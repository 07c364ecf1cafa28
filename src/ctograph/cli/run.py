"""``ctograph run`` (one simulation) and ``ctograph controllers`` (what there is to run)."""

from __future__ import annotations

import json
from pathlib import Path

import typer

from ctograph.atomic import atomic_group, check_writable
from ctograph.cli.app import app
from ctograph.cli.notice import compile_notice, run_progress
from ctograph.cli.options import (
    CONFIG_OPTION,
    SCENARIO_OPTIONS,
    Opt,
    options_command,
    scenario_overrides,
)
from ctograph.cli.outputs import (
    ANIMATION_OPTIONS,
    check_animation_options,
    check_output,
    render_progress,
)
from ctograph.constraints import ConfigError
from ctograph.units import describe

__all__ = ["controllers", "run"]

RUN_OPTIONS = (
    Opt(
        "algorithm",
        str | None,
        None,
        ("--algorithm", "-a"),
        "Controller name (see `ctograph controllers`). [default: hchp]",
    ),
    Opt("seed", int, 0, ("--seed",), "Random seed, integer >= 0; fixes the run."),
    *SCENARIO_OPTIONS,
    Opt(
        "param",
        list[str] | None,
        None,
        ("--param", "-p"),
        "Controller parameter name=value (repeatable).",
    ),
    Opt(
        "predictor",
        str | None,
        None,
        ("--predictor",),
        "hchp and greedy-predictive: how predicted targets turn: uniform, learned or oracle "
        "(docs/traffic.md); the same as -p predictor=...",
    ),
    CONFIG_OPTION,
    Opt("save", Path | None, None, ("--save",), "Write the run's trajectories to this .npz file."),
    Opt("snapshot", Path | None, None, ("--snapshot",), "Write a Figure-1 style PNG to this file."),
    Opt(
        "snapshot_step",
        int | None,
        None,
        ("--snapshot-step",),
        "Step shown by --snapshot (0-based; default the last).",
    ),
    Opt(
        "trace",
        Path | None,
        None,
        ("--trace",),
        "Write one row per (step, agent) to this .parquet or .csv file (ctograph.load_run).",
    ),
    Opt(
        "plot",
        Path | None,
        None,
        ("--plot",),
        "Write the coverage over time (count_t / M and the running rho) to this PNG.",
    ),
    Opt(
        "animate",
        Path | None,
        None,
        ("--animate",),
        "Write an animation of the run to this .mp4 (extra [video]) or .gif file.",
    ),
    *ANIMATION_OPTIONS,
    Opt(
        "backend",
        str,
        "compiled",
        ("--backend",),
        "compiled (one compiled loop), numba or numpy (the reference).",
    ),
    Opt("as_json", bool, False, ("--json",), "Print the whole result as one JSON object."),
)


@options_command(app, RUN_OPTIONS)
def run(o) -> None:
    """Run one simulation and print rho and ANOT."""
    from ctograph.runconfig import build_run, parse_params
    from ctograph.simulation import Simulation

    params = parse_params(o.param)
    if o.predictor is not None:
        params["predictor"] = o.predictor
    scenario, spec = build_run(o.config, scenario_overrides(o), o.algorithm, params)
    if o.seed < 0:
        raise ConfigError(f"seed={o.seed}: must be an integer >= 0")
    last = scenario.n_steps - 1
    if o.snapshot_step is not None and not 0 <= o.snapshot_step <= last:
        raise ConfigError(f"snapshot_step={o.snapshot_step}: must be in [0, {last}]")
    outputs = {
        option: check_writable(path, option, suffix)
        for option, path, suffix in (("--save", o.save, ".npz"), ("--snapshot", o.snapshot, ".png"))
        if path is not None
    }
    for option, path, suffixes in (("--trace", o.trace, (".parquet", ".csv")),
                                   ("--plot", o.plot, (".png",))):  # fmt: skip
        if path is not None:
            outputs[option] = check_output(path, option, suffixes)
    if o.animate is not None:
        check_animation_options(o.animate, o.every, o.fps, o.dpi)
        outputs["--animate"] = o.animate
    record = bool(set(outputs) - {"--plot"})
    sim = Simulation(scenario, spec, o.seed, backend=o.backend, record=record)
    for note in sim.world.graph.notes:
        typer.echo(f"graph: {note}", err=True)
    with compile_notice(spec.name, quiet=o.as_json):
        sim.compile()
    with run_progress(quiet=o.as_json) as progress:
        result = sim.run(progress=progress)
    _write_outputs(result, outputs, o)
    if o.as_json:
        typer.echo(json.dumps(result.to_dict()))
        return
    typer.echo(f"rho  = {result.rho:.4f}")
    typer.echo(f"ANOT = {result.anot:.3f} of M = {scenario.n_targets} targets")
    typer.echo(
        f"{spec.name}, seed {o.seed}, {scenario.n_steps} steps, "
        f"{result.n_plans} plans, {result.wall_seconds * 1e3:.1f} ms"
    )
    for line in describe(scenario):
        typer.echo(line)
    if o.save is not None:
        typer.echo(f"saved {o.save}")
    for label, path in (("snapshot", o.snapshot), ("trace", o.trace), ("plot", o.plot),
                        ("animation", o.animate)):  # fmt: skip
        if path is not None:
            typer.echo(f"{label} {path}")


def _write_outputs(result, outputs: dict, o) -> None:
    """Every output file of a run, or none of them (``atomic_group``).

    Each writer gets a temporary name, so the format comes from the real one.
    """
    if not outputs:
        return
    with atomic_group(list(outputs.values())) as temps:
        for (option, path), tmp in zip(outputs.items(), temps, strict=True):
            kind = path.suffix.lower()[1:]
            if option == "--save":
                from ctograph.export import save_npz

                save_npz(result, tmp)
            elif option == "--snapshot":
                from ctograph.viz.snapshot import save_snapshot

                save_snapshot(result, tmp, o.snapshot_step)
            elif option == "--trace":
                from ctograph.trace import write_trace

                write_trace(result, tmp, kind)
            elif option == "--plot":
                from ctograph.viz.coverage import save_coverage

                save_coverage(result, tmp)
            else:
                from ctograph.viz.animate import save_animation

                with render_progress("rendering frames", quiet=o.as_json) as progress:
                    save_animation(result, tmp, o.every, o.fps, o.dpi, progress=progress,
                                   kind=kind)  # fmt: skip


@app.command()
def controllers() -> None:
    """List the controllers and their parameters (defaults and meaning)."""
    from ctograph.controllers import available, get

    for name in available():
        cls = get(name)
        typer.echo(f"{name}: {cls.summary}")
        for key, p in cls.PARAMS.items():
            typer.echo(f"    {key} = {p.default!r}  ({p.constraint.describe()}) {p.doc}")
