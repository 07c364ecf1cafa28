"""Sweep files: parsing, validation (one line, nothing run), expansion, run keys."""

import os
import subprocess
import sys
import textwrap
import tomllib
from pathlib import Path

import pytest

from ctograph.config import Scenario
from ctograph.constraints import ConfigError
from ctograph.controllers import ControllerSpec
from ctograph.experiments.sweep import cell_key, load_sweep, parse_sweep, run_key, table1_sweep

SRC = Path(__file__).resolve().parents[1] / "src"

SWEEP = """
name = "small"
seeds = { start = 0, count = 3 }

[base]
n_steps = 50
sensor_range = 15

[vary]
sr = [5, 15, 25]
rv = [0.5, 0.9]

[[controllers]]
name = "hold"

[[controllers]]
name = "random"
label = "rnd"
"""


def write(tmp_path, text, name="s.toml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def data(**changes):
    d = tomllib.loads(SWEEP)
    for k, v in changes.items():
        if v is None:
            d.pop(k, None)
        else:
            d[k] = v
    return d


def test_parse_one_at_a_time(tmp_path):
    s = load_sweep(write(tmp_path, SWEEP))
    assert s.name == "small" and s.mode == "one-at-a-time"
    assert s.seeds == (0, 1, 2)
    assert s.vary == (("sensor_range", (5.0, 15.0, 25.0)), ("target_speed", (0.5, 0.9)))
    # The base (SR 15, RV 0.5) is in both sections but is one cell.
    assert [c.label for c in s.cells] == [
        "sensor_range=5", "base", "sensor_range=25", "target_speed=0.9",
    ]  # fmt: skip
    assert [(sec.parameter, sec.cells) for sec in s.sections] == [
        ("sensor_range", (0, 1, 2)),
        ("target_speed", (1, 3)),
    ]
    assert [c.label for c in s.controllers] == ["hold", "rnd"]
    assert s.n_runs == len(s.tasks) == 4 * 2 * 3
    # Table order: cell, then controller, then seed; keys unique.
    order = [(t.cell, t.controller, t.seed) for t in s.tasks]
    assert order == sorted(order)
    assert len({t.key for t in s.tasks}) == len(s.tasks)
    t = s.tasks[-1]
    assert t.spec.name == "random" and t.scenario.target_speed == 0.9
    assert t.key == run_key(t.scenario, t.spec, t.seed)


def test_grid_mode_and_slices(tmp_path):
    s = parse_sweep(data(mode="grid"))
    assert len(s.cells) == 3 * 2
    # Slices through the base: SR at RV = 0.5, RV at SR = 15.
    assert [sec.parameter for sec in s.sections] == ["sensor_range", "target_speed"]
    for sec in s.sections:
        for v, c in zip(sec.values, sec.cells, strict=True):
            sc = s.cells[c].scenario
            assert getattr(sc, sec.parameter) == v
            other = "target_speed" if sec.parameter == "sensor_range" else "sensor_range"
            assert getattr(sc, other) == getattr(s.base, other)


def test_no_vary_is_the_base_alone():
    s = parse_sweep(data(vary={}))
    assert len(s.cells) == 1 and s.cells[0].label == "base" and s.sections == ()


@pytest.mark.parametrize(
    "seeds, expected",
    [([3, 1, 2], (3, 1, 2)), ({"count": 2}, (0, 1)), ({"start": 5, "stop": 8}, (5, 6, 7))],
)
def test_seeds_forms(seeds, expected):
    assert parse_sweep(data(seeds=seeds)).seeds == expected


def test_controllers_as_names_and_params():
    s = parse_sweep(data(controllers=["hold", {"name": "random", "label": "r2"}]))
    assert [(c.label, c.algorithm) for c in s.controllers] == [("hold", "hold"), ("r2", "random")]


@pytest.mark.parametrize(
    "changes, fragment",
    [
        ({"bogus": 1}, "unknown key 'bogus'"),
        ({"mode": "sideways"}, "mode='sideways'"),
        ({"name": ""}, "name=''"),
        ({"seeds": None}, "seeds: missing"),
        ({"seeds": [0, -1]}, "seeds[1]=-1"),
        ({"seeds": [1, 1]}, "appears twice"),
        ({"seeds": [True]}, "seeds[0]=True"),
        ({"seeds": {"count": 0}}, "seeds.count=0"),
        ({"seeds": {"count": 2, "stop": 3}}, "exactly one of count and stop"),
        ({"seeds": "0..19"}, "seeds='0..19'"),
        ({"base": {"sensor_range": -1}}, "sensor_range=-1"),
        ({"base": {"n_observer": 3}}, "unknown key 'n_observer'"),
        ({"base": {"algorithm": "hold"}}, "base.algorithm"),
        ({"vary": {"sensor_range": []}}, "vary.sensor_range=[]"),
        ({"vary": {"sensor_range": [5, -5]}}, "vary.sensor_range[1]"),
        ({"vary": {"sensor_range": [5, 5.0]}}, "appears twice"),
        ({"vary": {"colour": [1]}}, "vary.colour: not a scenario field"),
        ({"vary": {"params": [1]}}, "vary.params"),
        ({"vary": {"sr": [5], "sensor_range": [10]}}, "varied twice"),
        ({"vary": {"update_rate": [0.5, 2.0]}}, "update_rate=2.0"),
        ({"controllers": None}, "controllers: missing"),
        ({"controllers": []}, "controllers: []"),
        ({"controllers": [{"name": "nope"}]}, "controllers[0]: algorithm='nope'"),
        ({"controllers": [{"label": "x"}]}, "missing name"),
        ({"controllers": [{"name": "hold", "colour": 1}]}, "unknown key 'colour'"),
        ({"controllers": [{"name": "hold", "params": {"zeta": 1}}]}, "param 'zeta'"),
        ({"controllers": ["hold", "hold"]}, "controllers[1]"),
        ({"controllers": ["hold", {"name": "random", "label": "hold"}]}, "label 'hold'"),
        ({"compare": "nowhere.csv"}, "compare='nowhere.csv'"),
    ],
)
def test_bad_sweeps_are_one_line(changes, fragment):
    with pytest.raises(ConfigError) as err:
        parse_sweep(data(**changes), source="sweep file 'x.toml'")
    msg = str(err.value)
    assert fragment in msg, msg
    assert msg.startswith("sweep file 'x.toml': ") and "\n" not in msg


def test_bad_files(tmp_path):
    with pytest.raises(ConfigError, match="no such file"):
        load_sweep(tmp_path / "missing.toml")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_sweep(write(tmp_path, "name = [unclosed"))


def test_compare_csv_relative_to_the_file(tmp_path):
    (tmp_path / "pub.csv").write_text("sweep,value,algorithm,mean,sd\nSR,5,hold,0.5,0.1\n")
    s = load_sweep(write(tmp_path, 'compare = "pub.csv"\n' + SWEEP))
    assert s.compare == str((tmp_path / "pub.csv").resolve())
    (tmp_path / "bad.csv").write_text("a,b\n1,2\n")
    with pytest.raises(ConfigError, match="needs the CSV columns"):
        load_sweep(write(tmp_path, 'compare = "bad.csv"\n' + SWEEP))


def test_round_trip_through_dict_and_toml(tmp_path):
    s = load_sweep(write(tmp_path, SWEEP))
    again = parse_sweep(s.to_dict())
    assert [t.key for t in again.tasks] == [t.key for t in s.tasks]
    path = tmp_path / "again.toml"
    path.write_text(s.to_toml())
    assert [t.key for t in load_sweep(path).tasks] == [t.key for t in s.tasks]
    assert s.to_json() == again.to_json()


def test_with_changes():
    s = parse_sweep(data())
    t = s.with_changes(seeds=(7, 8), n_steps=20)
    assert t.seeds == (7, 8) and all(c.scenario.n_steps == 20 for c in t.cells)
    assert t.n_runs == 4 * 2 * 2


# ----------------------------------------------------------------- run keys
def test_run_key_changes_with_every_field_and_the_seed():
    base = Scenario(n_steps=50, seconds_per_step=1.0, altitude=100.0, fov_deg=60.0)
    changed = {
        "width": 151.0, "height": 149.0, "n_observers": 11, "n_targets": 23, "n_vertices": 41,
        "sensor_range": 15.5, "target_speed": 0.55, "observer_speed": 1.5, "update_rate": 0.5,
        "update": "lossy", "n_steps": 51, "u_turns": False, "fit_field": True,
        "seconds_per_step": 2.0, "observer_speed_mps": 2.0, "target_speed_mps": 0.7,
        "duration_s": 40.0, "update_period_s": 2.0, "altitude": 120.0, "fov_deg": 50.0,
        "target_motion": "trips",
    }  # fmt: skip
    # the graph and its digest: tests/test_roads.py (a map's key follows its content);
    # road_speeds needs a graph with speeds: tests/test_speeds.py
    fields = set(Scenario.field_names()) - {"graph", "graph_digest", "road_speeds"}
    assert fields == set(changed), "a new Scenario field: add it here"
    hold = ControllerSpec("hold")
    keys = {run_key(base, hold, 0), run_key(base, hold, 1)}
    for name, value in changed.items():
        keys.add(run_key(base.replace(**{name: value}), hold, 0))
    keys.add(run_key(base, ControllerSpec("random"), 0))
    assert len(keys) == 2 + len(changed) + 1
    # A controller parameter changes it too (when the registry has one with parameters).
    from ctograph.controllers import available, get

    with_params = [n for n in available() if get(n).PARAMS]
    if with_params:
        name = with_params[0]
        p, spec = next(iter(get(name).PARAMS.items()))
        alt = _another_value(spec.default)
        s1, s2 = ControllerSpec(name), ControllerSpec(name, {p: alt})
        assert run_key(base, s1, 0) != run_key(base, s2, 0)


def _another_value(v):
    if isinstance(v, bool):
        return not v
    if isinstance(v, int):
        return v + 1
    if isinstance(v, float):
        return v / 2 if v else 0.5
    return v


def test_run_key_is_equal_for_equal_configurations():
    a = Scenario(n_steps=50, sensor_range=5)  # int 5 is coerced to 5.0
    b = Scenario(n_steps=50.0, sensor_range=5.0)
    c = ControllerSpec("random")
    assert run_key(a, c, 3) == run_key(b, c, 3) and len(run_key(a, c, 3)) == 16
    assert run_key(a, c, 3) == run_key(a, ControllerSpec("random", {}), 3)
    assert cell_key(a) == cell_key(b) != cell_key(a.replace(n_steps=51))


def test_run_key_is_stable_across_processes(tmp_path):
    code = (
        "from ctograph import ControllerSpec, Scenario; from ctograph.experiments.sweep import "
        "run_key; print(run_key(Scenario(n_steps=50, sensor_range=7.5), ControllerSpec('random'),"
        " 11))"
    )
    here = run_key(Scenario(n_steps=50, sensor_range=7.5), ControllerSpec("random"), 11)
    # the key of this run before the world and the controller were separated: stored
    # results stay valid
    assert here == "958b228cee39c1d0"
    for hashseed in ("0", "12345"):
        env = {**os.environ, "PYTHONPATH": str(SRC), "PYTHONHASHSEED": hashseed}
        out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                             text=True, check=True)  # fmt: skip
        assert out.stdout.strip() == here


# ------------------------------------------------------------------ table 1
def test_table1_spec():
    s = table1_sweep()
    assert [c.label for c in s.controllers] == ["kmeans", "hc", "hch", "hchp"]
    assert len(s.cells) == 13 and s.n_runs == 1040 and s.seeds == tuple(range(20))
    assert [sec.parameter for sec in s.sections] == ["sensor_range", "target_speed", "update_rate"]
    base = {sec.cells[list(sec.values).index(v)] for sec, v in zip(s.sections, (15, 0.5, 0.25),
                                                                  strict=True)}  # fmt: skip
    assert len(base) == 1 and s.cells[base.pop()].label == "base"
    b = s.base
    assert (b.n_observers, b.n_targets, b.width, b.height, b.n_steps, b.n_vertices) == (
        12, 24, 150.0, 150.0, 1500, 40,
    )  # fmt: skip
    assert (b.sensor_range, b.target_speed, b.update_rate) == (15.0, 0.5, 0.25)


# ---------------------------------------------------------------- commands
def test_bad_sweep_file_exit_2_nothing_written(tmp_path):
    from ctograph.cli import main

    bad = write(tmp_path, SWEEP.replace("sr = [5, 15, 25]", "sr = [5, -15]"))
    out = tmp_path / "out"
    p = subprocess.run(
        [sys.executable, "-m", "ctograph", "sweep", str(bad), "--out", str(out)],
        env={**os.environ, "PYTHONPATH": str(SRC)}, capture_output=True, text=True,
    )  # fmt: skip
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "vary.sr[1]" in lines[0], p.stderr
    assert not out.exists()
    # Bad options are caught before anything is written too.
    good = write(tmp_path, SWEEP, "good.toml")
    for args in (["--jobs", "0"], ["--backend", "mpi"], ["--backend", "dask"],
                 ["--scheduler", "tcp://x:1"], ["--chunk-size", "0"]):  # fmt: skip
        assert main(["sweep", str(good), "--out", str(out), *args]) == 2
        assert not out.exists()
