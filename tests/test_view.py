"""The 3D viewer (view.py) of a 3-agent point-payload run and a rigid-payload run, opened in
headless Chromium: no console errors, the slider changes the scene, play advances time."""

import os
import time

import pytest

import cooplift as cl

from _support import CHROMEDRIVER, CHROMIUM, chromium, cooplift

RUNS = {"three-agents": ("thesis/4.2.5", 3.0), "rigid-payload": ("thesis/5.5.3-a", 3.0)}
FIGURE = "document.querySelector('.js-plotly-plot')"


@pytest.fixture(scope="module", params=list(RUNS))
def viewer(request, tmp_path_factory):
    name, t_final = RUNS[request.param]
    out = tmp_path_factory.mktemp(request.param)
    sc = cl.variant(cl.load_scenario(name), {"simulation.t_final": t_final})
    cl.simulate(sc).save(out / "trajectory.npz")
    r = cooplift("view", out, "--quiet")
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == f"viewer: {out / 'view.html'}"
    return out / "view.html"


def _until(read, done, timeout=10.0):
    """``read()`` once ``done`` holds of it, or its last value after ``timeout`` seconds."""
    end = time.monotonic() + timeout
    while not done(value := read()) and time.monotonic() < end:
        time.sleep(0.05)
    return value


def _frame(driver):
    """The slider's position (frame index) and the time it shows."""
    return driver.execute_script(f"const g = {FIGURE}; const s = g._fullLayout.sliders[0];"
                                 "return [s.active, s.steps[s.active].label];")


@pytest.mark.skipif(not (CHROMEDRIVER and CHROMIUM) and os.environ.get("CI") != "true",
                    reason="chromium/chromedriver not installed (scripts/setup-test.sh)")
def test_viewer_loads_offline_the_slider_moves_the_scene_and_play_advances(viewer):
    html = viewer.read_text()
    assert "<script src=\"http" not in html   # plotly's JavaScript is inside: works offline
    with chromium(1400, 900) as driver:
        driver.get(viewer.as_uri())
        frames = driver.execute_script(f"return {FIGURE}._transitionData._frames.length")
        assert 100 <= frames <= 150
        assert _frame(driver) == [0, "0.00"]
        scene = driver.find_element("css selector", ".gl-container #scene")   # the 3D scene
        first = scene.screenshot_as_png
        # the slider's middle step, as a click on it does
        driver.execute_script(f"const g = {FIGURE}; const s = g._fullLayout.sliders[0];"
                              "Plotly.animate(g, [s.steps[Math.floor(s.steps.length / 2)].label],"
                              "{mode: 'immediate', frame: {duration: 0, redraw: true},"
                              " transition: {duration: 0}});")
        index, label = _until(lambda: _frame(driver), lambda f: f[0] == frames // 2)
        assert index == frames // 2 and float(label) > 1.0
        assert _until(lambda: scene.screenshot_as_png, lambda png: png != first) != first
        cursor = driver.execute_script(f"const g = {FIGURE}; return g.data[g.data.length - 1].x[0]")
        assert cursor == pytest.approx(float(label), abs=0.01)   # the time plots' cursor
        play = next(b for b in driver.find_elements("css selector", ".updatemenu-button")
                    if "4x" in b.text)
        play.click()
        later, _ = _until(lambda: _frame(driver), lambda f: f[0] >= index + 3)
        assert later >= index + 3   # played on from where the slider was
        errors = [e for e in driver.get_log("browser") if e["level"] == "SEVERE"]
        assert not errors, errors
        if os.environ.get("COOPLIFT_SCREENSHOT"):   # docs/img/view.png
            driver.save_screenshot(os.environ["COOPLIFT_SCREENSHOT"])
