"""`cooplift reproduce`: the files, the claims table, and the report rendered in headless
Chromium (Debian's chromium and chromium-driver, installed by scripts/setup-test.sh)."""

import importlib
import json
import os
import time

import pytest

from cooplift import reproduce as rp
from cooplift.reproduce import experiments, select

from _support import CHROMEDRIVER, CHROMIUM, chromium, cooplift

simulate_module = importlib.import_module("cooplift.simulate")


@pytest.fixture(scope="module")
def report_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduce")
    r = cooplift("reproduce", "--only", "3.2.2", "--out", str(out), "--jobs", "1", timeout=900)
    assert r.returncode == 0, r.stderr
    assert "3.2.2" in r.stderr and "claims 11/11" in r.stderr
    return out


def test_reproduce_writes_figures_summary_claims_and_report(report_dir):
    exp = report_dir / "3.2.2"
    assert sorted(p.name for p in exp.glob("fig-*.png")) == [f"fig-3.{k}.png" for k in range(1, 7)]
    assert sorted(p.name for p in (report_dir / "2").glob("*.png")) == ["fig-2.2.png",
                                                                        "fig-2.3.png"]
    claims = json.loads((report_dir / "claims.json").read_text())
    assert claims["counts"] == {"pass": 11, "fail": 0, "erratum": 0}
    summary = json.loads((exp / "summary.json").read_text())
    assert [c["name"] for c in claims["claims"]] == [c["name"] for c in summary["claims"]]
    row = claims["claims"][0]
    assert row["experiment"] == "thesis/3.2.2"
    assert {"expected", "measured", "tolerance", "status"} <= set(row)
    assert all(abs(c["measured"] - c["expected"]) <= c["tolerance"] for c in claims["claims"]
               if c["status"] == "pass")
    assert not list(report_dir.rglob("*.part*"))   # every file renamed into place


@pytest.mark.skipif(not (CHROMEDRIVER and CHROMIUM) and os.environ.get("CI") != "true",
                    reason="chromium/chromedriver not installed (scripts/setup-test.sh)")
def test_report_renders_in_headless_chromium_with_every_image_loaded(report_dir):
    with chromium() as driver:
        driver.get((report_dir / "report.html").as_uri())
        images = driver.execute_script(
            "return Array.from(document.images).map(i => [i.alt, i.complete, i.naturalWidth])")
        # the six figures of 3.2.2 and Figs. 2.2-2.3
        assert len(images) == 8
        assert all(done and width > 100 for _, done, width in images), images
        text = driver.find_element("tag name", "body").text
        assert "11 pass" in text and "0 fail" in text
        rows = driver.find_elements("css selector", "td.pass")
        assert len(rows) == 11
        shot = report_dir / "report.png"
        assert driver.save_screenshot(str(shot)) and shot.stat().st_size > 10_000
        link = driver.find_element("css selector", "a.view")   # the experiment's 3D viewer
        assert link.get_attribute("href").endswith("/3.2.2/view.html")
    assert (report_dir / "3.2.2" / "view.html").stat().st_size > 100_000
    assert (report_dir / "plotly.min.js").stat().st_size > 1_000_000


def test_bad_arguments_exit_2_and_write_nothing(tmp_path):
    out = tmp_path / "r"
    for args, message in ((["--only", "9.9"], "--only: unknown experiment(s) 9.9"),
                          (["--jobs", "0"], "--jobs: must be at least 1")):
        r = cooplift("reproduce", "--out", str(out), *args, timeout=900)
        assert r.returncode == 2 and message in r.stderr and "Traceback" not in r.stderr
    assert not out.exists()


def test_selection_names_unknown_experiments():
    assert select(None) == experiments() and "4.2.5" in experiments()
    assert select(" 4.2.5 ,3.2.2") == ["4.2.5", "3.2.2"]
    with pytest.raises(ValueError, match="unknown experiment"):
        select("4.2.5,nope")


def test_animation_has_one_frame_per_instant_and_follows_the_payload(tmp_path):
    from PIL import Image

    import cooplift as cl
    from cooplift.plot.animate import save_animation

    sc = cl.variant(cl.load_scenario("thesis/4.2.6"), {"simulation.t_final": 3.0})
    path = save_animation(cl.simulate(sc), tmp_path / "anim.gif", frames=12, fps=6)
    with Image.open(path) as im:
        assert im.n_frames == 12 and im.info["duration"] == pytest.approx(1000 / 6, abs=10)  # GIF: 10 ms units
        first, last = im.convert("RGB").tobytes(), None
        im.seek(11)
        last = im.convert("RGB").tobytes()
    assert first != last
    assert not list(tmp_path.glob("*.part*"))


def test_workers_report_progress_and_compiling_to_the_parent(tmp_path, monkeypatch):
    """With worker processes the parent still follows each experiment: fractions up to 1 from
    every worker, through a queue."""
    seen = {}
    outcomes = rp.run_all(["3.2.2", "4.1.3"], tmp_path, jobs=2,
                          on_progress=lambda name, f: seen.setdefault(name, []).append(f))
    assert [o.name for o in outcomes] == ["3.2.2", "4.1.3"]
    for name in ("3.2.2", "4.1.3"):
        fractions = [f for f in seen[name] if not isinstance(f, str) and f != rp.COMPILING]
        assert any(isinstance(f, str) and "figures" in f for f in seen[name])   # the steps after
        assert fractions and fractions[-1] == 1.0 and fractions == sorted(fractions), name


def test_the_compiling_notice_waits_for_a_slow_block():
    calls = []
    with simulate_module.compiling(lambda: calls.append("slow"), after=0.05):
        time.sleep(0.3)
    with simulate_module.compiling(lambda: calls.append("fast"), after=0.5):
        pass
    time.sleep(0.6)
    assert calls == ["slow"]
