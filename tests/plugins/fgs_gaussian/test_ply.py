"""The standard 3DGS PLY layout: export, load, files from other tools (the 3DGS trainer's
layout at SH degrees 0 and 3 with an extra property, round trips), malformed files."""

import numpy as np
import pytest

from fgs_core.geometry.ply import read_vertices
from fgs_core.types import Bounds, SceneObject
from fgs_gaussian import ply
from fgs_gaussian.model import GaussianModel
from fgs_gaussian.scene import GaussianScene
from fgs_gaussian.synthetic import default_cameras, look_at


def published(degree=3, normals=True):
    """The vertex properties of the reference 3DGS trainer's point_cloud.ply, in its order."""
    n_rest = 3 * ((degree + 1) ** 2 - 1)
    return (["x", "y", "z"] + (["nx", "ny", "nz"] if normals else []) + ["f_dc_0", "f_dc_1", "f_dc_2"]
            + [f"f_rest_{i}" for i in range(n_rest)] + ["opacity", "scale_0", "scale_1", "scale_2", "rot_0", "rot_1", "rot_2", "rot_3"])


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


def _props(path):
    head = path.read_bytes().split(b"end_header\n")[0].decode()
    return head, [line.split()[2] for line in head.splitlines() if line.startswith("property")]


def test_export_writes_the_published_layout(small_built, tmp_path):
    """A fitted scene is SH degree 0: no f_rest, and no normals unless asked for."""
    path = tmp_path / "scene.ply"
    small_built.export(str(path))
    head, props = _props(path)
    assert props == published(0, normals=False)
    assert "format binary_little_endian 1.0" in head and "property float x" in head
    assert f"element vertex {len(small_built.model)}" in head
    assert path.stat().st_size == len(head) + len("end_header\n") + 14 * 4 * len(small_built.model)
    back = ply.load(str(path))
    assert back.model.sh_degree == 0 and back.model.f_rest is None and back.model.extra == {}
    cam = default_cameras(96, 72)[0]
    # the Gaussians round-trip; the environment behind them (fgs_gaussian.environment) is not
    # part of a 3DGS file, so the fitted scene is drawn without it here
    bare = small_built.model.copy()
    bare.environment = None
    a = GaussianScene(bare, small_built.objects, small_built.background, small_built.workspace, small_built.table_height,
                      background_color=small_built.background_color).render(cam)
    b = back.render(cam)
    assert small_built.model.environment is not None
    assert np.array_equal(a.rgb, b.rgb)
    assert np.allclose(a.depth, b.depth, atol=1e-5)
    small_built.export(str(tmp_path / "normals.ply"), normals=True)
    assert _props(tmp_path / "normals.ply")[1] == published(0, normals=True)
    assert not read_vertices(tmp_path / "normals.ply").properties["nx"].any()


def _write_other_tool(path, m, ascii=False):
    """Another tool's file: a comment, properties in a different order, double precision,
    an extra property, unnormalised quaternions, SH degree 1 (9 f_rest values, zero)."""
    n = len(m)
    cols = {
        "x": m.means[:, 0], "y": m.means[:, 1], "z": m.means[:, 2],
        "opacity": m.opacity_logits, "f_dc_0": m.f_dc[:, 0], "f_dc_1": m.f_dc[:, 1], "f_dc_2": m.f_dc[:, 2],
        "scale_0": m.log_scales[:, 0], "scale_1": m.log_scales[:, 1], "scale_2": m.log_scales[:, 2],
        "rot_0": 3 * m.quats[:, 0], "rot_1": 3 * m.quats[:, 1], "rot_2": 3 * m.quats[:, 2], "rot_3": 3 * m.quats[:, 3],
        "confidence": np.linspace(0.1, 0.9, n),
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
    assert "quaternions were not unit length" in scene.model.info["notes"][0]
    assert list(scene.model.extra) == ["confidence"]
    out = tmp_path / "again.ply"
    scene.export(str(out))
    again = ply.load(str(out))
    assert np.abs(again.render(cam).rgb.astype(int) - r_file.rgb.astype(int)).max() <= 1
    assert again.model.sh_degree == 1 and np.allclose(again.model.f_rest, 0.0)
    before, after = read_vertices(path), read_vertices(out)
    assert sorted(after.properties) == sorted(before.properties)
    for name, v in before.properties.items():  # the same values: the standard ones in float32,
        assert np.array_equal(after.properties[name], v if name == "confidence" else v.astype(np.float32)), name
    assert after.types["confidence"] == "double"  # the extra one in its own type


def write_3dgs_file(path, n, degree, seed=0, extra=True):
    """A file as the 3DGS trainer writes its point_cloud.ply (binary little-endian float32, zero
    normals, channel-major f_rest, quaternions as optimised: not unit length), with two
    properties another tool added after them (a float and a uchar). Returns its records."""
    rng = np.random.default_rng(seed)
    names = published(degree)
    dtype = [(k, "<f4") for k in names] + ([("confidence", "<f4"), ("segment", "u1")] if extra else [])
    rec = np.zeros(n, dtype=dtype)
    for k in names:
        if not k.startswith("n"):
            rec[k] = rng.normal(0, 0.3, n)
    rec["x"], rec["y"], rec["z"] = rng.normal(0, 0.1, (3, n))
    for k in ("scale_0", "scale_1", "scale_2"):
        rec[k] = np.log(rng.uniform(0.002, 0.01, n))
    rec["rot_0"] += 1.0
    if extra:
        rec["confidence"] = rng.uniform(0, 1, n)
        rec["segment"] = rng.integers(0, 256, n)
    header = (f"ply\nformat binary_little_endian 1.0\nelement vertex {n}\n"
              + "".join(f"property {'uchar' if k == 'segment' else 'float'} {k}\n" for k, _ in dtype) + "end_header\n")
    path.write_bytes(header.encode() + rec.tobytes())
    return rec


@pytest.mark.parametrize("degree", [0, 3])
def test_a_3dgs_trainer_file_round_trips(tmp_path, degree):
    """45,624 Gaussians read and written again: the same size (within 1%), every property with
    the same values; the quaternions are normalised in the model, with a note."""
    n = 45624
    src, out = tmp_path / "point_cloud.ply", tmp_path / "again.ply"
    rec = write_3dgs_file(src, n, degree)
    scene = ply.load(src)
    m = scene.model
    assert m.sh_degree == degree and list(m.extra) == ["nx", "ny", "nz", "confidence", "segment"]
    assert m.extra["segment"].dtype == np.uint8
    assert np.allclose(np.linalg.norm(m.quats, axis=1), 1.0, atol=1e-6) and "not unit length" in m.info["notes"][0]
    scene.export(out)
    ratio = out.stat().st_size / src.stat().st_size
    assert abs(ratio - 1.0) < 0.01, f"size {out.stat().st_size} vs {src.stat().st_size}"
    back = read_vertices(out)
    assert list(back.properties) == list(rec.dtype.names)
    for name in rec.dtype.names:
        assert back.properties[name].dtype == rec.dtype[name] and np.array_equal(back.properties[name], rec[name]), name
    assert out.read_bytes() == src.read_bytes()  # in fact the very same file
    if degree == 0:
        assert not any(k.startswith("f_rest") for k in back.properties)


def test_a_moved_object_writes_its_new_rotation(tmp_path):
    """The file's quaternion values come back only where the rotation is unchanged."""
    src = tmp_path / "in.ply"
    rec = write_3dgs_file(src, 200, 1, extra=False)
    m = ply.load_model(src)
    obj = SceneObject("a_0", "a", m.means[:50].astype(float), m.colors[:50], np.arange(50))
    s = GaussianScene(m, (obj,), None, Bounds.from_points(m.means))
    T = np.eye(4)
    T[:3, :3] = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]
    s.transform("a_0", T).export(tmp_path / "out.ply")
    back = read_vertices(tmp_path / "out.ply").properties
    q = np.stack([back[f"rot_{i}"] for i in range(4)], axis=1)
    raw = np.stack([rec[f"rot_{i}"] for i in range(4)], axis=1)
    assert np.array_equal(q[50:], raw[50:])
    assert np.allclose(np.linalg.norm(q[:50], axis=1), 1.0, atol=1e-6) and not np.allclose(q[:50], raw[:50])


@pytest.mark.parametrize("n_rest", [1, 10, 44, 48])
def test_an_f_rest_count_of_no_sh_degree_is_refused_naming_the_counts(tmp_path, n_rest):
    names = published(0) + [f"f_rest_{i}" for i in range(n_rest)]
    header = "ply\nformat binary_little_endian 1.0\nelement vertex 2\n" + "".join(f"property float {k}\n" for k in names) + "end_header\n"
    (tmp_path / "odd.ply").write_bytes(header.encode() + np.zeros(2 * len(names), "<f4").tobytes())
    with pytest.raises(ply.PLYFormatError, match=f"odd.ply: {n_rest} f_rest properties match no SH degree .*0 for degree 0, "
                                                 "9 for degree 1, 24 for degree 2, 45 for degree 3"):
        ply.load(tmp_path / "odd.ply")


def test_f_rest_numbered_with_a_gap_is_refused(tmp_path):
    names = published(0) + [f"f_rest_{i}" for i in range(8)] + ["f_rest_9"]
    header = "ply\nformat binary_little_endian 1.0\nelement vertex 1\n" + "".join(f"property float {k}\n" for k in names) + "end_header\n"
    (tmp_path / "gap.ply").write_bytes(header.encode() + np.zeros(len(names), "<f4").tobytes())
    with pytest.raises(ply.PLYFormatError, match="must be f_rest_0 .. f_rest_8"):
        ply.load(tmp_path / "gap.ply")


def test_normals_are_written_when_the_representation_asks(small_observation, small_cfg, tmp_path):
    from fgs_gaussian.representation import GaussianRepresentation

    rep = GaussianRepresentation(**dict(small_cfg, iterations=0, ply_normals=True))
    scene = rep.build(small_observation)
    scene.export(tmp_path / "s.ply")
    assert _props(tmp_path / "s.ply")[1] == published(0, normals=True)
    scene.export(tmp_path / "t.ply", normals=False)
    assert _props(tmp_path / "t.ply")[1] == published(0, normals=False)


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
