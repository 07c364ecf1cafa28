"""The command line: a run, --save, --snapshot, --json, and one-line errors with exit 2."""

import json
import subprocess
import sys

import networkx as nx
import numpy as np
import pytest

from ctograph.cli import main


def run_cli(args, capsys):
    code = main(args)
    out, err = capsys.readouterr()
    return code, out, err


def test_run_prints_rho(capsys):
    code, out, err = run_cli(["run", "--steps", "50", "--algorithm", "random"], capsys)
    assert code == 0 and "rho" in out and "ANOT" in out


def test_json_has_rho_at_top_level(capsys):
    code, out, _ = run_cli(["run", "--steps", "40", "--json", "--sr", "20", "--rv", "0.7"], capsys)
    d = json.loads(out)
    assert code == 0 and 0 <= d["rho"] <= 1 and len(d["counts"]) == 40
    assert d["scenario"]["sensor_range"] == 20 and d["scenario"]["target_speed"] == 0.7


def test_save_npz_contents(tmp_path, capsys):
    path = tmp_path / "run.npz"
    code, _, _ = run_cli(
        ["run", "--steps", "30", "--observers", "3", "--targets", "5", "--seed", "4",
         "-a", "random", "--save", str(path)], capsys)  # fmt: skip
    assert code == 0
    with np.load(path, allow_pickle=False) as f:
        assert f["vertices"].shape[1] == 2 and f["vertices"].dtype == float
        assert f["edges"].shape[1] == 2 and f["edges"].dtype.kind == "i"
        assert f["observers"].shape == (31, 3, 2) and f["targets"].shape == (31, 5, 2)
        assert f["counts"].shape == (30,) and f["counts"].dtype.kind == "i"
        meta = json.loads(str(f["meta"]))
        assert f["counts"].mean() / 5 == pytest.approx(meta["rho"])
    for key in ("sensor_range", "target_speed", "width", "height", "steps", "seed",
                "algorithm", "rho", "scenario"):  # fmt: skip
        assert key in meta
    assert meta["seed"] == 4 and meta["steps"] == 30 and meta["algorithm"] == "random"
    assert meta["scenario"]["n_observers"] == 3


def test_snapshot_png(tmp_path, capsys):
    path = tmp_path / "fig.png"
    code, _, _ = run_cli(["run", "--steps", "20", "--snapshot", str(path),
                          "--snapshot-step", "5"], capsys)  # fmt: skip
    assert code == 0
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 5000


def test_config_file_and_override(tmp_path, capsys):
    cfg = tmp_path / "s.toml"
    cfg.write_text('n_steps = 25\nsensor_range = 7.5\n[controller]\nname = "hc"\ndelta = 4.0\n')
    code, out, _ = run_cli(
        ["run", "--config", str(cfg), "--json", "--sr", "9", "--param", "n_candidates=200"], capsys
    )
    d = json.loads(out)
    assert d["scenario"]["n_steps"] == 25 and d["scenario"]["sensor_range"] == 9
    assert d["algorithm"] == "hc" and d["params"]["n_candidates"] == 200
    assert d["params"]["delta"] == 4.0
    # another controller on the command line: the file's parameters do not apply to it
    code, out, _ = run_cli(["run", "--config", str(cfg), "--json", "-a", "kmeans"], capsys)
    assert json.loads(out)["params"] == {"alpha": 1.0, "max_iter": 100}


def test_graphml_graph(tmp_path, capsys):
    g = nx.grid_2d_graph(4, 3)
    g = nx.convert_node_labels_to_integers(g, label_attribute="ij")
    for _node, d in g.nodes(data=True):
        d["x"], d["y"] = float(d["ij"][0]), float(d["ij"][1])
        del d["ij"]
    g.add_node(99, x=50.0, y=50.0)  # an isolated vertex to drop
    path = tmp_path / "grid.graphml"
    nx.write_graphml(g, path)
    code, out, err = run_cli(["run", "--steps", "20", "--graph", str(path), "--json"], capsys)
    assert code == 0 and "largest connected component" in err
    assert json.loads(out)["scenario"]["graph"] == str(path)


def _bad_files(tmp_path):
    empty = tmp_path / "empty.graphml"
    empty.write_text("")
    junk = tmp_path / "junk.graphml"
    junk.write_text("<graphml><not closed")
    g = nx.Graph()
    g.add_edge("a", "b")
    nocoord = tmp_path / "nocoord.graphml"
    nx.write_graphml(g, nocoord)
    g = nx.Graph()
    g.add_node("a", x=0.0, y=0.0)
    g.add_node("b", x=1.0, y=0.0)
    noedge = tmp_path / "noedge.graphml"
    nx.write_graphml(g, noedge)
    badcfg = tmp_path / "bad.toml"
    badcfg.write_text("sensor_rang = 3\n")
    return {"empty": empty, "junk": junk, "nocoord": nocoord, "noedge": noedge, "cfg": badcfg}


BAD = [
    (["--sr", "-1"], "sensor_range"),
    (["--sensor-range", "0"], "sensor_range"),
    (["--rv", "-0.5"], "target_speed"),
    (["--rv", "nan"], "target_speed"),
    (["--rv", "inf"], "target_speed"),
    (["--ur", "0"], "update_rate"),
    (["--ur", "1.5"], "update_rate"),
    (["--observers", "0"], "n_observers"),
    (["--targets", "-3"], "n_targets"),
    (["--vertices", "2"], "n_vertices"),
    (["--steps", "0"], "n_steps"),
    (["--steps", "abc"], "--steps"),
    (["--width", "-1"], "width"),
    (["--update", "sometimes"], "update"),
    (["--algorithm", "nope"], "algorithm"),
    (["--param", "foo=1"], "foo"),
    (["--param", "novalue"], "--param"),
    (["--seed", "-1"], "seed"),
    (["--graph", "/no/such/file.graphml"], "graph"),
    (["--graph", "{empty}"], "empty"),
    (["--graph", "{junk}"], "not valid GraphML"),
    (["--graph", "{nocoord}"], "x"),
    (["--graph", "{noedge}"], "no edge"),
    (["--config", "{cfg}"], "sensor_rang"),
    (["--config", "/no/such.toml"], "config"),
    (["--bogus"], "--bogus"),
]


@pytest.mark.parametrize(("args", "word"), BAD)
def test_bad_input_one_line_exit_2_nothing_written(tmp_path, capsys, args, word):
    files = _bad_files(tmp_path)
    args = [a.format(**files) for a in args]
    save, snap = tmp_path / "out.npz", tmp_path / "out.png"
    code, out, err = run_cli(["run", "--steps", "10", "--save", str(save),
                              "--snapshot", str(snap), *args], capsys)  # fmt: skip
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and word in lines[0] and "Traceback" not in err
    assert not save.exists() and not snap.exists()


def test_real_process_exit_status_and_no_traceback():
    p = subprocess.run([sys.executable, "-m", "ctograph", "run", "--ur", "2"],
                       capture_output=True, text=True)  # fmt: skip
    assert p.returncode == 2
    assert p.stderr.strip().count("\n") == 0 and "update_rate" in p.stderr


def test_help_mentions_units(capsys):
    assert main(["run", "--help"]) == 0
    out = capsys.readouterr().out
    assert "field units per step" in out and "--sr" in out and "--rv" in out and "--ur" in out
