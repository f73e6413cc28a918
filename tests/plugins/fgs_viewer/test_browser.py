"""The viewer in a real headless Chromium (Debian's ``chromium``, driven by Playwright):
the page loads, shows the candidates, and a click selects one, also inside a whole run.

Skipped when Playwright or the chromium binary is missing (``apt-get install chromium``,
``pip install playwright``; Playwright's own browser downloads are never used).
"""

from __future__ import annotations

import os
import shutil
import sys
import threading

import pytest

pytest.importorskip("viser")
sync_api = pytest.importorskip("playwright.sync_api")

CHROMIUM = os.environ.get("FGS_CHROMIUM") or shutil.which("chromium") or shutil.which("chromium-browser")
pytestmark = pytest.mark.skipif(not CHROMIUM, reason="no chromium binary (apt-get install chromium)")

sys.path.insert(0, os.path.dirname(__file__))
from test_viewer import make_forecast  # noqa: E402

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
SAMPLE = os.path.join(REPO, "docs", "examples", "sample_capture")


def _wait_for_viewer(port: int, timeout: float = 60.0):
    """The process's live viewer on ``port`` once the selector has started it."""
    import time

    from fgs_viewer.select import _viewers

    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        v = _viewers.get(("127.0.0.1", port))
        if v is not None:
            return v
        time.sleep(0.1)
    raise AssertionError(f"no viewer on port {port} after {timeout} s")


def _choose(browser, url: str, n_candidates: int, n_offered: int, pick: int):
    page = browser.new_page(viewport={"width": 1280, "height": 900})
    try:
        page.goto(url)
        page.get_by_text(f"{n_candidates} candidates", exact=True).wait_for(timeout=60_000)
        buttons = page.get_by_role("button", name="Choose candidate")
        buttons.first.wait_for(timeout=30_000)
        assert buttons.count() == n_offered
        target = page.get_by_role("button", name=f"Choose candidate {pick} ")
        target.click()
    finally:
        page.close()


@pytest.mark.slow
def test_page_shows_the_candidates_and_a_click_selects_one(browser, free_port):
    from fgs_viewer.select import ViewerSelector, close_live_viewers

    scene, task, fc = make_forecast(6)
    port = free_port()
    sel = ViewerSelector(port=port, top=6, show_infeasible=True, timeout_s=120)
    out: dict = {}
    th = threading.Thread(target=lambda: out.setdefault("index", sel.select(fc, {"scene": scene, "task": task})), daemon=True)
    th.start()
    try:
        viewer = _wait_for_viewer(port)
        pick = fc.ranking[2]  # not the best: a click must override the ranking
        _choose(browser, viewer.url, 6, 6, pick)
        th.join(30)
        assert out.get("index") == pick and not sel.timed_out
    finally:
        close_live_viewers()


@pytest.mark.slow
def test_the_terminal_selector_takes_the_click_through_its_callback(browser, free_port):
    """selector=human selector.callback=fgs_viewer.select:choose_in_viewer"""
    from omegaconf import OmegaConf

    from fgs_selectors.human import HumanSelector
    from fgs_viewer.select import close_live_viewers

    scene, task, fc = make_forecast(5)
    port = free_port()
    sel = HumanSelector(callback="fgs_viewer.select:choose_in_viewer")
    ctx = {"scene": scene, "task": task, "config": OmegaConf.create({"viewer": {"port": port, "top": 3}})}
    out: dict = {}
    th = threading.Thread(target=lambda: out.setdefault("index", sel.select(fc, ctx)), daemon=True)
    th.start()
    try:
        viewer = _wait_for_viewer(port)
        pick = fc.feasible_ranking[1]
        _choose(browser, viewer.url, 5, 3, pick)
        th.join(30)
        assert out.get("index") == pick
    finally:
        close_live_viewers()


@pytest.mark.slow
def test_a_run_continues_with_the_clicked_candidate(browser, tmp_path, free_port):
    """fgs run env=recorded selector=human_viewer: the pipeline plans the clicked candidate."""
    pytest.importorskip("open3d")
    pytest.importorskip("placo")
    from hydra import compose, initialize_config_module
    from hydra.core.global_hydra import GlobalHydra

    from fgs_core.app.pipeline import build_components, run_episode
    from fgs_core.registry import build_plugin_system, register_configs
    from fgs_viewer.select import close_live_viewers

    system = build_plugin_system(extra_modules=["fgs_recorded.plugin", "fgs_viewer.plugin"])
    register_configs(system)
    port = free_port()
    GlobalHydra.instance().clear()
    with initialize_config_module(config_module="fgs_conf", version_base="1.3"):
        cfg = compose("config", overrides=[
            "env=recorded", f"+observation={SAMPLE}", "selector=human_viewer", f"selector.port={port}",
            "selector.top=4", "selector.timeout_s=180", "save_images=false", "num_candidates=32", "representation=pointcloud",
        ])
    GlobalHydra.instance().clear()
    comps = build_components(cfg)
    out: dict = {}
    th = threading.Thread(target=lambda: out.setdefault("result", run_episode(cfg, comps, 0, str(tmp_path), system=system)), daemon=True)
    th.start()
    try:
        viewer = _wait_for_viewer(port, timeout=240)
        import time

        deadline = time.monotonic() + 120
        while viewer._view is None or not viewer._choice_buttons:
            assert time.monotonic() < deadline, "the viewer never offered candidates"
            time.sleep(0.2)
        offered = [c["index"] for c in viewer._view.ranked() if c["feasible"]][:4]
        pick = offered[min(2, len(offered) - 1)]
        _choose(browser, viewer.url, 32, len(offered), pick)
        th.join(240)
        result = out["result"]
        assert result.plan_attempts and result.plan_attempts[0]["candidate"] == pick
        import json

        saved = json.loads((tmp_path / "episode.json").read_text())
        assert saved["plan_attempts"][0]["candidate"] == pick
        if saved["plan"]["status"] == "ok" and saved["plan"]["candidate_index"] == pick:
            assert saved["selected"] == pick
    finally:
        comps.close()
        close_live_viewers()


@pytest.mark.slow
def test_fgs_view_serves_a_capture_folder_to_the_browser(browser, free_port):
    """fgs view docs/examples/sample_capture: the page says what it shows and draws its cameras."""
    import subprocess
    import time

    port = free_port()
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([os.path.join(REPO, "plugins"), REPO, os.environ.get("PYTHONPATH", "")]))
    proc = subprocess.Popen([sys.executable, "-c", "from fgs_core.app.cli import main; main()", "view", SAMPLE, "--port", str(port)],
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        line, deadline = "", time.monotonic() + 120
        while "viewer at" not in line:
            assert time.monotonic() < deadline and proc.poll() is None, line
            line = proc.stdout.readline()
        page = browser.new_page(viewport={"width": 1280, "height": 900})
        try:
            page.goto(f"http://127.0.0.1:{port}")
            page.get_by_text("Capture folder:", exact=False).wait_for(timeout=60_000)
            page.get_by_text("3 cameras (cam0 320x240, cam1 320x240, cam2 320x240)", exact=False).wait_for(timeout=30_000)
        finally:
            page.close()
    finally:
        proc.terminate()
        proc.wait(30)
