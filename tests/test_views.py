"""Views of a run: snapshot, coverage plot, animation (decoded back), the viewer page, and the CLI.

The browser itself is tested in test_viewer_browser.py.
"""

import base64
import json
import re

import numpy as np
import pytest

import ctograph
from ctograph.cli import main
from ctograph.config import Scenario
from ctograph.constraints import ConfigError
from ctograph.trace import load_run
from ctograph.viz.animate import frame_rows, render_frames, save_animation
from ctograph.viz.coverage import band_over_seeds, save_coverage, save_over_time
from ctograph.viz.html import QUANT, page, payload, quantize
from ctograph.viz.scene import running_rho
from ctograph.viz.snapshot import draw_snapshot

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def recorded():
    s = Scenario(n_steps=30, n_observers=3, n_targets=6)
    return ctograph.simulate(s, "kmeans", seed=2, record=True)


def run_cli(args, capsys):
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def test_frame_rows():
    assert frame_rows(10, 1) == list(range(11))
    assert frame_rows(10, 3) == [0, 3, 6, 9, 10]
    assert frame_rows(10, 5) == [0, 5, 10]
    assert frame_rows(3, 50) == [0, 3]


def test_running_rho_by_hand():
    assert running_rho(np.array([2, 0, 4]), 4).tolist() == [0.5, 0.25, 0.5]


def test_band_over_seeds():
    f = np.array([[0.0, 1.0], [0.5, 1.0], [1.0, 1.0]])
    mean, low, high = band_over_seeds(f)
    assert (
        mean.tolist() == [0.5, 1.0] and low.tolist() == [0.1, 1.0] and high.tolist() == [0.9, 1.0]
    )


def test_snapshot_legend_beside_the_field_and_axes_with_units(recorded):
    fig = draw_snapshot(recorded)
    ax = fig.axes[0]
    assert ax.get_xlabel() == "x (field units)" and ax.get_ylabel() == "y (field units)"
    fig.canvas.draw()
    legend = ax.get_legend().get_window_extent()
    field = ax.get_window_extent()
    assert legend.x0 >= field.x1  # wholly right of the field: it hides no agent
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    seen = int((recorded.observed[-1] > 0).sum())
    assert f"observed targets ({seen})" in labels and "heading to destination" in labels


def test_animation_frames_show_the_steps(recorded):
    frames = list(render_frames(recorded, every=10, dpi=40))
    assert len(frames) == len(frame_rows(30, 10)) == 4
    h, w = frames[0].shape[:2]
    assert (w, h) == (int(10.24 * 40), int(5.12 * 40)) and frames[0].dtype == np.uint8
    assert all(f.shape == frames[0].shape for f in frames)
    assert not np.array_equal(frames[0], frames[-1])  # agents moved, curves grew


def test_gif_decodes_to_its_frames(recorded, tmp_path):
    from PIL import Image

    calls = []
    path = save_animation(recorded, tmp_path / "run.gif", every=7, fps=10, dpi=30,
                          progress=lambda done, total: calls.append((done, total)))  # fmt: skip
    with Image.open(path) as im:
        assert im.n_frames == len(frame_rows(30, 7)) == 6
        assert im.size == (int(10.24 * 30), int(5.12 * 30))
        assert im.info["duration"] == 100
    assert calls == [(i, 6) for i in range(1, 7)]


def test_mp4_decodes_to_its_frames(recorded, tmp_path):
    imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg", reason="needs the extra [video]")
    path = save_animation(recorded, tmp_path / "run.mp4", every=2, fps=24, dpi=50)
    reader = imageio_ffmpeg.read_frames(str(path))
    meta = next(reader)
    n = sum(1 for _ in reader)
    # 512 x 256 at dpi 50: already multiples of 16, so not padded
    assert meta["size"] == (512, 256) and meta["fps"] == 24
    assert n == len(frame_rows(30, 2)) == 16


@pytest.mark.parametrize(
    "kwargs, message",
    [({"every": 0}, "every=0"), ({"fps": 0}, "fps=0"), ({"fps": 60}, r"\[1, 50\]"),
     ({"dpi": 5}, "dpi=5")],
)  # fmt: skip
def test_bad_animation_settings_write_nothing(recorded, tmp_path, kwargs, message):
    with pytest.raises(ConfigError, match=message):
        save_animation(recorded, tmp_path / "run.gif", **kwargs)
    assert not list(tmp_path.iterdir())


def test_unrecorded_runs_are_refused(tmp_path):
    r = ctograph.simulate(Scenario(n_steps=5), "hold")
    for call in (lambda: draw_snapshot(r), lambda: page(r),
                 lambda: save_animation(r, tmp_path / "a.gif")):  # fmt: skip
        with pytest.raises(ValueError, match="not recorded"):
            call()


def test_coverage_plots(recorded, tmp_path):
    assert save_coverage(recorded, tmp_path / "c.png").read_bytes()[:8] == PNG
    curves = {"a": np.random.default_rng(0).uniform(size=(4, 30)), "b": np.ones((2, 30))}
    assert save_over_time(curves, tmp_path / "o.png").read_bytes()[:8] == PNG


def test_quantized_positions_are_within_one_step_of_the_field():
    xy = np.array([[0.0, 0.0], [150.0, 75.0], [33.3, 149.99]])
    q = quantize(xy, 150.0, 150.0)
    assert q.dtype == np.uint16 and q.max() <= QUANT
    assert np.abs(q / QUANT * 150.0 - xy).max() <= 150.0 / QUANT / 2 + 1e-12


def _embedded(html_text):
    raw = re.search(r'<script id="ctograph-data" type="application/json">(.*?)</script>',
                    html_text, re.S).group(1)  # fmt: skip
    return json.loads(raw)


def _array(field):
    raw = base64.b64decode(field["base64"])
    return np.frombuffer(raw, dtype=np.dtype(field["dtype"]).newbyteorder("<")).reshape(
        field["shape"]
    )


def test_the_page_holds_the_run_and_needs_no_network(recorded):
    text = page(recorded)
    assert "http://" not in text and "https://" not in text and "src=" not in text
    data = _embedded(text)
    assert data["counts"] == recorded.counts.tolist()
    assert np.array_equal(_array(data["observed"]), recorded.observed)
    assert np.array_equal(_array(data["target_edges"]), recorded.target_edges)
    s = recorded.scenario
    np.testing.assert_allclose(_array(data["observers"]) / QUANT * s.width, recorded.observers,
                               atol=s.width / QUANT)  # fmt: skip
    assert data == json.loads(json.dumps(payload(recorded)))


def test_cli_run_writes_trace_plot_and_animation(tmp_path, capsys):
    trace, plot, gif = tmp_path / "r.csv", tmp_path / "c.png", tmp_path / "r.gif"
    code, out, err = run_cli(["run", "--steps", "25", "--observers", "2", "--targets", "4",
                              "-a", "random", "--trace", trace, "--plot", plot, "--animate", gif,
                              "--every", "5", "--dpi", "30", "--json"], capsys)  # fmt: skip
    assert code == 0, err
    result = json.loads(out)
    back = load_run(trace)
    assert back.counts.tolist() == result["counts"] and back.rho == result["rho"]
    assert plot.read_bytes()[:8] == PNG and gif.read_bytes()[:6] == b"GIF89a"


def test_cli_animate_and_view_a_saved_run(tmp_path, capsys, monkeypatch):
    npz = tmp_path / "r.npz"
    assert run_cli(["run", "--steps", "20", "--save", npz], capsys)[0] == 0
    code, out, _ = run_cli(["animate", npz, "-o", tmp_path / "a.gif", "--every", "4", "--dpi",
                            "20", "-q"], capsys)  # fmt: skip
    assert code == 0 and "6 frames" in out
    code, out, _ = run_cli(["view", npz, "-o", tmp_path / "v.html"], capsys)
    assert code == 0 and _embedded((tmp_path / "v.html").read_text())["counts"]
    opened = []
    monkeypatch.setattr("webbrowser.open", lambda url: opened.append(url) or True)
    code, out, _ = run_cli(["view", npz], capsys)
    assert code == 0 and len(opened) == 1 and opened[0].startswith("file://")
    assert opened[0].endswith("/r.html")


@pytest.mark.parametrize(
    "args, message",
    [
        (["run", "--trace", "{tmp}/t.txt"], "--trace '{tmp}/t.txt': the file name must end in"),
        (["run", "--animate", "{tmp}/a.avi"], "must end in .mp4 or .gif"),
        (["run", "--plot", "{tmp}/d.png"], "is a directory"),
        (["run", "--trace", "{tmp}/f/x.csv"], "is a file, not a directory"),
        (["run", "--animate", "{tmp}/a.gif", "--fps", "90"], r"fps=90: must be in \[1, 50\]"),
        (["run", "--animate", "{tmp}/a.gif", "--every", "0"], "every=0"),
        (["animate", "{tmp}/none.npz", "-o", "{tmp}/a.gif"], "no such file"),
        (["animate", "{tmp}/f", "-o", "{tmp}/a.gif"], "a saved run ends in"),
        (["view", "{tmp}/none.npz", "-o", "{tmp}/v.pdf"], "must end in .html"),
    ],
)
def test_bad_outputs_are_one_line_and_nothing_is_written(tmp_path, capsys, args, message):
    (tmp_path / "d.png").mkdir()
    (tmp_path / "f").write_text("a file")
    before = sorted(p.name for p in tmp_path.iterdir())
    code, out, err = run_cli([a.format(tmp=tmp_path) for a in args], capsys)
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith("ctograph: error: ")
    assert re.search(message.format(tmp=re.escape(str(tmp_path))), err), err
    assert sorted(p.name for p in tmp_path.iterdir()) == before
