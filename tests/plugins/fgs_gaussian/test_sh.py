"""View-dependent colour: the SH basis against scipy's spherical harmonics, a degree-3 render
against an independent evaluation rendered by the PyTorch reference rasterizer, degree 0
unchanged, and SH coefficients turned with a moved object."""

import dataclasses
import math

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from fgs_core.types import Bounds, SceneObject  # noqa: E402
from fgs_gaussian import sh  # noqa: E402
from fgs_gaussian.model import GaussianModel  # noqa: E402
from fgs_gaussian.rasterizer import CPURasterizer, PinholeView  # noqa: E402
from fgs_gaussian.reference import rasterize_reference  # noqa: E402
from fgs_gaussian.scene import GaussianScene  # noqa: E402
from fgs_gaussian.synthetic import look_at  # noqa: E402


def _scipy_basis(d: np.ndarray, degree: int) -> np.ndarray:
    """Real SH with the Condon-Shortley phase, from scipy's complex harmonics: for m < 0
    sqrt(2) Im Y_l^|m|, m = 0 Y_l^0, m > 0 sqrt(2) Re Y_l^m (polar angle from +z)."""
    from scipy.special import sph_harm_y

    theta = np.arccos(np.clip(d[:, 2], -1.0, 1.0))
    phi = np.arctan2(d[:, 1], d[:, 0])
    cols = []
    for l in range(degree + 1):
        for m in range(-l, l + 1):
            Y = sph_harm_y(l, abs(m), theta, phi)
            cols.append(math.sqrt(2) * Y.imag if m < 0 else Y.real if m == 0 else math.sqrt(2) * Y.real)
    return np.stack(cols, axis=1)


def _reference_colors(means, f_dc, f_rest, center):
    """A Gaussian at a time: direction, scipy basis, channel-major f_rest, 0.5 offset, clamp."""
    degree = sh.degree_of(f_rest.shape[1])
    k1 = (degree + 1) ** 2 - 1
    out = np.zeros((len(means), 3))
    for i in range(len(means)):
        d = means[i] - center
        b = _scipy_basis((d / np.linalg.norm(d))[None], degree)[0]
        for c in range(3):
            out[i, c] = 0.5 + b[0] * f_dc[i, c] + sum(b[1 + j] * f_rest[i, c * k1 + j] for j in range(k1))
    return np.clip(out, 0.0, 1.0)


@pytest.mark.parametrize("degree", [0, 1, 2, 3])
def test_the_basis_is_scipys_real_harmonics(degree):
    d = np.random.default_rng(degree).normal(size=(200, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    assert np.abs(sh.basis(d, degree) - _scipy_basis(d, degree)).max() < 1e-12
    assert np.allclose(sh.basis(torch.from_numpy(d), degree).numpy(), sh.basis(d, degree), atol=1e-15)


def test_the_degree_1_signs_are_the_3dgs_renderers():
    """Basis functions 1, 2, 3 are -c1 y, c1 z, -c1 x (c1 = sqrt(3 / 4 pi)), as in the files
    3DGS tools write."""
    c1 = math.sqrt(3 / (4 * math.pi))
    b = sh.basis(np.eye(3), 1)
    assert np.allclose(b[:, 1:], [[0, 0, -c1], [-c1, 0, 0], [0, c1, 0]], atol=1e-15)


def _sh_model(n=150, degree=3, seed=0):
    rng = np.random.default_rng(seed)
    q = rng.normal(size=(n, 4))
    k = sh.REST_COUNTS[degree]
    return GaussianModel(
        means=(rng.normal(size=(n, 3)) * [0.12, 0.12, 0.05]).astype(np.float32),
        quats=(q / np.linalg.norm(q, axis=1, keepdims=True)).astype(np.float32),
        log_scales=np.log(rng.uniform(0.01, 0.03, size=(n, 3))).astype(np.float32),
        opacity_logits=rng.normal(0.5, 1.0, size=n).astype(np.float32),
        f_dc=rng.normal(0, 0.5, size=(n, 3)).astype(np.float32),
        f_rest=rng.normal(0, 0.3, size=(n, k)).astype(np.float32) if k else None,
    )


def test_a_degree_3_render_matches_the_reference_within_1e_4():
    m = _sh_model()
    cam = PinholeView.from_camera(look_at("c", [0.35, -0.45, 0.3], [0.0, 0.0, 0.0], 48, 36))
    ours = m.view_colors(cam.center)
    ref = _reference_colors(m.means.astype(float), m.f_dc.astype(float), m.f_rest.astype(float), cam.center)
    assert np.abs(ours - ref).max() < 1e-6  # the colours themselves (float32)
    flat = np.clip(0.5 + sh.SH_C0 * m.f_dc, 0, 1)
    assert np.abs(ref - flat).max() > 0.2  # the view-dependent part is not negligible
    q = torch.nn.functional.normalize(torch.from_numpy(m.quats.astype(np.float64)), dim=-1)
    geo = [torch.from_numpy(m.means.astype(np.float64)), q, torch.from_numpy(m.scales.astype(np.float64)),
           torch.from_numpy(m.opacities.astype(np.float64))]
    rv, _, ra = rasterize_reference(*geo, torch.from_numpy(ref), torch.tensor(cam.viewmat), cam.fx, cam.fy, cam.cx, cam.cy,
                                    cam.width, cam.height)
    kv, _, ka = CPURasterizer().render(*[t.float() for t in geo], torch.from_numpy(ours), cam)
    assert float(ra.max()) > 0.9  # the scene covers the view
    err = (kv.double() - rv).abs().max()
    assert err < 1e-4, f"max per-pixel error {float(err):.2e}"
    # from the opposite side the colours differ: the colour depends on the view
    back = PinholeView.from_camera(look_at("b", [-0.35, 0.45, 0.3], [0.0, 0.0, 0.0], 48, 36))
    assert np.abs(m.view_colors(back.center) - ours).max() > 0.2


def test_degree_0_renders_as_before():
    """A degree-0 model's colours are the clipped DC term at every view, and a model stored at
    degree 3 with zero higher coefficients renders the same image."""
    m0 = _sh_model(degree=0)
    assert np.array_equal(m0.view_colors([1.0, 2.0, 3.0]), np.clip(0.5 + sh.SH_C0 * m0.f_dc, 0, 1).astype(np.float32))
    m3 = GaussianModel(m0.means, m0.quats, m0.log_scales, m0.opacity_logits, m0.f_dc, f_rest=np.zeros((len(m0), 45), np.float32))
    cam = look_at("c", [0.35, -0.45, 0.3], [0.0, 0.0, 0.0], 48, 36)

    def scene(m):
        return GaussianScene(m, (), SceneObject("background", "background", m.means, m.colors, np.arange(len(m))),
                             Bounds.from_points(m.means))

    a, b = scene(m0).render(cam), scene(m3).render(cam)
    assert a.rgb.std() > 1.0 and np.array_equal(a.rgb, b.rgb) and np.array_equal(a.depth, b.depth)


def test_a_moved_object_keeps_its_view_dependent_colour():
    """Rotating an object and the camera with it shows the same image: the SH turn too."""
    from scipy.spatial.transform import Rotation

    m = _sh_model(seed=2)
    n = len(m)
    m.extra = {"nx": np.tile(np.float32([1, 0, 0]), (n, 1))[:, 0].copy(), "ny": np.zeros(n, np.float32),
               "nz": np.zeros(n, np.float32), "tag": np.arange(n, dtype=np.uint8)}
    obj = SceneObject("thing_0", "thing", m.means.astype(float), m.colors, np.arange(n))
    s = GaussianScene(m, (obj,), None, Bounds.from_points(m.means))
    T = np.eye(4)
    T[:3, :3] = Rotation.from_rotvec([0.4, -0.9, 1.3]).as_matrix()
    T[:3, 3] = [0.05, -0.02, 0.03]
    moved = s.transform("thing_0", T)
    cam = look_at("c", [0.35, -0.45, 0.3], [0.0, 0.0, 0.0], 48, 36)
    cam_moved = dataclasses.replace(cam, T_world_cam=T @ np.asarray(cam.T_world_cam))
    a, b = s.render(cam), moved.render(cam_moved)
    assert a.rgb.std() > 1.0
    assert np.abs(a.rgb.astype(int) - b.rgb.astype(int)).max() <= 1
    assert not np.allclose(moved.model.f_rest, m.f_rest, atol=1e-3)  # the coefficients did turn
    nrm = np.stack([moved.model.extra[k] for k in ("nx", "ny", "nz")], axis=1)
    assert np.allclose(nrm, T[:3, 0], atol=1e-6)  # normals turn with the object
    assert np.array_equal(moved.model.extra["tag"], m.extra["tag"])  # other properties are carried


def test_sh_rotation_is_exact():
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(5)
    R = Rotation.from_rotvec([0.3, -1.2, 0.7]).as_matrix()
    d = rng.normal(size=(300, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    f_dc, f_rest = rng.normal(size=(300, 3)), rng.normal(size=(300, 45))
    assert np.abs(sh.colors(f_dc, sh.rotate_rest(f_rest, R), d) - sh.colors(f_dc, f_rest, d @ R)).max() < 1e-10
