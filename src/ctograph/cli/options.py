"""Command-line options as data, and commands built from them.

The options of the world (:data:`SCENARIO_OPTIONS`) are made from
``Scenario``'s own constraint table, so their names, help and allowed values
are stated once. :func:`options_command` turns a list of :class:`Opt` into a
typer command whose function receives all of them as one namespace.
"""

from __future__ import annotations

import inspect
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace
from typing import Annotated, Any

import typer

from ctograph.config import ALIASES, CONSTRAINTS, Scenario
from ctograph.constraints import Boolean, Interval

__all__ = ["Opt", "SCENARIO_OPTIONS", "options_command", "scenario_overrides"]


@dataclass(frozen=True)
class Opt:
    """One command-line option (or argument).

    Attributes
    ----------
    name : str
        The Python name the command function reads it by.
    type : type
        Its type for typer (``int | None``, ``Path``, ...).
    default : object
        Its default (``None``: not given; ``...``: required).
    decls : tuple of str
        Option names (``"--sensor-range", "--sr"``); empty for an argument.
    help : str
        Help text.
    """

    name: str
    type: Any
    default: Any
    decls: tuple[str, ...]
    help: str

    def parameter(self) -> inspect.Parameter:
        if self.decls:
            info = typer.Option(*self.decls, help=self.help, show_default=self.default is not None)
        else:
            info = typer.Argument(help=self.help, show_default=False)
        kind = inspect.Parameter.POSITIONAL_OR_KEYWORD
        return inspect.Parameter(
            self.name, kind, default=self.default, annotation=Annotated[self.type, info]
        )


#: Short option names of some world fields (the long ones are the field names).
_FLAGS = {
    "n_observers": ("--observers",),
    "n_targets": ("--targets",),
    "n_vertices": ("--vertices",),
    "n_steps": ("--steps",),
    "u_turns": ("--u-turns/--no-u-turns",),
    "target_motion": ("--motion",),
}
_PAPER = {field: f"--{alias}" for alias, field in ALIASES.items()}


def _scenario_option(field: str) -> Opt:
    default = getattr(Scenario, field)
    if field == "graph":
        kind, text = (
            str,
            (
                "'delaunay', 'helsinki', or a road file: GraphML, OpenStreetMap (.osm, .osm.pbf, "
                "...), SUMO .net.xml (model §1, docs/real-roads.md)"
            ),
        )
    else:
        constraint, note = CONSTRAINTS[field]
        if isinstance(constraint, Boolean):
            kind = bool
        elif isinstance(constraint, Interval):
            kind = constraint.kind
        else:
            kind = str
        text = f"{note[:1].upper()}{note[1:]}: {constraint.describe()}"
    decls = _FLAGS.get(field, (f"--{field.replace('_', '-')}",))
    if field in _PAPER:
        decls = (*decls, _PAPER[field])
    return Opt(field, kind | None, None, decls, f"{text}. [default: {default}]")


#: One option per Scenario field, in the Scenario's field order.
SCENARIO_OPTIONS = tuple(_scenario_option(f) for f in Scenario.field_names() if f != "graph_digest")

CONFIG_OPTION = Opt(
    "config",
    Path | None,
    None,
    ("--config",),
    "Run TOML file: scenario field names, and a [controller] table (name, parameters).",
)


def scenario_overrides(values: SimpleNamespace) -> dict[str, Any]:
    """The world fields given on the command line (``None``: not given)."""
    return {o.name: getattr(values, o.name) for o in SCENARIO_OPTIONS}


def options_command(app: typer.Typer, options, name: str | None = None, **command_kwargs):
    """Register the decorated function as command ``name`` with ``options``.

    The function takes one argument, a namespace holding every option by its
    ``Opt.name``; its docstring is the command's help.
    """

    def decorate(fn):
        params = [o.parameter() for o in options]

        def command(**values):
            return fn(SimpleNamespace(**values))

        command.__signature__ = inspect.Signature(params)
        command.__name__ = fn.__name__
        command.__qualname__ = fn.__qualname__
        command.__doc__ = fn.__doc__
        command.__module__ = fn.__module__
        app.command(name or fn.__name__.replace("_", "-"), **command_kwargs)(command)
        return fn

    return decorate
