"""The controller interface and the registry of controllers by name.

A controller is the central command's planner (docs/model.md §6.1). The
simulation calls it on update steps only; it returns an (N, 2) array of
destinations, which the simulation checks (shape, finite) and clips to the field. It may keep
memory between calls in attributes that :meth:`Controller.reset` clears. It
never moves anything: the schedule decides when it runs, the observers move
themselves.

Write your own by subclassing :class:`Controller` and decorating it with
:func:`register`::

    @register
    class Centre(Controller):
        name = "centre"
        PARAMS = {"gain": Param(1.0, Interval(float, 0, 1, low_open=True), "pull")}

        def plan(self, view):
            c = view.targets.mean(axis=0)
            return view.observers + self.params["gain"] * (c - view.observers)
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from ctograph.constraints import ConfigError, check


@dataclass(frozen=True)
class Param:
    """A controller parameter: its default, its constraint, and what it means (with unit)."""

    default: Any
    constraint: Any
    doc: str


@dataclass(frozen=True, eq=False)
class StateView:
    """Read-only view of the state at an update step, handed to ``Controller.plan``.

    Attributes
    ----------
    step : int
        Current step t (0-based): the number of steps done.
    plan_index : int
        How many commands were issued before in this run (the controller's
        calls, and destinations given from outside).
    observers : ndarray of shape (N, 2)
        Observer positions, field units.
    destinations : ndarray of shape (N, 2)
        Destinations the observers hold now.
    targets : ndarray of shape (M, 2)
        Target positions, field units.
    target_prev, target_next : ndarray of shape (M,), int64
        Each target's edge, from-vertex and to-vertex (indices into ``graph.xy``).
    target_offset, target_length : ndarray of shape (M,), float64
        Distance along that edge from ``target_prev``, and the edge's length.
    counts : ndarray of shape (step,), int64
        count_t of the steps done so far.
    graph : RoadGraph
        The road graph (CSR arrays).
    scenario : Scenario
        The validated configuration of the world.
    rng : numpy.random.Generator
        The controller's own random stream (docs/model.md §7).
    controller_key : int
        uint64 key of the same stream for the counter-based generator
        (``ctograph._kernels.random.uniform_np(key, plan_index, i)``).
    traffic : Traffic, optional
        The run's traffic record (``ctograph._kernels.state.Traffic``: the trips'
        routes and destinations, the turn counts of the ``learned`` predictor;
        docs/traffic.md), to be read only; None where there is none.
    """

    step: int
    plan_index: int
    observers: np.ndarray
    destinations: np.ndarray
    targets: np.ndarray
    target_prev: np.ndarray
    target_next: np.ndarray
    target_offset: np.ndarray
    target_length: np.ndarray
    counts: np.ndarray
    graph: Any
    scenario: Any
    rng: np.random.Generator
    controller_key: int
    traffic: Any = None


class Controller:
    """Base class of controllers.

    Subclasses set ``name`` (the registry key), ``PARAMS`` (name -> Param) and
    implement :meth:`plan`. ``__init__`` validates the parameters against
    ``PARAMS`` and stores the full set, defaults filled in, in ``self.params``.
    """

    name: ClassVar[str] = ""
    summary: ClassVar[str] = ""
    PARAMS: ClassVar[dict[str, Param]] = {}

    def __init__(self, **params):
        self.params = validate_params(self.name, self.PARAMS, params)

    def reset(self, view: StateView) -> None:
        """Forget all memory; called once before the first step of a run."""

    def plan(self, view: StateView) -> np.ndarray:
        """New destinations, (N, 2) float, field units."""
        raise NotImplementedError(f"{type(self).__name__}.plan")

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self.params.items())
        return f"{type(self).__name__}({args})"


_REGISTRY: dict[str, type[Controller]] = {}


def register(cls: type[Controller]) -> type[Controller]:
    """Class decorator: make a controller available by ``cls.name``."""
    if not cls.name:
        raise ValueError(f"{cls.__name__} has no name")
    _REGISTRY[cls.name] = cls
    return cls


#: Entry point group through which installed packages offer controllers.
ENTRY_POINT_GROUP = "ctograph.controllers"
_ENTRY_POINTS_LOADED = False


def _load_entry_points() -> None:
    """Register the controllers that installed packages declare (once per process)."""
    global _ENTRY_POINTS_LOADED
    if _ENTRY_POINTS_LOADED:
        return
    _ENTRY_POINTS_LOADED = True
    import warnings
    from importlib.metadata import entry_points

    for ep in entry_points(group=ENTRY_POINT_GROUP):
        try:
            cls = ep.load()
        except Exception as exc:  # a broken plug-in must not break the others
            warnings.warn(f"controller entry point {ep.name!r} ({ep.value}) failed: {exc}",
                          RuntimeWarning, stacklevel=2)  # fmt: skip
            continue
        if isinstance(cls, type) and issubclass(cls, Controller):
            _REGISTRY.setdefault(ep.name, cls)


def available() -> tuple[str, ...]:
    """Names of the registered controllers (installed plug-ins included)."""
    _load_entry_points()
    return tuple(sorted(_REGISTRY))


def _unknown(name) -> ConfigError:
    return ConfigError(
        f"algorithm={name!r}: unknown controller (allowed: {', '.join(available())}, "
        "or an import path module:Class)"
    )


def resolve(name: str) -> tuple[str, type[Controller]]:
    """The canonical name and the class of a controller.

    ``name`` is a registered name, an installed plug-in's entry point name, or
    an import path ``package.module:Class`` of a :class:`Controller` subclass
    (which is then registered under that path, so that worker processes find
    it the same way).
    """
    if not isinstance(name, str) or not name.strip():
        raise _unknown(name)
    name = name.strip()
    if name in _REGISTRY:
        return name, _REGISTRY[name]
    _load_entry_points()
    if name in _REGISTRY:
        return name, _REGISTRY[name]
    if ":" not in name:
        raise _unknown(name)
    module_name, _, attr = name.partition(":")
    import importlib

    try:
        module = importlib.import_module(module_name)
    except Exception as exc:
        raise ConfigError(
            f"algorithm={name!r}: cannot import {module_name!r} ({type(exc).__name__}: {exc})"
        ) from None
    cls = getattr(module, attr, None)
    if not (isinstance(cls, type) and issubclass(cls, Controller)):
        what = "nothing" if cls is None else type(cls).__name__
        raise ConfigError(
            f"algorithm={name!r}: {attr!r} in {module_name!r} is {what}, "
            "not a ctograph.controllers.Controller subclass"
        )
    _REGISTRY[name] = cls
    return name, cls


def get(name: str) -> type[Controller]:
    """The controller class of ``name`` (see :func:`resolve`); ConfigError if unknown."""
    return resolve(name)[1]


def make(name: str, **params) -> Controller:
    """Instantiate the controller ``name`` with ``params``."""
    return get(name)(**params)


def validate_params(name: str, spec: dict[str, Param], params: dict[str, Any]) -> dict[str, Any]:
    """Full, validated parameter dict of controller ``name`` (defaults filled in)."""
    unknown = sorted(set(params) - set(spec))
    if unknown:
        allowed = ", ".join(spec) if spec else "none"
        raise ConfigError(f"param {unknown[0]!r}: not a parameter of {name!r} (allowed: {allowed})")
    out = {}
    for key, p in spec.items():
        value = params.get(key, p.default)
        out[key] = check(f"param {key}", value, p.constraint, f"{name}: {p.doc}")
    return out
