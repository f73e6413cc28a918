"""The standard 3DGS PLY layout: export, load, files from other tools, malformed files."""

import numpy as np
import pytest

from fgs_core.types import Bounds, SceneObject
from fgs_gaussian import ply
from fgs_gaussian.model import GaussianModel
from fgs_gaussian.scene import GaussianScene
from fgs_gaussian.synthetic import default_cameras, look_at

# the vertex properties of the reference 3DGS implementation, in its order
PUBLISHED = (["x", "y", "z", "nx", "ny", "nz", "f_dc_0", "f_dc_1", "f_dc_2"] + [f"f_rest_{i}" for i in range(45)]
             + ["opacity", "scale_0", "scale_1", "scale_2", "rot_0", "rot_1", "rot_2", "rot_3"])


def _random_model(n=300, seed=0):
    rng = np.random.default_rng(seed)
    q = rng.normal(size=(n, 4))
    return GaussianModel(
        means=(rng.normal(size=(n, 3)) * 0.05 + [0.5, 0.0, 0.05]).astype(np.float32),
        quats=(q / np.linalg.norm(q, axis=1, keepdims=True)).astype(np.float32),
        log_scales=np.log(rng.uniform(0.003, 0.01, size=(n, 3))).astype(np.float32),
        opacity_logits=rng.normal(1.0, 1.0, size=n).astype(np.float32),
        f_dc=rng.normal(0, 1, size=(n, 3)).astype(np.float32),
    )


def _camera():
    return look_at("c", [0.5, -0.4, 0.4], [0.5, 0.0, 0.05], 64, 48)


def test_export_writes_the_published_layout(small_built, tmp_path):
    path = tmp_path / "scene.ply"
    small_built.export(str(path))
    head = path.read_bytes().split(b"end_header\n")[0].decode()
    props = [line.split()[2] for line in head.splitlines() if line.startswith("property")]
    assert props == PUBLISHED
    assert "format binary_little_endian 1.0" in head
    assert f"element vertex {len(small_built.model)}" in head
    back = ply.load(str(path))
    cam = default_cameras(96, 72)[0]
    a, b = small_built.render(cam), back.render(cam)
    assert np.abs(a.rgb.astype(int) - b.rgb.astype(int)).max() <= 1
    assert np.allclose(a.depth, b.depth, atol=1e-5)


def _write_other_tool(path, m, ascii=False):
    """Another tool's file: a comment, properties in a different order, double precision,
    an extra property, unnormalised quaternions, SH degree 1 (9 f_rest values)."""
    n = len(m)
    cols = {
        "x": m.means[:, 0], "y": m.means[:, 1], "z": m.means[:, 2],
        "opacity": m.opacity_logits, "f_dc_0": m.f_dc[:, 0], "f_dc_1": m.f_dc[:, 1], "f_dc_2": m.f_dc[:, 2],
        "scale_0": m.log_scales[:, 0], "scale_1": m.log_scales[:, 1], "scale_2": m.log_scales[:, 2],
        "rot_0": 3 * m.quats[:, 0], "rot_1": 3 * m.quats[:, 1], "rot_2": 3 * m.quats[:, 2], "rot_3": 3 * m.quats[:, 3],
        "confidence": np.ones(n),
    }
    for i in range(9):
        cols[f"f_rest_{i}"] = np.zeros(n)
    names = list(cols)
    header = "ply\n" + ("format ascii 1.0\n" if ascii else "format binary_little_endian 1.0\n")
    header += "comment written by another splatting tool\n" + f"element vertex {n}\n"
    header += "".join(f"property double {k}\n" for k in names) + "end_header\n"
    data = np.stack([np.asarray(cols[k], dtype=np.float64) for k in names], axis=1)
    with open(path, "wb") as fh:
        fh.write(header.encode())
        if ascii:
            fh.write("\n".join(" ".join(repr(float(v)) for v in row) for row in data).encode() + b"\n")
        else:
            fh.write(data.astype("<f8").tobytes())


@pytest.mark.parametrize("ascii", [False, True])
def test_file_from_another_tool_renders_and_round_trips(tmp_path, ascii):
    m = _random_model()
    path = tmp_path / "other.ply"
    _write_other_tool(path, m, ascii=ascii)
    scene = ply.load(str(path))
    assert scene.model.f_rest.shape == (len(m), 9)
    assert np.allclose(np.linalg.norm(scene.model.quats, axis=1), 1.0, atol=1e-6)
    direct = GaussianScene(m, (), SceneObject("background", "background", m.means, m.colors, np.arange(len(m))),
                           Bounds.from_points(m.means))
    cam = _camera()
    r_file, r_direct = scene.render(cam), direct.render(cam)
    assert r_file.rgb.std() > 1.0  # something is drawn
    assert np.abs(r_file.rgb.astype(int) - r_direct.rgb.astype(int)).max() <= 1
    out = tmp_path / "again.ply"
    scene.export(str(out))
    again = ply.load(str(out))
    assert np.abs(again.render(cam).rgb.astype(int) - r_file.rgb.astype(int)).max() <= 1
    assert np.allclose(again.model.f_rest[:, :9], 0.0)


@pytest.mark.parametrize(
    "content,message",
    [
        (b"hello\n", "not a PLY file"),
        (b"ply\nformat binary_little_endian 1.0\nelement vertex 2\nproperty float x\n", "no 'end_header'"),
        (b"ply\nformat binary_little_endian 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\nend_header\n",
         "missing vertex properties"),
        (b"ply\nformat weird 1.0\nend_header\n", "unknown PLY format"),
    ],
)
def test_malformed_files_are_clear_errors(tmp_path, content, message):
    path = tmp_path / "bad.ply"
    path.write_bytes(content)
    with pytest.raises(ply.PLYFormatError, match=message):
        ply.load(str(path))


def test_truncated_file(tmp_path):
    path = tmp_path / "cut.ply"
    ply.save(path, _random_model(50))
    data = path.read_bytes()
    path.write_bytes(data[:-100])
    with pytest.raises(ply.PLYFormatError, match="truncated"):
        ply.load(str(path))
