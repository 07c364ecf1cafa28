"""The replay viewer in a real browser: headless Chromium driven by selenium.

The page is loaded from a file (no server, no network); the tests check that
the canvas draws (pixels change between two steps and with the toggles),
that the slider moves the step and the displayed counts equal the trace's,
that hovering an agent names it, that playing advances the step, and that
the console has no errors. One screenshot per test run is kept in
``artifacts/viewer.png`` (git-ignored).

Chromium and its driver are Debian's ``chromium`` and ``chromium-driver``
(``.ci/run`` installs them). Where they are missing the tests fail under
``CTOGRAPH_REQUIRE_BROWSER=1`` (set by ``.ci/run``) and are skipped, saying
why, elsewhere.
"""

import os
import shutil
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import ctograph
from ctograph.cli import main
from ctograph.config import Scenario
from ctograph.trace import write_trace

ROOT = Path(__file__).resolve().parents[1]
ARTIFACTS = ROOT / "artifacts"
REQUIRED = os.environ.get("CTOGRAPH_REQUIRE_BROWSER") == "1"
CHROMIUM_FLAGS = (
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
    "--window-size=1000,1000",
)  # fmt: skip


def _missing() -> str | None:
    try:
        import selenium  # noqa: F401
    except ImportError:
        return "the Python package selenium (pip install -e '.[test]')"
    for program in ("chromium", "chromedriver"):
        if shutil.which(program) is None:
            return f"{program} (apt-get install -y chromium chromium-driver; .ci/run does)"
    return None


@pytest.fixture(scope="module")
def driver(tmp_path_factory):
    missing = _missing()
    if missing:
        message = f"the browser tests need {missing}"
        if REQUIRED:
            pytest.fail(f"{message} (CTOGRAPH_REQUIRE_BROWSER=1)", pytrace=False)
        pytest.skip(message)
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    for flag in CHROMIUM_FLAGS:
        options.add_argument(flag)
    options.add_argument(f"--user-data-dir={tmp_path_factory.mktemp('chromium-profile')}")
    options.binary_location = shutil.which("chromium")
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    d = webdriver.Chrome(service=Service(shutil.which("chromedriver")), options=options)
    d.set_script_timeout(60)
    yield d
    d.quit()


@pytest.fixture(scope="module")
def trace(tmp_path_factory):
    """A trace file of a recorded run, and the observed count per step read from it."""
    folder = tmp_path_factory.mktemp("viewer")
    r = ctograph.simulate(Scenario(n_steps=300), "kmeans", seed=4, record=True)
    path = write_trace(r, folder / "run.parquet")
    rows = pd.read_parquet(path)
    targets = rows[rows.kind == "target"]
    per_step = (targets.observed > 0).groupby(targets.step).sum()
    observers = rows[rows.kind == "observer"]
    heading = np.hypot(observers.dest_x - observers.x, observers.dest_y - observers.y)
    far = heading.groupby(observers.step).max()
    return path, per_step.to_numpy(), int(far[far > 5.0].index[0])


@pytest.fixture(scope="module")
def page(driver, trace, tmp_path_factory):
    html = tmp_path_factory.mktemp("page") / "run.html"
    assert main(["view", str(trace[0]), "-o", str(html)]) == 0
    driver.get(html.as_uri())
    deadline = time.monotonic() + 20
    while driver.execute_script("return document.body.dataset.ready") != "1":
        assert time.monotonic() < deadline, "the viewer did not start"
        time.sleep(0.05)
    return driver


def _pixels(d) -> str:
    return d.execute_script("return document.getElementById('map').toDataURL()")


def _set_step(d, step):
    # as a person would: the slider's value changes and it says so
    d.execute_script(
        "const s = document.getElementById('step'); s.value = arguments[0];"
        "s.dispatchEvent(new Event('input', {bubbles: true}));", step,
    )  # fmt: skip


def _shown(d) -> tuple[int, int]:
    step = int(d.find_element("id", "shown-step").text)
    return step, int(d.find_element("id", "count").text)


def test_canvas_draws_and_changes_between_steps(page):
    _set_step(page, 0)
    first = _pixels(page)
    _set_step(page, 150)
    assert _pixels(page) != first
    blank = page.execute_script(
        "const c = document.createElement('canvas'); const m = document.getElementById('map');"
        "c.width = m.width; c.height = m.height; return c.toDataURL()"
    )
    assert first != blank


def test_slider_moves_the_step_and_counts_match_the_trace(page, trace):
    per_step = trace[1]
    for step in (1, 2, 57, 150, 299, 300):
        _set_step(page, step)
        assert _shown(page) == (step, per_step[step])
        assert page.execute_script("return ctograph.step()") == step
    from selenium.webdriver.common.keys import Keys

    slider = page.find_element("id", "step")
    _set_step(page, 10)
    slider.send_keys(Keys.ARROW_RIGHT, Keys.ARROW_RIGHT)
    assert _shown(page) == (12, per_step[12])


def test_toggles_change_the_picture(page, trace):
    _set_step(page, trace[2])  # a step where an observer is heading far away
    before = _pixels(page)
    for box in ("disks", "destinations", "trails"):
        page.find_element("id", box).click()
        after = _pixels(page)
        assert after != before, box
        before = after


def test_hover_names_the_agent(page):
    _set_step(page, 40)
    text = page.execute_script(
        "const m = document.getElementById('map'), b = m.getBoundingClientRect();"
        "const p = ctograph.screen('observer', 2);"
        "m.dispatchEvent(new MouseEvent('mousemove', {clientX: b.left + p[0],"
        " clientY: b.top + p[1], bubbles: true}));"
        "return document.getElementById('tip').hidden ? '' : "
        "document.getElementById('tip').textContent"
    )
    assert text.startswith("observer 2 at (") and "heading to" in text
    text = page.execute_script(
        "const m = document.getElementById('map'), b = m.getBoundingClientRect();"
        "const p = ctograph.screen('target', 0);"
        "m.dispatchEvent(new MouseEvent('mousemove', {clientX: b.left + p[0],"
        " clientY: b.top + p[1], bubbles: true}));"
        "return document.getElementById('tip').textContent"
    )
    assert text.startswith("target ") and ("observed by" in text or "unobserved" in text)


def test_play_advances_and_the_console_is_clean(page):
    _set_step(page, 0)
    page.find_element("id", "play").click()
    time.sleep(0.6)
    page.find_element("id", "play").click()
    assert _shown(page)[0] > 0
    timing = page.execute_async_script(
        "const done = arguments[arguments.length - 1]; ctograph.bench(30).then(done)"
    )
    assert len(timing["draw_ms"]) == 30 and np.isfinite(timing["draw_ms"]).all()
    ARTIFACTS.mkdir(exist_ok=True)
    for box in ("disks", "destinations", "trails"):  # every layer on for the picture
        if not page.find_element("id", box).is_selected():
            page.find_element("id", box).click()
    page.execute_script("document.getElementById('tip').hidden = true")
    _set_step(page, 120)
    page.save_screenshot(str(ARTIFACTS / "viewer.png"))
    errors = [e for e in page.get_log("browser") if e["level"] in ("SEVERE", "ERROR")]
    assert errors == []
