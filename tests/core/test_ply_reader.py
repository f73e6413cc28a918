"""fgs_core.geometry.ply: the one PLY vertex reader (binary either endian, ascii, comments kept, the
errors name the file and the problem) and its writer (what was read writes back the same)."""

from __future__ import annotations

import numpy as np
import pytest

from fgs_core.geometry.ply import PlyError, ply_type, read_vertices, write_vertices


def _binary(path, order="<", comment="made by a test"):
    rec = np.zeros(3, dtype=[("x", order + "f4"), ("y", order + "f4"), ("z", order + "f4"), ("red", "u1"), ("id", order + "i4")])
    rec["x"], rec["y"], rec["z"], rec["red"], rec["id"] = [0.5, -1.0, 2.0], [1, 2, 3], [4, 5, 6], [0, 128, 255], [7, -8, 9]
    fmt = "binary_little_endian" if order == "<" else "binary_big_endian"
    header = (f"ply\nformat {fmt} 1.0\ncomment {comment}\nelement vertex 3\nproperty float x\nproperty float y\n"
              "property float z\nproperty uchar red\nproperty int id\nelement face 0\nproperty list uchar int vertex_indices\nend_header\n")
    path.write_bytes(header.encode() + rec.tobytes())
    return rec


@pytest.mark.parametrize("order", ["<", ">"])
def test_binary_files_of_either_byte_order_read_back_exactly(tmp_path, order):
    rec = _binary(tmp_path / "a.ply", order)
    ply = read_vertices(tmp_path / "a.ply")
    assert list(ply.properties) == ["x", "y", "z", "red", "id"] and len(ply) == 3
    for name in ply.properties:
        assert np.array_equal(ply.properties[name], rec[name])
    assert ply.types["red"] == "uchar" and ply.comments == ["made by a test"]


def test_ascii_files_read_as_float64(tmp_path):
    (tmp_path / "a.ply").write_text("ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty uchar c\nend_header\n0.25 3\n-1 255\n")
    ply = read_vertices(tmp_path / "a.ply")
    assert ply.format == "ascii" and ply.properties["x"].tolist() == [0.25, -1.0] and ply.properties["c"].tolist() == [3.0, 255.0]


@pytest.mark.parametrize(
    "content,message",
    [
        (b"hello\n", "not a PLY file"),
        (b"ply\nformat binary_little_endian 1.0\nelement vertex 2\nproperty float x\n", "no 'end_header'"),
        (b"ply\nformat binary_little_endian 1.0\nelement vertex 2\nproperty float x\nend_header\n\x00\x00", "truncated"),
        (b"ply\nformat binary_little_endian 1.0\nelement vertex 1\nproperty list uchar int i\nend_header\n", "list properties"),
        (b"ply\nformat binary_little_endian 1.0\nelement face 1\nproperty float x\nend_header\n", "first element must be 'vertex'"),
        (b"ply\nformat weird 1.0\nend_header\n", "unknown PLY format"),
        (b"ply\nformat binary_little_endian 1.0\nelement vertex 1\nproperty float x\nend_header\n\x00\x00\x00\x00", "not a test file: missing vertex properties \\['y'\\]"),
    ],
)
def test_malformed_files_are_one_clear_error_naming_the_file(tmp_path, content, message):
    path = tmp_path / "bad.ply"
    path.write_bytes(content)
    with pytest.raises(PlyError, match=message) as info:
        read_vertices(path, require=["x", "y"] if "missing" in message else (), kind="a test file")
    assert "bad.ply" in str(info.value)
    with pytest.raises(FileNotFoundError):
        read_vertices(tmp_path / "none.ply")


@pytest.mark.parametrize("order", ["<", ">"])
def test_what_is_read_writes_back_byte_for_byte(tmp_path, order):
    """Every scalar type, either byte order: read, written, the same bytes (faces aside)."""
    rng = np.random.default_rng(0)
    types = {"a": "i1", "b": "u1", "c": "i2", "d": "u2", "e": "i4", "f": "u4", "g": "f4", "h": "f8"}
    rec = np.zeros(17, dtype=[(k, ("" if t[1] == "1" else order) + t) for k, t in types.items()])
    for k, t in types.items():
        rec[k] = rng.normal(0, 100, 17) if t[0] == "f" else rng.integers(np.iinfo(t).min, np.iinfo(t).max, 17, endpoint=True)
    fmt = "binary_little_endian" if order == "<" else "binary_big_endian"
    names = {"i1": "char", "u1": "uchar", "i2": "short", "u2": "ushort", "i4": "int", "u4": "uint", "f4": "float", "f8": "double"}
    header = f"ply\nformat {fmt} 1.0\ncomment one\nelement vertex 17\n" + "".join(
        f"property {names[t]} {k}\n" for k, t in types.items()) + "end_header\n"
    (tmp_path / "a.ply").write_bytes(header.encode() + rec.tobytes())
    ply = read_vertices(tmp_path / "a.ply")
    write_vertices(tmp_path / "b.ply", {k: ply.declared(k) for k in ply.properties}, comments=ply.comments, byte_order=order)
    assert (tmp_path / "b.ply").read_bytes() == (tmp_path / "a.ply").read_bytes()


def test_ascii_values_write_back_in_their_declared_type(tmp_path):
    (tmp_path / "a.ply").write_text("ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty uchar c\nend_header\n0.25 3\n-1 255\n")
    ply = read_vertices(tmp_path / "a.ply")
    write_vertices(tmp_path / "b.ply", {k: ply.declared(k) for k in ply.properties})
    back = read_vertices(tmp_path / "b.ply")
    assert back.types == {"x": "float", "c": "uchar"} and back.properties["c"].tolist() == [3, 255]


@pytest.mark.parametrize(
    "props,comments,message",
    [
        ({"x": np.zeros(3, np.int64)}, (), "no scalar type for int64"),
        ({"x": np.zeros(3, np.float32), "y": np.zeros(2, np.float32)}, (), "'y' has shape \\(2,\\), expected \\(3,\\)"),
        ({"x": np.zeros((3, 2), np.float32)}, (), "'x' has shape \\(3, 2\\)"),
        ({"a b": np.zeros(3, np.float32)}, (), "without white space"),
        ({"x": np.zeros(3, np.float32)}, ("two\nlines",), "one line of ascii"),
    ],
)
def test_what_ply_cannot_hold_is_a_clear_error(tmp_path, props, comments, message):
    with pytest.raises(PlyError, match=message):
        write_vertices(tmp_path / "c.ply", props, comments=comments)
    assert not (tmp_path / "c.ply").exists()
    assert ply_type(np.float32) == "float" and ply_type(np.uint8) == "uchar"
