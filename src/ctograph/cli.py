"""The command line: ``ctograph run | controllers | sweep | table1 | results | bound``.

Every invalid input ends in one line on standard error naming the parameter
and what is allowed, exit status 2, and no file written.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Annotated

import typer

from ctograph.constraints import ConfigError

try:  # typer >= 0.26 vendors click
    from typer._click import exceptions as _click_errors
except ImportError:  # pragma: no cover - older typer on real click
    from click import exceptions as _click_errors

app = typer.Typer(
    name="ctograph",
    help=(
        "Cooperative target observation on a planar road graph: observers with a sensor "
        "radius keep moving targets in view. Lengths are field units, speeds field units "
        "per step."
    ),
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,
)

_SCENARIO_OPTIONS = {
    # option name -> Scenario field
    "width": "width",
    "height": "height",
    "observers": "n_observers",
    "targets": "n_targets",
    "vertices": "n_vertices",
    "steps": "n_steps",
    "sensor_range": "sensor_range",
    "target_speed": "target_speed",
    "observer_speed": "observer_speed",
    "update_rate": "update_rate",
    "update": "update",
    "u_turns": "u_turns",
    "graph": "graph",
}


def _h(field: str, text: str) -> str:
    """Help text with the Scenario default appended."""
    from ctograph.config import Scenario

    return f"{text} [default: {getattr(Scenario, field)!s}]"


@app.command()
def run(
    algorithm: Annotated[
        str | None,
        typer.Option(
            "--algorithm",
            "-a",
            help="Controller name (see `ctograph controllers`). [default: hchp]",
        ),
    ] = None,
    seed: Annotated[int, typer.Option(help="Random seed, integer >= 0; fixes the run.")] = 0,
    observers: Annotated[
        int | None, typer.Option(help=_h("n_observers", "N, number of observers."))
    ] = None,
    targets: Annotated[
        int | None, typer.Option(help=_h("n_targets", "M, number of targets."))
    ] = None,
    vertices: Annotated[
        int | None,
        typer.Option(help=_h("n_vertices", "Vertices of the Delaunay road graph (>= 3).")),
    ] = None,
    steps: Annotated[
        int | None, typer.Option(help=_h("n_steps", "T, number of simulated steps."))
    ] = None,
    sensor_range: Annotated[
        float | None,
        typer.Option(
            "--sensor-range", "--sr", help=_h("sensor_range", "SR, sensor radius, field units.")
        ),
    ] = None,
    target_speed: Annotated[
        float | None,
        typer.Option(
            "--target-speed",
            "--rv",
            help=_h("target_speed", "RV, target speed, field units per step."),
        ),
    ] = None,
    observer_speed: Annotated[
        float | None,
        typer.Option(help=_h("observer_speed", "Observer maximum speed, field units per step.")),
    ] = None,
    update_rate: Annotated[
        float | None,
        typer.Option(
            "--update-rate",
            "--ur",
            help=_h(
                "update_rate",
                "UR in (0, 1]: update every round(1/UR) steps, or the per-observer "
                "probability of receiving each command with --update lossy.",
            ),
        ),
    ] = None,
    update: Annotated[
        str | None, typer.Option(help=_h("update", "Update mode: periodic or lossy."))
    ] = None,
    u_turns: Annotated[
        bool | None,
        typer.Option(
            "--u-turns/--no-u-turns",
            help=_h("u_turns", "Whether targets may turn back at a vertex."),
        ),
    ] = None,
    width: Annotated[
        float | None, typer.Option(help=_h("width", "W, field width, field units."))
    ] = None,
    height: Annotated[
        float | None, typer.Option(help=_h("height", "H, field height, field units."))
    ] = None,
    graph: Annotated[
        str | None,
        typer.Option(help=_h("graph", "'delaunay' or a GraphML file whose nodes carry x and y.")),
    ] = None,
    param: Annotated[
        list[str] | None,
        typer.Option("--param", "-p", help="Controller parameter name=value (repeatable)."),
    ] = None,
    config: Annotated[
        Path | None,
        typer.Option(
            help="Run TOML file: scenario field names, and a [controller] table (name, parameters)."
        ),
    ] = None,
    save: Annotated[
        Path | None, typer.Option(help="Write the run's trajectories to this .npz file.")
    ] = None,
    snapshot: Annotated[
        Path | None, typer.Option(help="Write a Figure-1 style PNG snapshot to this file.")
    ] = None,
    snapshot_step: Annotated[
        int | None, typer.Option(help="Step shown by --snapshot (0-based; default the last).")
    ] = None,
    backend: Annotated[
        str, typer.Option(help="compiled (one compiled loop), numba or numpy (reference).")
    ] = "compiled",
    as_json: Annotated[
        bool, typer.Option("--json", help="Print the whole result as one JSON object.")
    ] = False,
) -> None:
    """Run one simulation and print rho and ANOT."""
    from ctograph.runconfig import build_run, parse_params
    from ctograph.simulation import simulate
    from ctograph.world import World

    options = dict(locals())
    overrides = {field: options[name] for name, field in _SCENARIO_OPTIONS.items()}
    scenario, spec = build_run(config, overrides, algorithm, parse_params(param))
    if seed < 0:
        raise ConfigError(f"seed={seed}: must be an integer >= 0")
    if snapshot_step is not None and not 0 <= snapshot_step < scenario.n_steps:
        raise ConfigError(f"snapshot_step={snapshot_step}: must be in [0, {scenario.n_steps - 1}]")
    for path, suffix in ((save, ".npz"), (snapshot, ".png")):
        if path is not None and path.suffix.lower() != suffix:
            raise ConfigError(f"{path}: the file name must end in {suffix}")
    world = World.build(scenario, seed)
    for note in world.graph.notes:
        typer.echo(f"graph: {note}", err=True)
    record = save is not None or snapshot is not None
    result = simulate(scenario, spec, seed, record=record, backend=backend, world=world)
    if save is not None:
        from ctograph.export import save_npz

        save_npz(result, save)
    if snapshot is not None:
        from ctograph.viz.snapshot import save_snapshot

        save_snapshot(result, snapshot, snapshot_step)
    if as_json:
        typer.echo(json.dumps(result.to_dict()))
        return
    typer.echo(f"rho  = {result.rho:.4f}")
    typer.echo(f"ANOT = {result.anot:.3f} of M = {scenario.n_targets} targets")
    typer.echo(
        f"{spec.name}, seed {seed}, {scenario.n_steps} steps, "
        f"{result.n_plans} plans, {result.wall_seconds * 1e3:.1f} ms"
    )
    if save is not None:
        typer.echo(f"saved {save}")
    if snapshot is not None:
        typer.echo(f"snapshot {snapshot}")


@app.command()
def controllers() -> None:
    """List the controllers and their parameters (defaults and meaning)."""
    from ctograph.controllers import available, get

    for name in available():
        cls = get(name)
        typer.echo(f"{name}: {cls.summary}")
        for key, p in cls.PARAMS.items():
            typer.echo(f"    {key} = {p.default!r}  ({p.constraint.describe()}) {p.doc}")


def _register_experiments() -> None:
    from ctograph.experiments.commands import register

    register(app)


_register_experiments()


def _one_line(message: str) -> str:
    return " ".join(str(message).split())


def main(argv: list[str] | None = None) -> int:
    """Entry point: run the app, turn every input error into one line and exit status 2."""
    from ctograph.graph import GraphError

    try:
        # Outside standalone mode typer returns, not raises, the status of an exit, and
        # turns Ctrl-C into the status 130.
        status = app(args=argv, prog_name="ctograph", standalone_mode=False)
    except KeyboardInterrupt:  # raised outside the command (while importing, parsing)
        status = 130
    except (ConfigError, GraphError) as exc:
        typer.echo(f"ctograph: error: {_one_line(exc)}", err=True)
        return 2
    except _click_errors.NoArgsIsHelpError as exc:
        typer.echo(exc.ctx.get_help() if exc.ctx else _one_line(exc.format_message()))
        return 0
    except _click_errors.UsageError as exc:
        typer.echo(f"ctograph: error: {_one_line(exc.format_message())}", err=True)
        return 2
    except _click_errors.ClickException as exc:
        typer.echo(f"ctograph: error: {_one_line(exc.format_message())}", err=True)
        return exc.exit_code
    except typer.Exit as exc:
        return exc.exit_code
    except typer.Abort:
        status = 130
    if status == 130:
        typer.echo("ctograph: interrupted", err=True)
        return 130
    return status if isinstance(status, int) else 0


if __name__ == "__main__":
    sys.exit(main())
