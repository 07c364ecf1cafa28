"""The environments' options, stated once as data and checked in one place (docs/rl.md).

Every environment of :mod:`ctograph.envs` takes a :class:`~ctograph.Scenario`
(the world, model §1-§5) and some of the options below; :func:`env_options`
checks them all and gives one-line errors that name the option and what is
allowed, as :class:`~ctograph.Scenario` does for the world.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, fields

from ctograph.config import MAX_OBSERVERS, MAX_TARGETS, Scenario
from ctograph.constraints import ConfigError, Interval, Options, check

__all__ = [
    "ACTIONS",
    "EnvOptions",
    "OPTION_CONSTRAINTS",
    "VIEW_OPTIONS",
    "env_options",
    "scenario_of",
    "view_options",
]

#: How an action becomes the observers' destinations: ``unit`` [-1, 1]^2 scaled to the
#: field; ``field`` destinations in field units; ``offset`` [-1, 1]^2 times the distance
#: an observer flies in one env step, from where it is.
ACTIONS = ("unit", "field", "offset")
#: Most worlds of one vector environment: B x (N + M) states and B x T counts in memory.
MAX_ENVS = 1_000_000
#: The options that say what an observer agent sees.
VIEW_OPTIONS = ("view", "comm_radius", "seen_targets", "seen_observers")

OPTION_CONSTRAINTS = {
    "actions": (Options(ACTIONS), "how an action becomes destinations, docs/rl.md"),
    "observation": (
        Options(("dict", "flat", "agents")),
        "a Dict of arrays, one flat Box, or the N observer agents' observations",
    ),
    "local": (
        Interval(int, 0, MAX_TARGETS, why="at most the targets there can be"),
        "nearest targets per observer in the central observation, 0 for none",
    ),
    "view": (Options(("all", "radius")), "what an observer agent sees"),
    "comm_radius": (
        Interval(float, 0.0, 1e9, low_open=True, why="at most 1e9, as field sizes"),
        "field units: how far an observer agent sees with view='radius'",
    ),
    "seen_targets": (
        Interval(int, 0, MAX_TARGETS, why="at most the targets there can be"),
        "nearest targets an observer agent sees with view='radius'",
    ),
    "seen_observers": (
        Interval(int, 0, MAX_OBSERVERS, why="at most the observers there can be"),
        "nearest other observers an observer agent sees with view='radius'",
    ),
    "reward": (Options(("shared", "newly_covered")), "an observer agent's reward"),
    "num_envs": (
        Interval(int, 1, MAX_ENVS, why="B worlds are held in memory at once"),
        "B, worlds of the vector environment",
    ),  # fmt: skip
    "autoreset_mode": (Options(("NextStep", "SameStep")), "Gymnasium's autoreset modes"),
    "render_mode": (Options(("rgb_array",)), "None, or the picture as an array"),
}


@dataclass(frozen=True)
class EnvOptions:
    """The checked options of an environment (see :data:`OPTION_CONSTRAINTS`)."""

    scenario: Scenario
    actions: str = "unit"
    observation: str = "dict"
    local: int = 0
    view: str = "all"
    comm_radius: float = 30.0
    seen_targets: int = 8
    seen_observers: int = 4
    reward: str = "shared"
    num_envs: int = 1
    autoreset_mode: str = "NextStep"
    render_mode: str | None = None

    @property
    def steps_per_command(self) -> int:
        """Steps an env step runs: P for periodic updates, 1 for lossy ones (model §4)."""
        s = self.scenario
        return 1 if s.update == "lossy" else s.period

    @property
    def reach(self) -> float:
        """Field units an observer flies in one env step at most (``offset`` actions)."""
        return self.scenario.observer_speed * self.steps_per_command


def scenario_of(scenario) -> Scenario:
    """A Scenario from a Scenario, a mapping of its fields, or None (the defaults)."""
    if scenario is None:
        return Scenario()
    if isinstance(scenario, Scenario):
        return scenario
    if isinstance(scenario, Mapping):
        return Scenario.from_dict(dict(scenario))
    raise ConfigError(
        f"scenario={scenario!r}: must be a ctograph.Scenario, a table of its fields, or None"
    )


def env_options(scenario=None, **options) -> EnvOptions:
    """Check ``options`` (names of :class:`EnvOptions`) and return them with the scenario."""
    allowed = [f.name for f in fields(EnvOptions) if f.name != "scenario"]
    out = {}
    for name, value in options.items():
        if name not in OPTION_CONSTRAINTS:
            raise ConfigError(f"{name}: not an option (allowed: {', '.join(allowed)})")
        if name == "render_mode" and value is None:
            out[name] = None
            continue
        constraint, note = OPTION_CONSTRAINTS[name]
        out[name] = check(name, value, constraint, note)
    return EnvOptions(scenario_of(scenario), **out)


def view_options(view: Mapping) -> dict:
    """``view`` if it holds only :data:`VIEW_OPTIONS` (checked later by :func:`env_options`)."""
    for name in view:
        if name not in VIEW_OPTIONS:
            raise ConfigError(
                f"{name}: not an option of this environment (allowed besides its named "
                f"ones: {', '.join(VIEW_OPTIONS)})"
            )
    return dict(view)
