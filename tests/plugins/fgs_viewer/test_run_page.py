"""A real run in the browser (headless Chromium, Debian's ``chromium`` driven by Playwright;
skipped without them): ``fgs view RUN_DIR`` opens on the table with no console error, and
``fgs view RUN_DIR --name --all`` takes a click on an object, a name and *Done naming*, then
says on the page what it saved and the command that reruns with it.

``FGS_VIEWER_SHOTS=DIR`` keeps the screenshots in DIR.
"""

from __future__ import annotations

import os
import shutil
import sys
import threading
import time

import numpy as np
import pytest

pytest.importorskip("viser")
sys.path.insert(0, os.path.dirname(__file__))
from test_foreign import VISER_SPLAT_NAN, _project, _shot, _until, viewer_page  # noqa: E402


def _settled_camera(viewer, quiet_s: float = 1.5, timeout: float = 120.0):
    """The page's camera once it has stopped moving (the page moves it to the initial camera
    after it connects)."""
    _until(lambda: any(c.camera.update_timestamp for c in viewer.server.get_clients().values()), "the page's camera", timeout)
    cam = next(iter(viewer.server.get_clients().values())).camera
    deadline = time.monotonic() + timeout
    last, since = cam.update_timestamp, time.monotonic()
    while time.monotonic() - since < quiet_s:
        assert time.monotonic() < deadline, "the page's camera never settled"
        time.sleep(0.1)
        if cam.update_timestamp != last:
            last, since = cam.update_timestamp, time.monotonic()
    return cam


@pytest.mark.slow
def test_a_run_directory_in_the_browser_has_no_console_error(browser, real_run, free_port):
    from fgs_viewer.app import ForecastViewer
    from fgs_viewer.data import from_path

    viewer = ForecastViewer(port=free_port())
    console: list[tuple[str, str]] = []
    try:
        view = from_path(real_run["run_dir"])
        assert not view.framed  # the robot's table view
        with viewer_page(browser, viewer, view, console, "12 candidates") as (page, cam):
            obj = next(iter(view.objects.values())).points.mean(axis=0)
            u, v = _project(cam, obj)
            assert 0.0 < u < 1.0 and 0.0 < v < 1.0  # the objects on the table are in view
            time.sleep(2.0)
            _shot(page, "run_page.png")
    finally:
        viewer.close()
    errors = [t for kind, t in console if kind == "error"]
    assert errors == [] and not any(VISER_SPLAT_NAN in t for _, t in console), errors


@pytest.mark.slow
def test_naming_a_run_in_the_browser_ends_with_what_was_saved_and_the_rerun(browser, real_run, free_port, tmp_path):
    import json

    from fgs_viewer.app import name_run_dir
    from fgs_viewer.naming import ViewerLabeller
    from fgs_viewer.select import close_live_viewers

    run = str(tmp_path / "run")
    shutil.copytree(real_run["run_dir"], run)
    ep = json.loads(open(os.path.join(run, "episode.json")).read())
    objects = ep["scene"]["objects"]
    lab = ViewerLabeller(port=free_port(), timeout_s=240, show_scene=False)
    printed: list[str] = []

    class Out:
        def write(self, text):
            printed.append(text)

        def flush(self):
            pass

    result: dict = {}
    th = threading.Thread(target=lambda: result.setdefault("path", name_run_dir(run, labeller=lab, out=Out(), all_objects=True)),
                          daemon=True)
    th.start()
    console: list[tuple[str, str]] = []
    try:
        _until(lambda: getattr(lab, "_clicked", None) is not None and lab._session is not None, "the naming page", 120)
        s = lab._session
        page = browser.new_page(viewport={"width": 1100, "height": 800})
        page.on("console", lambda m: console.append((m.type, m.text)))
        try:
            page.goto(lab.viewer.url)
            page.get_by_text(f"{len(objects)} objects found.", exact=False).wait_for(timeout=120_000)
            cam = _settled_camera(lab.viewer)
            # click the middle of the last object's top in the 3D view
            k = len(objects) - 1
            pts = s.points[k]
            top = pts[pts[:, 2] > np.percentile(pts[:, 2], 80)].mean(axis=0)
            u, v = _project(cam, top)
            canvas = page.locator("canvas").first.bounding_box()
            page.mouse.click(canvas["x"] + u * canvas["width"], canvas["y"] + v * canvas["height"])
            _until(lambda: s.current == k, f"{s.ids[k]} chosen by a click on its points (the page: {lab._message.content!r})")
            page.get_by_text(f"Picked {s.ids[k]}", exact=False).wait_for(timeout=30_000)
            box = page.get_by_label("other name")
            box.fill("Test Object")
            _until(lambda: lab._text.value == "Test Object", "the typed name on the server")
            page.get_by_role("button", name="Use this name").click()
            _until(lambda: s.names[k] == "test object", "the name given")
            _until(lambda: f"{s.ids[k]} (test object)" in list(lab._choose.options), "the dropdown naming it")
            _shot(page, "naming_named.png")
            page.get_by_role("button", name="Done naming").click()
            th.join(60)
            page.get_by_text("Rerun with these names", exact=False).wait_for(timeout=30_000)
            page.get_by_text("detection.names=", exact=False).wait_for(timeout=10_000)
            page.get_by_text("Names saved", exact=False).wait_for(timeout=10_000)  # the panel's header
            _shot(page, "naming_saved.png")
        finally:
            close_live_viewers()
            time.sleep(1.0)
            _shot(page, "naming_after_stop.png")  # what stays on the page once the viewer has gone
            page.close()
    finally:
        close_live_viewers()
    assert result.get("path") == os.path.join(run, "names.json")
    text = "".join(printed)
    assert "rerun with these names" in text and f"detection.names={result['path']}" in text
    assert [t for kind, t in console if kind == "error"] == []
