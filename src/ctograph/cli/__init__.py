"""The command line: ``ctograph run | controllers | animate | view | sweep | table1 | results``
and ``bound``.

``app`` is the typer app (:mod:`ctograph.cli.app`); each command module adds
its commands to it on import. ``main`` runs a command and returns its status; ``console`` is the
``ctograph`` command itself.
"""

from ctograph.cli import experiments, run, view  # noqa: F401  (register their commands)
from ctograph.cli.app import app, console, main

experiments.register(app)

__all__ = ["app", "console", "main"]
