"""The compiled CPU rasterizer against the PyTorch reference, and the reference against a
plain per-pixel loop."""

import math

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from fgs_gaussian.rasterizer import CPURasterizer, PinholeView, gsplat_available, make_rasterizer  # noqa: E402
from fgs_gaussian.reference import ALPHA_MAX, ALPHA_MIN, T_MIN, project, rasterize_reference  # noqa: E402


def _random_scene(n, channels=4, seed=0, spread=0.15, dtype=torch.float64):
    g = torch.Generator().manual_seed(seed)
    means = torch.randn(n, 3, generator=g, dtype=dtype) * spread + torch.tensor([0.0, 0.0, 1.0], dtype=dtype)
    quats = torch.nn.functional.normalize(torch.randn(n, 4, generator=g, dtype=dtype), dim=-1)
    scales = torch.rand(n, 3, generator=g, dtype=dtype) * 0.05 + 0.01
    opac = torch.rand(n, generator=g, dtype=dtype) * 0.8 + 0.1
    vals = torch.rand(n, channels, generator=g, dtype=dtype)
    return [means, quats, scales, opac, vals]


def _camera(width=37, height=29, angle=0.2):
    R = np.array([[np.cos(angle), 0, np.sin(angle)], [0, 1, 0], [-np.sin(angle), 0, np.cos(angle)]])
    vm = np.eye(4)
    vm[:3, :3] = R
    vm[:3, 3] = [0.05, -0.02, 0.1]
    return PinholeView(vm, 40.0, 42.0, 18.3, 14.1, width, height)


def _ref(params, cam):
    return rasterize_reference(*params, torch.tensor(cam.viewmat), cam.fx, cam.fy, cam.cx, cam.cy, cam.width, cam.height)


@pytest.fixture(scope="module")
def rasterizer():
    return CPURasterizer()


def test_reference_matches_a_per_pixel_loop():
    """Brute force: for every pixel, sort the Gaussians by depth and composite in a loop."""
    params = _random_scene(6, channels=2, seed=3, spread=0.08)
    cam = _camera(9, 7)
    v, d, a = _ref(params, cam)
    mean2d, conic, z, visible, _ = project(*params[:3], torch.tensor(cam.viewmat), cam.fx, cam.fy, cam.cx, cam.cy, 9, 7)
    order = sorted(range(6), key=lambda i: float(z[i]))
    for y in range(7):
        for x in range(9):
            T, acc, dep = 1.0, np.zeros(2), 0.0
            for i in order:
                if not visible[i]:
                    continue
                dx, dy = x - float(mean2d[i, 0]), y - float(mean2d[i, 1])
                ca, cb, cc = (float(c) for c in conic[i])
                power = -0.5 * (ca * dx * dx + cc * dy * dy) - cb * dx * dy
                al = min(ALPHA_MAX, float(params[3][i]) * math.exp(power))
                if power > 0 or al < ALPHA_MIN:
                    continue
                if T * (1 - al) < T_MIN:
                    break
                acc += params[4][i].numpy() * al * T
                dep += float(z[i]) * al * T
                T *= 1 - al
            assert np.allclose(v[y, x].numpy(), acc, atol=1e-9)
            assert abs(float(d[y, x]) - dep) < 1e-9
            assert abs(float(a[y, x]) - (1 - T)) < 1e-9


def test_single_gaussian_has_the_ewa_footprint():
    """An isotropic Gaussian of std s at depth z facing the camera: a 2D Gaussian of std f s / z
    (plus the 0.3 px^2 dilation) centred on its projection."""
    means = torch.tensor([[0.0, 0.0, 2.0]], dtype=torch.float64)
    params = [means, torch.tensor([[1.0, 0, 0, 0]], dtype=torch.float64), torch.full((1, 3), 0.02, dtype=torch.float64),
              torch.tensor([0.8], dtype=torch.float64), torch.ones(1, 1, dtype=torch.float64)]
    cam = PinholeView(np.eye(4), 100.0, 100.0, 10.0, 8.0, 21, 17)
    v, d, a = _ref(params, cam)
    var = (100.0 * 0.02 / 2.0) ** 2 + 0.3
    ys, xs = np.mgrid[0:17, 0:21]
    expect = 0.8 * np.exp(-0.5 * ((xs - 10.0) ** 2 + (ys - 8.0) ** 2) / var)
    expect[expect < ALPHA_MIN] = 0
    assert np.allclose(a.numpy(), expect, atol=1e-9)
    assert np.allclose(d.numpy(), 2.0 * expect, atol=1e-9)


@pytest.mark.parametrize("seed,size", [(0, (37, 29)), (1, (16, 16)), (2, (50, 9))])
def test_kernel_matches_reference_forward_and_gradients(rasterizer, seed, size):
    params = _random_scene(60, channels=5, seed=seed)
    # a few Gaussians behind the camera, near the image border and far outside it
    params[0][0] = torch.tensor([0.0, 0.0, -0.5], dtype=torch.float64)
    params[0][1] = torch.tensor([1.2, 0.1, 1.0], dtype=torch.float64)
    params[0][2] = torch.tensor([-0.4, 0.5, 0.9], dtype=torch.float64)
    _matches_the_reference(rasterizer, params, _camera(*size), torch.Generator().manual_seed(seed + 10))


def _matches_the_reference(rasterizer, params, cam, g, slot=0):
    """The kernel's image, depth and alpha, and its gradients of a random linear loss of them,
    against the float64 reference; returns the reference's alpha."""
    ref = [p.clone().requires_grad_(True) for p in params]
    rv, rd, ra = _ref(ref, cam)
    gv, gd, ga = (torch.randn(t.shape, generator=g, dtype=torch.float64) for t in (rv, rd, ra))
    ((rv * gv).sum() + (rd * gd).sum() + (ra * ga).sum()).backward()
    ker = [p.float().clone().requires_grad_(True) for p in params]
    kv, kd, ka = rasterizer.render(*ker, cam, slot=slot)
    assert torch.allclose(kv.double(), rv, atol=2e-5)
    assert torch.allclose(kd.double(), rd, atol=2e-5)
    assert torch.allclose(ka.double(), ra, atol=2e-5)
    ((kv * gv.float()).sum() + (kd * gd.float()).sum() + (ka * ga.float()).sum()).backward()
    for name, pk, pr in zip(["means", "quats", "scales", "opacities", "values"], ker, ref):
        scale = float(pr.grad.abs().max()) + 1e-6
        err = float((pk.grad.double() - pr.grad).abs().max())
        assert err <= 2e-4 * scale + 1e-5, f"{name}: max error {err} vs gradient scale {scale}"
    return ra.detach()


def test_long_thin_tilted_gaussians_lose_no_pixel_to_the_tile_cut(rasterizer):
    """Needles and flat discs across many tiles: the kernel bins each into the tiles and rows
    its ellipse reaches, not its bounding box; the image and the gradients still match the
    reference, which has no tiles."""
    n = 40
    g = torch.Generator().manual_seed(7)
    means = torch.randn(n, 3, generator=g, dtype=torch.float64) * 0.12 + torch.tensor([0.0, 0.0, 1.0], dtype=torch.float64)
    quats = torch.nn.functional.normalize(torch.randn(n, 4, generator=g, dtype=torch.float64), dim=-1)
    scales = torch.rand(n, 3, generator=g, dtype=torch.float64) * 0.004 + 0.001
    scales[torch.arange(n), torch.randint(0, 3, (n,), generator=g)] = 0.06 + 0.1 * torch.rand(n, generator=g, dtype=torch.float64)
    opac = torch.rand(n, generator=g, dtype=torch.float64) * 0.8 + 0.19
    vals = torch.rand(n, 3, generator=g, dtype=torch.float64)
    params = [means, quats, scales, opac, vals]
    cam = PinholeView(np.eye(4), 150.0, 150.0, 47.5, 39.5, 96, 80)
    alpha = _matches_the_reference(rasterizer, params, cam, g, slot="needles")
    assert float((alpha > 0.5).float().mean()) > 0.1  # the needles cover a good part of the image


def test_kernel_buffers_are_reused_across_sizes(rasterizer):
    """The same view slot renders scenes of different sizes and channel counts correctly."""
    for n, ch, size in [(80, 3, (40, 30)), (10, 1, (17, 33)), (80, 3, (40, 30))]:
        params = _random_scene(n, channels=ch, seed=n + ch)
        cam = _camera(*size)
        rv, rd, ra = _ref(params, cam)
        kv, kd, ka = rasterizer.render(*[p.float() for p in params], cam, slot="reuse")
        assert kv.shape == (size[1], size[0], ch)
        assert torch.allclose(kv.double(), rv, atol=2e-5) and torch.allclose(ka.double(), ra, atol=2e-5)


def test_empty_and_invisible_scenes(rasterizer):
    params = _random_scene(5, channels=3)
    params[0][:, 2] = -1.0  # all behind the camera
    kv, kd, ka = rasterizer.render(*[p.float() for p in params], _camera())
    assert float(ka.abs().max()) == 0.0 and float(kv.abs().max()) == 0.0
    assert rasterizer.stats()[0] == 0


def test_unknown_backend_is_a_clear_error():
    with pytest.raises(ValueError, match="valid: 'cpu', 'gsplat'"):
        make_rasterizer("opengl")


@pytest.mark.gpu
@pytest.mark.skipif(not gsplat_available(), reason="needs CUDA and gsplat")
def test_gsplat_backend_matches_cpu(rasterizer):  # pragma: no cover - needs a GPU
    params = [p.float() for p in _random_scene(200, channels=3, seed=5)]
    cam = _camera(64, 48)
    kv, kd, ka = rasterizer.render(*params, cam)
    gv, gd, ga = make_rasterizer("gsplat").render(*params, cam)
    assert torch.allclose(kv, gv, atol=2e-2) and torch.allclose(ka, ga, atol=2e-2)


def _view(h, w, g):
    from fgs_gaussian.fit import _View

    depth = torch.rand(h, w, generator=g) + 0.5
    mask = torch.rand(h, w, generator=g) > 0.3
    return _View(cam=None, rgb=torch.rand(h, w, 3, generator=g), depth=torch.where(mask, depth, 0.0), mask=mask,
                 nvalid=int(mask.sum()))


@pytest.mark.parametrize("size", [(21, 30), (64, 80)])
@pytest.mark.parametrize("with_depth", [True, False])
def test_the_view_loss_kernel_matches_the_reference_and_its_gradients(size, with_depth):
    """The fused kernel (image over the background, photometric loss, masked L1 of the rendered
    depth against the alpha-weighted reference) against the same loss in float64 torch, value
    and gradients of values, depth and alpha."""
    from fgs_gaussian.fit import _ViewLoss
    from fgs_gaussian.reference import photometric_loss_reference

    h, w = size
    g = torch.Generator().manual_seed(4)
    view = _view(h, w, g)
    bg = torch.tensor([0.2, 0.5, 0.7])
    vals = torch.rand(h, w, 3, generator=g, dtype=torch.float64, requires_grad=True)
    dep = (torch.rand(h, w, generator=g, dtype=torch.float64) + 0.5).requires_grad_(True)
    alp = torch.rand(h, w, generator=g, dtype=torch.float64, requires_grad=True)
    rgb = vals + (1 - alp)[..., None] * bg.double()
    ref = photometric_loss_reference(rgb, view.rgb.double(), 0.3)
    if with_depth:
        ref = ref + 0.7 * ((dep - alp * view.depth.double()).abs() * view.mask).sum() / view.nvalid  # against the alpha-weighted reference
    ref.backward()
    ins = [t.detach().float().requires_grad_(True) for t in (vals, dep, alp)]
    out = _ViewLoss.make()(*ins, view, bg, 0.3, 0.7 if with_depth else None)
    (out * 2.0).backward()  # the incoming gradient scales all three
    assert abs(float(out.detach()) - float(ref.detach())) < 1e-5
    for mine, theirs in zip(ins, (vals, dep, alp)):
        expected = torch.zeros_like(theirs) if theirs.grad is None else 2.0 * theirs.grad  # no depth term: no depth gradient
        assert torch.allclose(mine.grad.double(), expected, atol=1e-7)


def test_the_view_loss_does_not_depend_on_the_thread_count():
    from fgs_gaussian import _ext

    ext = _ext.load()
    g = torch.Generator().manual_seed(5)
    view = _view(97, 131, g)
    vals, dep, alp = torch.rand(97, 131, 3, generator=g), torch.rand(97, 131, generator=g) + 0.5, torch.rand(97, 131, generator=g)
    stats = ext.photometric_reference(view.rgb)
    args = (vals, dep, alp, torch.tensor([0.1, 0.2, 0.3]), stats, 0.2, view.depth, view.mask.float(), 1.0, float(view.nvalid))
    before = torch.get_num_threads()
    try:
        torch.set_num_threads(1)
        one = ext.view_loss(*args)
        torch.set_num_threads(2)
        two = ext.view_loss(*args)
    finally:
        torch.set_num_threads(before)
    for a, b in zip(one, two):
        assert torch.equal(a, b)


def test_the_build_folder_is_keyed_by_the_source_and_the_flags(tmp_path, monkeypatch):
    from fgs_gaussian import _ext

    monkeypatch.setenv("TORCH_EXTENSIONS_DIR", str(tmp_path))
    src = tmp_path / "kernel.cpp"
    src.write_text("int f() { return 1; }\n")
    a = _ext.versioned_build_dir("2.5.1+cpu", ["-O3"], src)
    assert a.parent == tmp_path and a.name.startswith("torch-2.5.1+cpu-py")
    assert _ext.versioned_build_dir("2.5.1+cpu", ["-O3"], src) == a  # stable
    assert _ext.versioned_build_dir("2.5.1+cpu", ["-O3", "-march=native"], src) != a
    assert _ext.versioned_build_dir("2.6.0+cpu", ["-O3"], src) != a
    src.write_text("int f() { return 2; }\n")  # another version of the kernel: another folder
    assert _ext.versioned_build_dir("2.5.1+cpu", ["-O3"], src) != a
    monkeypatch.setenv("FGS_GS_NATIVE", "0")
    assert "-march=native" not in _ext.compile_flags()


def test_the_build_folder_is_keyed_by_what_the_build_file_records(tmp_path, monkeypatch):
    """Another checkout (the source's path), another venv (its interpreter and torch) or another
    compiler writes another build.ninja, which torch would rebuild over this one's."""
    from fgs_gaussian import _ext

    monkeypatch.setenv("TORCH_EXTENSIONS_DIR", str(tmp_path))
    (tmp_path / "one").mkdir()
    (tmp_path / "two").mkdir()
    one, two = tmp_path / "one" / "k.cpp", tmp_path / "two" / "k.cpp"
    one.write_text("int f() { return 1; }\n")
    two.write_text("int f() { return 1; }\n")
    base = _ext.build_inputs(one, torch_dir="/venv-a/torch", interpreter="/venv-a/bin/python")
    a = _ext.versioned_build_dir("2.5.1+cpu", ["-O3"], one, base)
    assert _ext.versioned_build_dir("2.5.1+cpu", ["-O3"], two, _ext.build_inputs(two, "/venv-a/torch", "/venv-a/bin/python")) != a
    for key, value in (("torch", "/venv-b/torch"), ("interpreter", "/venv-b/bin/python"), ("cxx", "clang++"), ("python_include", "/other")):
        assert _ext.versioned_build_dir("2.5.1+cpu", ["-O3"], one, {**base, key: value}) != a, key
    assert _ext.versioned_build_dir("2.5.1+cpu", ["-O3"], one, dict(base)) == a


_PROBE = """#include <Python.h>
static PyObject *answer(PyObject *, PyObject *) { return PyLong_FromLong(42); }
static PyMethodDef methods[] = {{"answer", answer, METH_NOARGS, "42"}, {nullptr, nullptr, 0, nullptr}};
static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "fgs_probe_ext", nullptr, -1, methods};
PyMODINIT_FUNC PyInit_fgs_probe_ext(void) { return PyModule_Create(&module); }
"""


def test_two_checkouts_in_turn_build_once_each(tmp_path):
    """Two copies of one source (two clones), each loaded in a fresh process three times in
    turn through the loader the rasterizer uses: one compile per copy, none after (read from
    ninja's build log, which gains a line per target built)."""
    import os
    import subprocess
    import sys

    env = {**os.environ, "TORCH_EXTENSIONS_DIR": str(tmp_path / "cache")}
    sources = []
    for clone in ("clone_a", "clone_b"):
        (tmp_path / clone).mkdir()
        sources.append(tmp_path / clone / "probe.cpp")
        sources[-1].write_text(_PROBE)
    code = "import sys; from pathlib import Path; from fgs_gaussian import _ext; print(_ext.compile_extension('fgs_probe_ext', Path(sys.argv[1]), ['-O1']).answer())"

    def builds() -> dict[str, int]:
        return {p.parent.name: sum(1 for line in p.read_text().splitlines() if not line.startswith("#"))
                for p in (tmp_path / "cache").glob("*/.ninja_log")}

    seen = []
    for _ in range(3):
        for src in sources:
            out = subprocess.run([sys.executable, "-c", code, str(src)], env=env, capture_output=True, text=True, timeout=300)
            assert out.returncode == 0 and out.stdout.strip() == "42", out.stderr[-2000:]
        seen.append(builds())
    assert len(seen[0]) == 2  # one folder per clone
    assert seen[0] == seen[1] == seen[2]  # nothing built again after the first round
    assert all(n == 2 for n in seen[0].values())  # the object and the module, once each
