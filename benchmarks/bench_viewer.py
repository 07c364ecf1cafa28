"""Frame times of the HTML replay viewer in headless Chromium.

For a recorded run of T = 1,500 steps with 12 observers and M targets (24,
the paper's base, and 1,000), the page written by ``ctograph view`` is loaded
in headless Chromium (Debian's ``chromium`` and ``chromium-driver``, driven by
selenium) and replays ``--frames`` consecutive steps, one per
``requestAnimationFrame``, through the page's own ``ctograph.bench``: per
frame, the time the page spends drawing the step (map and coverage cursor,
``performance.now()`` around the draw) and the interval between frames. With
every layer on (sensor disks, destinations, trails of 40 steps) and with
trails off. Headless Chromium renders in software (no GPU): a desktop
browser draws at least as fast. Also the page's size and the time from
loading it to the first frame.

Usage::

    python benchmarks/bench_viewer.py [--frames 600] [--targets 24,1000]
"""

from __future__ import annotations

import argparse
import shutil
import tempfile
import time
from pathlib import Path

import _common

_common.setup_env()

import numpy as np  # noqa: E402

import ctograph  # noqa: E402
from ctograph.viz.html import save_html  # noqa: E402

FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--window-size=1200,1000")  # fmt: skip


def _driver(profile: Path):
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    for flag in FLAGS:
        options.add_argument(flag)
    options.add_argument(f"--user-data-dir={profile}")
    options.binary_location = shutil.which("chromium")
    d = webdriver.Chrome(service=Service(shutil.which("chromedriver")), options=options)
    d.set_script_timeout(600)
    return d


def _stats(values) -> dict:
    v = np.asarray(values, dtype=float)
    return {"median": float(np.median(v)), "p95": float(np.percentile(v, 95)),
            "max": float(v.max()), "n": int(v.size)}  # fmt: skip


def measure(d, page: Path, frames: int, trails: bool) -> dict:
    start = time.perf_counter()
    d.get(page.as_uri())
    while d.execute_script("return document.body.dataset.ready") != "1":
        time.sleep(0.01)
    loaded = time.perf_counter() - start
    d.execute_script("document.getElementById('trails').checked = arguments[0]", trails)
    result = d.execute_async_script(
        "const done = arguments[arguments.length - 1]; ctograph.bench(arguments[0], 1).then(done)",
        frames,
    )
    intervals = np.asarray(result["frame_interval_ms"], dtype=float)
    return {
        "trails": trails,
        # frames that took more than one display interval (60 Hz: 16.7 ms)
        "late_frame_share": float(np.mean(intervals > 1.5 * np.median(intervals))),
        "load_seconds": loaded,
        "draw_ms": _stats(result["draw_ms"]),
        "frame_interval_ms": _stats(result["frame_interval_ms"]),
    }


def main(argv=None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--frames", type=int, default=600)
    p.add_argument("--targets", default="24,1000")
    args = p.parse_args(argv)
    started, load_before = time.time(), _common.load()
    out = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        d = _driver(tmp / "profile")
        try:
            for m in (int(x) for x in args.targets.split(",")):
                scenario = ctograph.Scenario(n_targets=m)
                r = ctograph.simulate(scenario, "kmeans", seed=0, record=True)
                page = save_html(r, tmp / f"run-{m}.html")
                size = page.stat().st_size
                for trails in (True, False):
                    row = {"n_observers": scenario.n_observers, "n_targets": m,
                           "n_steps": scenario.n_steps, "page_bytes": size,
                           **measure(d, page, args.frames, trails)}  # fmt: skip
                    out.append(row)
                    print(f"M={m:5d} trails={'on ' if trails else 'off'} page "
                          f"{size / 1e6:5.1f} MB  loaded {row['load_seconds']:.2f} s  draw "
                          f"median {row['draw_ms']['median']:.2f} ms p95 "
                          f"{row['draw_ms']['p95']:.2f} ms  frame interval median "
                          f"{row['frame_interval_ms']['median']:.1f} ms p95 "
                          f"{row['frame_interval_ms']['p95']:.1f} ms  late "
                          f"{row['late_frame_share']:.1%}", flush=True)  # fmt: skip
        finally:
            d.quit()
    version = _chromium_version()
    data = {"browser": version, "frames": args.frames, "runs": out}
    _common.write("viewer", data, started, load_before)
    return data


def _chromium_version() -> str:
    import subprocess

    try:
        text = subprocess.run(["chromium", "--version"], capture_output=True, text=True).stdout
    except OSError:
        return "unknown"
    return text.strip().split(" built")[0]


if __name__ == "__main__":
    main()
