"""fgs_core.ply: the one PLY vertex reader (binary either endian, ascii, comments kept, the
errors name the file and the problem)."""

from __future__ import annotations

import numpy as np
import pytest

from fgs_core.ply import PlyError, read_vertices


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
