"""Controllers from outside the package: by import path, and by entry point."""

import sys
import textwrap

import pytest

import ctograph
from ctograph.constraints import ConfigError
from ctograph.controllers import ControllerSpec, available, base

PLUGIN = textwrap.dedent(
    """
    import numpy as np
    from ctograph.controllers import Controller, Param
    from ctograph.constraints import Interval

    class Centre(Controller):
        name = "centre"
        PARAMS = {"pull": Param(1.0, Interval(float, 0.0, 1.0), "fraction of the way")}

        def plan(self, view):
            c = view.targets.mean(axis=0)
            return view.observers + self.params["pull"] * (c - view.observers)

    not_a_controller = 3
    """
)


@pytest.fixture
def plugin_module(tmp_path, monkeypatch):
    name = f"plug_{tmp_path.name.replace('-', '_')}"
    (tmp_path / f"{name}.py").write_text(PLUGIN)
    monkeypatch.syspath_prepend(str(tmp_path))
    yield name
    sys.modules.pop(name, None)
    base._REGISTRY.pop(f"{name}:Centre", None)


def test_a_controller_named_by_import_path(plugin_module):
    spec = ControllerSpec(f"{plugin_module}:Centre", {"pull": 0.5})
    assert spec.name == f"{plugin_module}:Centre" and spec.params == {"pull": 0.5}
    r = ctograph.simulate(ctograph.Scenario(n_steps=30), spec, seed=1)
    assert r.algorithm == f"{plugin_module}:Centre" and 0.0 <= r.rho <= 1.0


@pytest.mark.parametrize(
    ("path", "message"),
    [
        ("no_such_module_xyz:Thing", "cannot import 'no_such_module_xyz'"),
        ("{mod}:Missing", "'Missing' in '{mod}' is nothing"),
        ("{mod}:not_a_controller", "is int, not a ctograph.controllers.Controller subclass"),
        ("nope", "unknown controller"),
    ],
)
def test_bad_import_paths_are_one_clear_line(plugin_module, path, message):
    path = path.format(mod=plugin_module)
    with pytest.raises(ConfigError, match=message.format(mod=plugin_module).replace("(", r"\(")):
        ControllerSpec(path)


def test_installed_plugins_show_through_their_entry_point(plugin_module, tmp_path, monkeypatch):
    dist = tmp_path / "centre_plugin-1.0.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: centre-plugin\nVersion: 1.0\n")
    (dist / "entry_points.txt").write_text(
        f"[ctograph.controllers]\ncentre-plugin = {plugin_module}:Centre\n"
    )
    monkeypatch.setattr(base, "_ENTRY_POINTS_LOADED", False)
    try:
        assert "centre-plugin" in available()
        assert ControllerSpec("centre-plugin").params == {"pull": 1.0}
    finally:
        base._REGISTRY.pop("centre-plugin", None)
