"""``ctograph animate`` (a saved run as MP4 or GIF) and ``ctograph view`` (a replay in the browser).

Both read a saved run: an ``.npz`` (``run --save``) or a trace (``run
--trace``, ``.parquet`` or ``.csv``), through :func:`ctograph.trace.load_run`.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import typer

from ctograph.cli.app import app
from ctograph.cli.options import Opt, options_command
from ctograph.cli.outputs import (
    ANIMATION_OPTIONS,
    check_animation_options,
    check_output,
    render_progress,
)
from ctograph.constraints import ConfigError

__all__ = ["animate", "view"]

RUN_ARGUMENT = Opt("run_file", Path, ..., (), "A saved run: .npz (run --save) or a trace "
                   "(.parquet or .csv, run --trace).")  # fmt: skip
ANIMATE_OPTIONS = (
    RUN_ARGUMENT,
    Opt("output", Path, ..., ("--output", "-o"), "The animation: a .mp4 (extra [video]) or .gif."),
    *ANIMATION_OPTIONS,
    Opt("quiet", bool, False, ("--quiet", "-q"), "No progress bar."),
)
VIEW_OPTIONS = (
    RUN_ARGUMENT,
    Opt("output", Path | None, None, ("--output", "-o"),
        "Write the page to this .html file (default: a temporary file, opened in the browser)."),
    Opt("open_browser", bool | None, None, ("--open/--no-open",),
        "Open the page in the default browser [default: only without -o]."),
)  # fmt: skip


def _load(path: Path):
    from ctograph.trace import RUN_SUFFIXES, load_run

    if path.suffix.lower() not in RUN_SUFFIXES:
        raise ConfigError(f"{path}: a saved run ends in {', '.join(RUN_SUFFIXES)}")
    result = load_run(path)
    if not result.recorded:  # pragma: no cover - every saved run has its trajectories
        raise ConfigError(f"{path}: the run has no trajectories")
    return result


@options_command(app, ANIMATE_OPTIONS)
def animate(o) -> None:
    """Write the animation of a saved run: the map and the coverage over time, every K-th step."""
    from ctograph.viz.animate import frame_rows, save_animation

    check_animation_options(o.output, o.every, o.fps, o.dpi)
    result = _load(o.run_file)
    with render_progress("rendering frames", quiet=o.quiet) as progress:
        save_animation(result, o.output, o.every, o.fps, o.dpi, progress=progress)
    frames = len(frame_rows(result.counts.size, o.every))
    typer.echo(f"animation {o.output}: {frames} frames at {o.fps:g} fps")


@options_command(app, VIEW_OPTIONS)
def view(o) -> None:
    """Write a saved run as one self-contained HTML page that replays it (and open it)."""
    import webbrowser

    from ctograph.viz.html import save_html

    if o.output is not None:
        check_output(o.output, "--output", (".html", ".htm"))
    result = _load(o.run_file)
    path = o.output
    if path is None:
        folder = Path(tempfile.mkdtemp(prefix="ctograph-view-"))
        path = folder / f"{o.run_file.stem}.html"
    save_html(result, path)
    typer.echo(f"viewer {path}")
    if o.open_browser or (o.open_browser is None and o.output is None):
        if not webbrowser.open(path.resolve().as_uri()):
            typer.echo("no browser could be opened: open the file above", err=True)
