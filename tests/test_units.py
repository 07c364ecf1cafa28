"""Scenarios in metres and seconds: the conversion to the model's units, once."""

import math

import pytest

from ctograph import Scenario
from ctograph.constraints import ConfigError
from ctograph.units import describe, footprint_radius, to_model


def test_physical_fields_set_the_model_fields():
    s = Scenario(seconds_per_step=0.5, observer_speed_mps=15.0, target_speed_mps=11.0,
                 duration_s=600.0, update_period_s=4.0, altitude=100.0, fov_deg=60.0)  # fmt: skip
    assert s.observer_speed == 7.5 and s.target_speed == 5.5
    assert s.n_steps == 1200 and s.update_rate == 0.125 and s.period == 8
    assert s.sensor_range == pytest.approx(100.0 / math.sqrt(3.0), rel=1e-15)
    assert s.sensor_range == footprint_radius(100.0, 60.0)


def test_the_model_units_are_untouched_by_default():
    s = Scenario()
    assert (s.observer_speed, s.target_speed, s.sensor_range, s.n_steps) == (1.0, 0.5, 15.0, 1500)
    assert describe(s) == []
    assert "seconds_per_step" not in s.to_dict() and "graph_digest" not in s.to_dict()


@pytest.mark.parametrize(
    ("fields", "words"),
    [
        ({"target_speed_mps": 10.0}, "needs seconds_per_step > 0"),
        ({"altitude": 100.0}, "give both altitude"),
        ({"fov_deg": 60.0}, "give both altitude"),
        ({"fov_deg": 180.0, "altitude": 1.0}, "fov_deg"),
        ({"seconds_per_step": -1.0}, "seconds_per_step"),
        ({"seconds_per_step": 1.0, "target_speed_mps": 3.0, "target_speed": 2.0}, "give one"),
        ({"altitude": 100.0, "fov_deg": 60.0, "sensor_range": 20.0}, "also set by altitude"),
        ({"seconds_per_step": 1.0, "update_period_s": 4.0, "update_rate": 0.5}, "give one"),
    ],
)
def test_bad_or_conflicting_units_are_one_line(fields, words):
    with pytest.raises(ConfigError, match=words) as info:
        Scenario(**fields)
    assert "\n" not in str(info.value)


def test_replace_keeps_one_source_for_each_quantity():
    s = Scenario(seconds_per_step=1.0, target_speed_mps=10.0, altitude=50.0, fov_deg=90.0)
    assert s.target_speed == 10.0 and s.sensor_range == pytest.approx(50.0)
    # a model field given directly unsets the physical one that set it
    t = s.replace(target_speed=2.0, sr=7.0)
    assert (t.target_speed, t.target_speed_mps) == (2.0, 0.0)
    assert (t.sensor_range, t.altitude, t.fov_deg) == (7.0, 0.0, 0.0)
    # a physical field given again sets its model field again
    assert s.replace(target_speed_mps=4.0).target_speed == 4.0
    assert s.replace(altitude=100.0).sensor_range == pytest.approx(100.0)
    # a new step length converts again
    u = s.replace(seconds_per_step=0.25)
    assert u.target_speed == 2.5 and u.sensor_range == pytest.approx(50.0)


def test_a_stored_physical_scenario_reads_back_the_same():
    s = Scenario(seconds_per_step=1.0, observer_speed_mps=15.0, altitude=100.0, fov_deg=60.0)
    assert Scenario.from_dict(s.to_dict()) == s


def test_describe_speaks_the_users_units():
    s = Scenario(seconds_per_step=0.5, observer_speed_mps=15.0, target_speed_mps=11.0,
                 duration_s=900.0, update_period_s=4.0, altitude=100.0, fov_deg=60.0)  # fmt: skip
    text = "\n".join(describe(s))
    assert "1800 steps of 0.5 s = 900 s" in text
    assert "15 m/s" in text and "11 m/s" in text and "every 4 s" in text
    assert "57.74 m (from 100 m altitude, 60 deg field of view)" in text


def test_to_model_rules():
    base = dict.fromkeys(
        ("seconds_per_step", "observer_speed_mps", "target_speed_mps", "duration_s",
         "update_period_s", "altitude", "fov_deg"), 0.0)  # fmt: skip
    assert to_model(base) == {}
    assert to_model({**base, "seconds_per_step": 2.0, "duration_s": 3.0}) == {"n_steps": 2}
    assert to_model({**base, "seconds_per_step": 2.0, "duration_s": 0.5}) == {"n_steps": 1}
    assert to_model({**base, "seconds_per_step": 2.0, "update_period_s": 1.0}) == {
        "update_rate": 1.0
    }


def test_cli_prints_the_users_units(capsys):
    from ctograph.cli import main

    code = main(["run", "--steps", "8", "-a", "kmeans", "--seconds-per-step", "2",
                 "--target-speed-mps", "0.25", "--altitude", "20", "--fov-deg", "90"])  # fmt: skip
    out = capsys.readouterr().out
    assert code == 0
    assert "time: 8 steps of 2 s = 16 s" in out and "targets: 0.25 m/s" in out
    assert "sensor radius 20 m" in out
