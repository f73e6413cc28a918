"""``labeller=human_viewer``: name cleaning, clicking near the points, the timeout, the
conformance suite, and a person naming three synthetic instances in a real headless Chromium
(Debian's ``chromium`` driven by Playwright; skipped without them, like test_browser.py)."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from fgs_core.testing.frames import make_observation, true_instances
from fgs_core.testing.suites import LabellerSuite

pytest.importorskip("viser")

VOCAB = ["apple", "bowl", "sponge"]


@pytest.fixture(scope="module")
def scene():
    obs = make_observation(with_detections=False)[0]
    return obs, true_instances(obs)


@pytest.fixture
def closing():
    yield
    from fgs_viewer.select import close_live_viewers

    close_live_viewers()


# ---------------------------------------------------------------------- no browser
def test_names_are_cleaned_and_empty_ones_refused():
    from fgs_viewer.naming import clean_name, clean_vocabulary

    assert clean_name("  Red   Mug\t") == "red mug"
    assert clean_name("SPONGE") == "sponge"
    for bad in ("", "   ", "\n\t", None, "object_3", " Object_12 "):
        with pytest.raises(ValueError):
            clean_name(bad)
    assert clean_name("object_holder") == "object_holder"
    assert clean_vocabulary(["Apple", "apple ", "", "big  bowl", "object_0", "sponge"]) == ["apple", "big bowl", "sponge"]
    assert clean_vocabulary(["a", "b", "c"], limit=2) == ["a", "b"]


def test_a_click_ray_picks_the_nearest_instance_it_passes(scene):
    from fgs_viewer.naming import pick_instance

    _, inst = scene
    for k, target in enumerate(inst):
        c = target.points.mean(axis=0)
        top = target.points[np.argmax(target.points[:, 2])]
        origin = top + np.array([0.0, 0.0, 0.5])
        assert pick_instance(inst, origin, top - origin) == k
    assert pick_instance(inst, (0.0, 0.0, 1.0), (0.0, 0.0, 1.0)) is None  # looking away
    assert pick_instance(inst, (5.0, 5.0, 1.0), (0.0, 0.0, -1.0)) is None  # far from everything
    assert pick_instance(inst, c, (0.0, 0.0, 0.0)) is None


def test_the_config_is_registered_and_checked():
    from fgs_core.errors import ConfigError
    from fgs_core.registry import ComponentRegistry
    from fgs_viewer.config import ViewerLabellerConfig, ViewerSettings
    from fgs_viewer.naming import ViewerLabeller
    from fgs_viewer.plugin import fgs_register_components

    reg = ComponentRegistry()
    fgs_register_components(reg)
    assert reg.get("labeller", "human_viewer").config_class is ViewerLabellerConfig
    assert ("viewer", "default", ViewerSettings) in [(g, n, c) for g, n, c, _ in reg.settings()]
    cfg = ViewerLabellerConfig()
    assert cfg._target_ == "fgs_viewer.naming.ViewerLabeller" and cfg.timeout_s == 0.0 and cfg.port == 8080
    with pytest.raises(ConfigError):
        ViewerLabeller(timeout_s=-1)
    assert ViewerLabeller().label(None, [], VOCAB) == []  # nothing to name: no viewer started


def test_after_the_timeout_everything_stays_unnamed(scene, closing, free_port):
    from fgs_viewer.naming import ViewerLabeller
    from fgs_viewer.select import _viewers

    obs, inst = scene
    port = free_port()
    lab = ViewerLabeller(port=port, timeout_s=0.3)
    t0 = time.monotonic()
    assert lab.label(obs, inst, VOCAB) == [{}, {}, {}]
    assert lab.timed_out and time.monotonic() - t0 < 10
    viewer = _viewers[("127.0.0.1", port)]
    assert lab.viewer is viewer  # the process's live viewer, for a later selector=human_viewer


def test_names_given_before_the_timeout_are_kept(scene, closing, free_port):
    from fgs_viewer.naming import ViewerLabeller

    obs, inst = scene
    lab = ViewerLabeller(port=free_port(), timeout_s=1.5)
    out: dict = {}
    th = threading.Thread(target=lambda: out.setdefault("names", lab.label(obs, inst, VOCAB)), daemon=True)
    th.start()
    deadline = time.monotonic() + 20
    while getattr(lab, "_decide", None) is None or lab._session is None:
        assert time.monotonic() < deadline
        time.sleep(0.05)
    lab._select(1)
    lab._decide("bowl")  # what a vocabulary button does
    th.join(20)
    assert out["names"] == [{}, {"bowl": 1.0}, {}] and lab.timed_out


class TestConformance(LabellerSuite):
    @pytest.fixture
    def component(self, closing, free_port):
        from fgs_viewer.naming import ViewerLabeller

        return ViewerLabeller(port=free_port(), timeout_s=0.2)


# ---------------------------------------------------------------------- in the browser
def _control(page, label: str):
    """The input or select of the GUI row labelled ``label`` (viser's <label for> does not name
    the input's id, so get_by_label finds nothing)."""
    return page.locator(f"xpath=//label[normalize-space()='{label}']/ancestor::div[contains(@class,'mantine-Flex-root')][1]"
                        "//*[self::input or self::select]").first


def _screen_fraction(viewer, point) -> tuple[float, float]:
    """Where ``point`` (world) appears on the browser's canvas, as fractions of its width and
    height, from the connected client's camera (viser: OpenCV convention, vertical fov)."""
    from scipy.spatial.transform import Rotation

    _until(lambda: any(c.camera.update_timestamp for c in viewer.server.get_clients().values()), "the client's camera")
    cam = next(c.camera for c in viewer.server.get_clients().values() if c.camera.update_timestamp)
    w, x, y, z = cam.wxyz
    R = Rotation.from_quat([x, y, z, w]).as_matrix()  # R_world_camera
    p = R.T @ (np.asarray(point, float) - cam.position)
    f = 0.5 / np.tan(cam.fov / 2)  # in canvas heights
    return 0.5 + f * p[0] / p[2] / cam.aspect, 0.5 + f * p[1] / p[2]


def _until(cond, what: str, timeout: float = 20.0) -> None:
    deadline = time.monotonic() + timeout
    while not cond():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.05)


@pytest.mark.slow
def test_a_person_names_two_objects_and_skips_one_in_the_browser(browser, scene, closing, free_port):
    from fgs_viewer.naming import ViewerLabeller

    obs, inst = scene
    # without the grey scene points: software WebGL draws them slowly (30 s more on a loaded machine)
    lab = ViewerLabeller(port=free_port(), timeout_s=120, show_scene=False)
    out: dict = {}
    th = threading.Thread(target=lambda: out.setdefault("names", lab.label(obs, inst, ["bowl", "Apple", "sponge"])), daemon=True)
    th.start()
    _until(lambda: getattr(lab, "_decide", None) is not None, "the naming page")
    s = lab._session
    page = browser.new_page(viewport={"width": 1280, "height": 900})
    try:
        page.goto(lab.viewer.url)
        page.get_by_text("3 objects found.").wait_for(timeout=60_000)
        words = page.get_by_role("button", name="apple", exact=True)
        words.wait_for(timeout=30_000)
        # the vocabulary's words as buttons, in its order (cleaned)
        for w in ("bowl", "apple", "sponge"):
            assert page.get_by_role("button", name=w, exact=True).count() == 1
        # a click near object_2's points in the 3D view chooses it
        sponge = inst[2].points
        u, v = _screen_fraction(lab.viewer, sponge[np.argmax(sponge[:, 2])] * 0.5 + sponge.mean(axis=0) * 0.5)
        canvas = page.locator("canvas").first.bounding_box()
        page.mouse.click(canvas["x"] + u * canvas["width"], canvas["y"] + v * canvas["height"])
        _until(lambda: s.current == 2, "object_2 chosen by a click on its points")
        # its label in the 3D view marks it (redrawn just after the choice, in the server's thread)
        _until(lambda: lab._labels[2].text == "▶ object_2", "object_2's label marked as chosen")
        choose = _control(page, "object")  # back to object_0 with the dropdown
        if choose.evaluate("e => e.tagName") == "SELECT":
            choose.select_option("object_0")
        else:
            choose.click()
            page.get_by_role("option", name="object_0", exact=True).click()
        _until(lambda: s.current == 0, "object_0 chosen in the dropdown")
        words.click()
        _until(lambda: s.names[0] == "apple" and s.current == 1, "apple for object_0, then object_1 offered")
        page.get_by_role("button", name="Skip (leave unnamed)").click()
        _until(lambda: s.decided[1] and s.current == 2, "object_1 skipped, then object_2 offered")
        box = _control(page, "other name")
        box.fill("  Blue   DISH ")
        _until(lambda: lab._text.value == "  Blue   DISH ", "the typed name on the server")
        page.get_by_role("button", name="Use this name").click()
        _until(lambda: s.names[2] == "blue dish", "the typed name for object_2")
        _until(lambda: _control(page, "other name").input_value() == "", "the text box cleared")
        page.locator("li", has_text="blue dish").wait_for(timeout=10_000)  # the panel's list
        _until(lambda: lab._labels[2].text.endswith("object_2: blue dish") and lab._labels[0].text == "object_0: apple",
               "the 3D labels show the names")
        page.get_by_role("button", name="Done naming").click()
        th.join(20)
    finally:
        page.close()
    assert out.get("names") == [{"apple": 1.0}, {}, {"blue dish": 1.0}]
    assert not lab.timed_out


def test_labeller_human_viewer_composes_with_detector_geometric():
    """fgs run env=recorded observation=CAPTURE detector=geometric labeller=human_viewer"""
    from hydra import compose, initialize_config_module
    from hydra.core.global_hydra import GlobalHydra

    from fgs_core.app.pipeline import instantiate_component
    from fgs_core.registry import build_plugin_system, register_configs
    from fgs_viewer.naming import ViewerLabeller

    register_configs(build_plugin_system(extra_modules=["fgs_recorded.plugin", "fgs_viewer.plugin"]))
    GlobalHydra.instance().clear()
    try:
        with initialize_config_module(config_module="fgs_conf", version_base="1.3"):
            cfg = compose("config", overrides=["env=recorded", "observation=CAPTURE", "detector=geometric", "labeller=human_viewer",
                                               "labeller.port=8123", "labeller.timeout_s=30"])
    finally:
        GlobalHydra.instance().clear()
    lab = instantiate_component(cfg, "labeller")
    assert isinstance(lab, ViewerLabeller) and (lab.port, lab.timeout_s) == (8123, 30.0)
    detector = instantiate_component(cfg, "detector", labeller=lab)
    assert detector.labeller is lab


def test_the_geometric_detector_takes_the_names(scene, closing, free_port):
    from fgs_detectors.geometric import GeometricDetector
    from fgs_viewer.naming import ViewerLabeller

    obs, _ = scene
    lab = ViewerLabeller(port=free_port(), timeout_s=60, show_scene=False)
    det = GeometricDetector(labeller=lab)

    def person():
        _until(lambda: getattr(lab, "_decide", None) is not None and lab._session is not None and not lab._session.done.is_set(),
               "the naming page", 60)
        lab._select(1)
        lab._decide("bowl")
        lab._session.done.set()  # what Done naming does

    th = threading.Thread(target=person, daemon=True)
    th.start()
    out = det.detect(obs, VOCAB)
    th.join(10)
    labels = sorted({d.label for f in out.frames for d in f.detections})
    n = len(det.last_segmentation.instances)
    assert "bowl" in labels and len(labels) == n
    # the others keep the number the page showed them with
    assert sorted(lab for lab in labels if lab != "bowl") == [f"object_{k}" for k in range(n) if k != 1]


@pytest.mark.slow
def test_a_person_adds_a_missed_object_with_a_box_in_the_browser(browser, scene, closing, free_port):
    """The apple was never an instance: a shift-drag box over its points, *Add as a new object*,
    then its name: a new instance of the apple's whole surface above the table, named."""
    from fgs_core.geometry.points import backproject
    from fgs_viewer.naming import ViewerLabeller

    obs, inst = scene
    missed = inst[0]  # the apple
    table = [backproject(f.depth, f.camera)[0] for f in obs.frames]
    table = np.concatenate(table)
    table = table[table[:, 2] < 0.003][::7]  # the table's points, thinned
    free = np.concatenate([missed.points, table])
    colours = np.concatenate([missed.colors, np.full((len(table), 3), 0.5)])
    lab = ViewerLabeller(port=free_port(), timeout_s=120, show_scene=False)
    out: dict = {}
    th = threading.Thread(target=lambda: out.setdefault("names", lab.name(inst[1:], VOCAB, background=None, editable=True,
                                                                         selectable=(free, colours), table_height=0.0)), daemon=True)
    th.start()
    _until(lambda: getattr(lab, "_add_boxed", None) is not None and lab._session is not None, "the naming page")
    s = lab._session
    page = browser.new_page(viewport={"width": 1280, "height": 900})
    try:
        page.goto(lab.viewer.url)
        page.get_by_text("2 objects found.").wait_for(timeout=60_000)
        page.get_by_role("button", name="Add as a new object").wait_for(timeout=30_000)
        # a small box over the apple's top, drawn with shift held
        top = missed.points[missed.points[:, 2] > missed.points[:, 2].max() - 0.01].mean(axis=0)
        u, v = _screen_fraction(lab.viewer, top)
        canvas = page.locator("canvas").first.bounding_box()
        x, y = canvas["x"] + u * canvas["width"], canvas["y"] + v * canvas["height"]
        page.keyboard.down("Shift")
        page.mouse.move(x - 8, y - 8)
        page.mouse.down()
        page.mouse.move(x, y, steps=4)
        page.mouse.move(x + 8, y + 8, steps=4)
        page.mouse.up()
        page.keyboard.up("Shift")
        _until(lambda: lab._box_text.content.startswith("Box:") and not lab._box_text.content.startswith("Box: 0 "),
               "the page counting the free points in the box")
        page.get_by_text(lab._box_text.content.split(",")[0], exact=False).wait_for(timeout=20_000)  # and saying so
        page.get_by_role("button", name="Add as a new object").click()
        _until(lambda: len(s.ids) == 3 and s.current == 2, "the added instance, chosen")
        page.get_by_role("button", name="apple", exact=True).click()
        _until(lambda: s.names[2] == "apple", "the added instance named")
        page.get_by_role("button", name="Done naming").click()
        th.join(20)
    finally:
        page.close()
    added = s.points[2]
    assert s.ids[2] == "added_0" and s.carve[2] is not None
    # grown from the box to the apple's whole surface above the table, and nothing of the table
    assert len(added) > 0.8 * np.sum(missed.points[:, 2] > 0.006) and added[:, 2].min() > 0.006
    assert np.linalg.norm(added.mean(axis=0)[:2] - missed.points.mean(axis=0)[:2]) < 0.01
    assert out["names"] == [{}, {}]  # the given instances stay unnamed


def test_a_split_and_a_merge_on_the_page_go_into_the_names_file_and_the_rerun_applies_them(closing, free_port, tmp_path):
    """No browser: the page's own handlers. The detector gave the apple and the sponge as one
    instance and the bowl in two; the person splits the sponge off with a box and merges the
    bowl's pieces; the names file's entries, applied to that detector's observation, give the
    three objects their own masks."""
    import dataclasses

    from scipy.spatial.transform import Rotation

    from fgs_core.app.names_file import apply_edits, apply_names, read_names_file, write_names
    from fgs_core.types import Detection, ObjectInstance
    from fgs_viewer.app import session_entries
    from fgs_viewer.naming import ViewerLabeller

    obs0, truth = make_observation(with_detections=False)
    inst = true_instances(obs0, truth)
    apple, bowl, sponge = inst
    half = bowl.points[:, 0] < np.median(bowl.points[:, 0])
    page_inst = [ObjectInstance(0, (), np.concatenate([apple.points, sponge.points]), np.concatenate([apple.colors, sponge.colors])),
                 ObjectInstance(1, (), bowl.points[half], bowl.colors[half]), ObjectInstance(2, (), bowl.points[~half], bowl.colors[~half])]
    ids = ["object_0", "object_1", "object_2"]
    lab = ViewerLabeller(port=free_port(), timeout_s=60, show_scene=False)
    th = threading.Thread(target=lambda: lab.name(page_inst, VOCAB, ids=ids, editable=True, selectable=(np.zeros((0, 3)), np.zeros((0, 3)))),
                          daemon=True)
    th.start()
    _until(lambda: getattr(lab, "_split_boxed", None) is not None and lab._session is not None, "the naming page")
    s = lab._session
    x, y, z, w = Rotation.from_matrix(np.array([[1.0, 0, 0], [0, -1, 0], [0, 0, -1]])).as_quat()
    centre = sponge.points.mean(axis=0)
    lab._select(0)
    lab._on_box(centre + [0, 0, 0.5], (w, x, y, z), 0.6, 1.0, (0.2, 0.2), (0.8, 0.8))  # +-9 cm around the sponge, from above
    k = lab._split_boxed()
    assert k == 3 and s.ids[3] == "split_0" and s.source[3] == "object_0"
    lab._decide("sponge")
    lab._select(0)
    lab._decide("apple")
    lab._select(1)
    assert lab._merge_into("object_2") and s.gone[2]
    lab._decide("bowl")
    s.done.set()
    th.join(20)
    names, added, merged = session_entries(s, [{"id": i, "label": i} for i in ids])
    assert [(e.id, e.name) for e in names] == [("object_0", "apple")]
    assert [(a.id, a.name, a.source) for a in added] == [("split_0", "sponge", "object_0")]
    assert [(m.ids, m.name) for m in merged] == [(("object_1", "object_2"), "bowl")]
    path = write_names(str(tmp_path / "names.json"), names, added=added, merged=merged)
    doc = read_names_file(path)
    # the observation as that detector left it
    frames = []
    for f, t in zip(obs0.frames, truth):
        bowl_px = t == 1
        cols = np.nonzero(bowl_px.any(axis=0))[0]
        left = np.zeros_like(bowl_px)
        left[:, : (cols.min() + cols.max()) // 2 if len(cols) else 0] = True
        dets = [Detection((t == 0) | (t == 2), "object_0", 0.5, 0), Detection(bowl_px & left, "object_1", 0.5, 1),
                Detection(bowl_px & ~left, "object_2", 0.5, 2)]
        frames.append(dataclasses.replace(f, detections=tuple(d for d in dets if d.mask.any())))
    obs = dataclasses.replace(obs0, frames=tuple(frames))
    out, rec = apply_edits(obs, doc.added, doc.merged)
    out, named = apply_names(out, doc.names)
    assert named["unmatched"] == [] and rec["added"][0]["took_from"] == ["object_0"]
    for f, t in zip(out.frames, truth):
        by = {d.label: np.asarray(d.mask, bool) for d in f.detections}
        assert sorted(by) == ["apple", "bowl", "sponge"]
        for name, k in (("apple", 0), ("bowl", 1), ("sponge", 2)):
            iou = (by[name] & (t == k)).sum() / max((by[name] | (t == k)).sum(), 1)
            assert iou > 0.8, (f.camera.name, name, iou)
