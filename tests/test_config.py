import pytest

from ctograph.config import Scenario
from ctograph.constraints import ConfigError
from ctograph.controllers import ControllerSpec


def test_defaults_are_specs():
    s = Scenario()
    assert (s.width, s.height, s.n_observers, s.n_targets, s.n_vertices) == (150, 150, 12, 24, 40)
    assert (s.sensor_range, s.target_speed, s.update_rate, s.n_steps) == (15, 0.5, 0.25, 1500)
    assert s.update == "periodic" and s.u_turns is True and s.graph == "delaunay"
    assert s.observer_speed == 1.0


def test_coercion_and_aliases():
    s = Scenario(n_observers="5", sensor_range="7", u_turns="false")
    assert s.n_observers == 5 and s.sensor_range == 7.0 and s.u_turns is False
    assert Scenario().replace(sr=3, rv=0.1, ur=1).sensor_range == 3
    with pytest.raises(ConfigError, match="n_observers=2.5: must be an integer"):
        Scenario(n_observers=2.5)
    with pytest.raises(ConfigError, match="u_turns"):
        Scenario(u_turns="maybe")


def test_toml_roundtrip_and_unknown_keys(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text("sensor_range = 9.0\nn_steps = 10\n")
    s = Scenario.from_toml(p)
    assert s.sensor_range == 9.0 and s.n_steps == 10
    assert Scenario.from_dict(s.to_dict()) == s
    p.write_text('sensor_range = 9.0\nalgorithm = "random"\n')
    with pytest.raises(ConfigError, match="unknown key 'algorithm'"):
        Scenario.from_toml(p)
    p.write_text("sensor_range = 9.0\nspeed = 1\n")
    with pytest.raises(ConfigError, match="unknown key 'speed'"):
        Scenario.from_toml(p)
    p.write_text("sensor_range = \n")
    with pytest.raises(ConfigError, match="not valid TOML"):
        Scenario.from_toml(p)


def test_canonical_json_is_order_independent():
    a = Scenario(sensor_range=5, target_speed=0.1)
    b = Scenario(target_speed=0.1, sensor_range=5.0)
    assert a.to_json() == b.to_json()
    assert a.to_json() != Scenario(sensor_range=5.000001, target_speed=0.1).to_json()


def test_unknown_algorithm_and_param():
    with pytest.raises(ConfigError, match="algorithm='x': unknown controller"):
        ControllerSpec("x")
    with pytest.raises(ConfigError, match="not a parameter of 'hold'"):
        ControllerSpec("hold", {"z": 1})


def test_the_scenario_is_the_world_only():
    assert "algorithm" not in Scenario.field_names() and "params" not in Scenario.field_names()
    spec = ControllerSpec(" kmeans ", {"alpha": "0.5"})
    assert spec == ControllerSpec("kmeans", {"alpha": 0.5, "max_iter": 100})
    assert hash(spec) == hash(ControllerSpec("kmeans", {"alpha": 0.5}))
    assert spec.to_dict() == {"name": "kmeans", "params": {"alpha": 0.5, "max_iter": 100}}
