"""``fgs view`` on a 3DGS PLY of another tool (``foreign_scene``: y-down, far from the origin,
20 cm across, SH degree 3, floaters): its SH colour against ``fgs_gaussian``'s, the up axis
and its refusals, the framing of the scene's bounds, and the page in a real headless
Chromium: framed, upright, the ball red from one side and blue from the other, and no console
error of ours (Debian's ``chromium`` driven by Playwright; skipped without them).

``FGS_VIEWER_SHOTS=DIR`` keeps the browser tests' screenshots in DIR.
"""

from __future__ import annotations

import contextlib
import os
import subprocess
import sys
import time

import numpy as np
import pytest

sys.path.insert(0, os.path.dirname(__file__))
from foreign_scene import write_foreign_scene  # noqa: E402

from fgs_viewer.data import ViewerError, from_path  # noqa: E402

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
#: what viser 1.1.1's splat mesh logs on every page with Gaussians, whatever they are (its quad's
#: 2-component "position" attribute; see docs/viewing.md): not a NaN of the scene's data
VISER_SPLAT_NAN = "computeBoundingSphere(): Computed radius is NaN"


def fgs(*args: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([os.path.join(REPO, "plugins"), REPO, os.environ.get("PYTHONPATH", "")]))
    return subprocess.run([sys.executable, "-c", "from fgs_core.app.cli import main; main()", *args], capture_output=True, text=True,
                          env=env, timeout=120)


@pytest.fixture(scope="module")
def foreign(tmp_path_factory):
    path = str(tmp_path_factory.mktemp("foreign") / "scene.ply")
    return path, write_foreign_scene(path)


# ---------------------------------------------------------------------- no browser
@pytest.mark.parametrize("degree", [1, 2, 3])
def test_the_sh_colour_is_fgs_gaussians(degree):
    pytest.importorskip("torch")
    from fgs_gaussian.sh import colors
    from fgs_viewer.sh import coefficients, view_colors

    rng = np.random.default_rng(degree)
    n, k1 = 500, (degree + 1) ** 2 - 1
    means = rng.normal(size=(n, 3))
    dc, rest = rng.normal(0, 0.5, (n, 3)), rng.normal(0, 0.3, (n, 3 * k1))
    eye = np.array([2.0, -1.0, 0.5])
    d = means - eye
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    want = np.clip(colors(dc, rest, d), 0, 1)
    got = view_colors(means, coefficients(dc, rest), eye)
    assert np.abs(got - want).max() < 1e-5


def test_a_foreign_ply_keeps_its_sh_and_its_bounds_are_the_scenes(foreign):
    from fgs_viewer.framing import frame, robust_bounds

    path, info = foreign
    view = from_path(path, up="-y")
    g = view.background
    assert view.up == "-y" and view.framed and g.sh_degree == 3 and len(g) == info["n"]
    ball = g.subset(np.arange(len(g)) == info["ball_slice"].start + 7)  # one Gaussian on the ball
    red = ball.view_colors(ball.points[0] + [0.5, 0, 0])[0]  # seen from +x
    blue = ball.view_colors(ball.points[0] - [0.5, 0, 0])[0]
    assert red[0] > 0.75 and red[2] < 0.25 and blue[2] > 0.75 and blue[0] < 0.25
    lo, hi = robust_bounds(g.points)
    assert np.all(hi - lo < 0.25) and np.all(hi - lo > 0.05)  # the 20 cm scene, not the floaters' 5 m
    cam = frame(lo, hi, "-y")
    centre = 0.5 * (lo + hi)
    assert np.allclose(cam["look_at"], centre) and np.allclose(cam["up"], [0, -1, 0])
    above = (cam["position"] - centre) @ np.array([0.0, -1.0, 0.0])
    assert above > 0 and 0.1 < np.linalg.norm(cam["position"] - centre) < 0.6
    # the project's own scenes keep the robot's table view; a PLY is framed whatever its up
    assert from_path(path).framed and from_path(path).up == "+z"


def test_the_up_axis_takes_the_six_directions_and_refuses_the_rest(foreign, tmp_path):
    from fgs_viewer.framing import UP_AXES, parse_up

    assert sorted(UP_AXES) == sorted(["+x", "-x", "+y", "-y", "+z", "-z"])
    assert parse_up("Y") == "+y" and parse_up(" -z ") == "-z"
    for bad in ("up", "+w", "xy", "", "1,0,0"):
        with pytest.raises(ViewerError, match="is not one of"):
            parse_up(bad)
    path, _ = foreign
    p = fgs("view", path, "--up=sideways", "--once")
    assert p.returncode != 0 and "Traceback" not in p.stderr
    assert p.stderr.strip().count("\n") == 0 and "--up" in p.stderr and "+x, -x, +y, -y, +z, -z" in p.stderr
    for args in (["--up=-y"], ["--up", "-y"]):
        p = fgs("view", path, *args, "--once")
        assert p.returncode == 0 and "up axis -y" in p.stdout and "SH degree 3" in p.stdout, p.stderr
    p = fgs("view", path, "--up", "-w", "--once")  # argparse's own refusal: a value it reads as an option
    assert p.returncode != 0 and "Traceback" not in p.stderr


def test_an_sh_count_of_no_degree_is_refused_naming_the_count(tmp_path):
    from fgs_core.geometry.ply import write_vertices

    n = 10
    props = {k: np.zeros(n, np.float32) for k in ("x", "y", "z", "f_dc_0", "f_dc_1", "f_dc_2")}
    props.update({f"f_rest_{i}": np.zeros(n, np.float32) for i in range(10)})
    props.update({k: np.zeros(n, np.float32) for k in ("opacity", "scale_0", "scale_1", "scale_2", "rot_1", "rot_2", "rot_3")})
    props["rot_0"] = np.ones(n, np.float32)
    path = str(tmp_path / "odd.ply")
    write_vertices(path, props)
    with pytest.raises(ViewerError, match=r"10 f_rest properties match no SH degree"):
        from_path(path)
    p = fgs("view", path, "--once")
    assert p.returncode != 0 and "10 f_rest properties" in p.stderr and "Traceback" not in p.stderr
    assert p.stderr.strip().count("\n") == 0


def test_gaussians_with_non_finite_values_are_left_out_and_said(tmp_path):
    from fgs_core.geometry.ply import read_vertices, write_vertices

    path = str(tmp_path / "scene.ply")
    write_foreign_scene(path, floaters=0)
    props = dict(read_vertices(path).properties)
    props["scale_0"] = props["scale_0"].copy()
    props["scale_0"][:3] = np.inf
    props["x"] = props["x"].copy()
    props["x"][5] = np.nan
    write_vertices(path, props)
    view = from_path(path)
    assert len(view.background) == len(props["x"]) - 4 and np.all(view.background.finite())
    assert any("4 primitives with non-finite values left out" in n for n in view.notes)


# ---------------------------------------------------------------------- in the browser
def _shot(page, name: str) -> None:
    folder = os.environ.get("FGS_VIEWER_SHOTS")
    if folder:
        os.makedirs(folder, exist_ok=True)
        page.screenshot(path=os.path.join(folder, name), timeout=240_000)


def _until(cond, what: str, timeout: float = 60.0) -> None:
    deadline = time.monotonic() + timeout
    while not cond():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.1)


def _project(cam, point) -> tuple[float, float]:
    """Where ``point`` (world) is on a client's canvas, as fractions (viser: OpenCV camera)."""
    from scipy.spatial.transform import Rotation

    w, x, y, z = cam.wxyz
    p = Rotation.from_quat([x, y, z, w]).as_matrix().T @ (np.asarray(point, float) - cam.position)
    f = 0.5 / np.tan(cam.fov / 2)
    return 0.5 + f * p[0] / p[2] / cam.aspect, 0.5 + f * p[1] / p[2]


@contextlib.contextmanager
def viewer_page(browser, viewer, view, console: list, shown_text: str):
    """``view`` shown by ``viewer`` in a new 900x640 page whose console messages go to
    ``console``; yields the page and the page's camera once ``shown_text`` is on it and the
    camera has reached the server. The page is closed after."""
    viewer.show(view)
    page = browser.new_page(viewport={"width": 900, "height": 640})
    page.on("console", lambda m: console.append((m.type, m.text)))
    try:
        page.goto(viewer.url)
        page.get_by_text(shown_text, exact=False).wait_for(timeout=120_000)
        _until(lambda: any(c.camera.update_timestamp for c in viewer.server.get_clients().values()), "the page's camera")
        yield page, next(iter(viewer.server.get_clients().values())).camera
    finally:
        page.close()


def _pixel(page, u: float, v: float) -> np.ndarray:
    """The canvas's RGB (0..255) around (u, v) (fractions), from a screenshot of it."""
    import io

    from PIL import Image

    canvas = page.locator("canvas").first
    img = np.asarray(Image.open(io.BytesIO(canvas.screenshot(timeout=240_000))).convert("RGB"), float)
    h, w = img.shape[:2]
    x, y = int(u * w), int(v * h)
    return img[max(0, y - 3): y + 4, max(0, x - 3): x + 4].reshape(-1, 3).mean(axis=0)


@pytest.mark.slow
def test_the_browser_frames_a_foreign_ply_upright_in_its_sh_colour(browser, foreign, free_port):
    pytest.importorskip("viser")
    from fgs_viewer.app import ForecastViewer
    from fgs_viewer.framing import robust_bounds

    path, info = foreign
    viewer = ForecastViewer(port=free_port())
    console: list[tuple[str, str]] = []
    try:
        view = from_path(path, up="-y")
        with viewer_page(browser, viewer, view, console, "PLY file:") as (page, cam):
            page.get_by_text("SH degree 3", exact=False).wait_for(timeout=60_000)
            # upright (the page's up is the file's -y) and framed: the scene's bounds fill much of the view
            assert np.allclose(cam.up_direction, [0, -1, 0], atol=1e-6)
            lo, hi = robust_bounds(view.background.points)
            corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
            uv = np.array([_project(cam, c) for c in corners])
            assert np.all((uv > -0.05) & (uv < 1.05)), uv  # all in view
            assert uv[:, 0].max() - uv[:, 0].min() > 0.35, uv  # and not a dot
            u, v = _project(cam, info["ball"])
            assert 0.3 < u < 0.7 and 0.2 < v < 0.8
            time.sleep(3.0)  # the splats fade in
            _shot(page, "foreign_framed.png")
            # SH colour: the ball red from +x, blue from -x, as the page draws it
            seen = {}
            for side, sign in (("plus_x", 1.0), ("minus_x", -1.0)):
                eye = info["ball"] + sign * np.array([0.25, 0.0, 0.0]) + np.array([0.0, -0.12, 0.0])
                cam.position = eye  # then look_at: viser moves look_at with the position
                cam.look_at = info["ball"]
                _until(lambda eye=eye: viewer._sh_eye is not None and np.linalg.norm(viewer._sh_eye - eye) < 0.02, f"the colours seen from {side}")
                time.sleep(2.0)  # the new colours reach the page
                u, v = _project(cam, info["ball"])
                seen[side] = _pixel(page, u, v)
                _shot(page, f"foreign_from_{side}.png")
            r, b = seen["plus_x"], seen["minus_x"]
            assert r[0] > r[2] + 60 and b[2] > b[0] + 60, seen
    finally:
        viewer.close()
    errors = [t for kind, t in console if kind == "error"]
    assert [t for t in errors if VISER_SPLAT_NAN not in t] == [], errors
