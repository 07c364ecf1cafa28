"""A controller as a value: its registered name and its parameters (:class:`ControllerSpec`).

The world (:class:`ctograph.Scenario`) and the controller are separate values;
a run is fixed by ``(scenario, controller spec, seed)``.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from ctograph.constraints import ConfigError
from ctograph.controllers.base import Controller, make, resolve, validate_params

__all__ = ["DEFAULT_CONTROLLER", "ControllerSpec"]

#: The controller a run uses when none is named.
DEFAULT_CONTROLLER = "hchp"


@dataclass(frozen=True)
class ControllerSpec:
    """A registered controller and its full, validated parameters.

    Parameters
    ----------
    name : str, default ``DEFAULT_CONTROLLER``
        Registered controller name (``ctograph.controllers.available()``), an
        installed plug-in's name, or an import path ``package.module:Class``.
    params : mapping, default {}
        Parameters overriding the controller's defaults; stored with every
        default filled in, so that two specs of the same controller are equal
        exactly when they plan alike.

    Examples
    --------
    >>> ControllerSpec("kmeans", {"alpha": 0.5}).params
    {'alpha': 0.5, 'max_iter': 100}
    """

    name: str = DEFAULT_CONTROLLER
    params: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self):
        if not isinstance(self.params, Mapping):
            raise ConfigError(f"params={self.params!r}: must be a table of controller parameters")
        name, cls = resolve(self.name)
        object.__setattr__(self, "name", name)
        object.__setattr__(self, "params", validate_params(name, cls.PARAMS, dict(self.params)))

    @classmethod
    def of(cls, controller: str | ControllerSpec | Controller | None) -> ControllerSpec:
        """The spec of a name, a spec, or a controller instance (``None``: the default).

        A controller instance that is not registered is described by its own
        ``name`` (its class name if it has none) and its ``params``, unchecked.
        """
        if controller is None:
            return cls()
        if isinstance(controller, ControllerSpec):
            return controller
        if isinstance(controller, str):
            return cls(controller)
        if isinstance(controller, Controller):
            name = controller.name or type(controller).__name__
            try:
                registered = resolve(name)[1] is type(controller)
            except ConfigError:
                registered = False
            if registered:
                return cls(name, controller.params)
            spec = object.__new__(cls)
            object.__setattr__(spec, "name", name)
            object.__setattr__(spec, "params", dict(getattr(controller, "params", {}) or {}))
            return spec
        raise TypeError(
            "controller must be a name, a ControllerSpec or a Controller, "
            f"not {type(controller).__name__}"
        )

    def make(self) -> Controller:
        """A new instance of the controller with these parameters."""
        return make(self.name, **self.params)

    def to_dict(self) -> dict[str, Any]:
        """``{"name": ..., "params": {...}}``, JSON-able."""
        return {"name": self.name, "params": dict(self.params)}

    def params_json(self) -> str:
        """The parameters as canonical JSON (sorted keys)."""
        return json.dumps(dict(self.params), sort_keys=True, separators=(",", ":"))

    def __hash__(self) -> int:
        return hash((self.name, self.params_json()))

    def __eq__(self, other) -> bool:
        if not isinstance(other, ControllerSpec):
            return NotImplemented
        return self.name == other.name and dict(self.params) == dict(other.params)

    def __repr__(self) -> str:
        return f"ControllerSpec({self.name!r}, {dict(self.params)!r})"
