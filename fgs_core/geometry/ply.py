"""Reading and writing the vertex element of a PLY file (numpy only).

One reader and one writer for every PLY the project meets: the point cloud's ``scene.ply``,
the 3D Gaussian splatting layout (``fgs_gaussian.ply``) and files of other tools.
``read_vertices`` returns the first element, which must be ``vertex`` with scalar properties,
as name -> array in the file's order, with the header's comments. ascii, binary little and
big endian; any scalar type. Elements after the vertex element (faces, say) are not read.
``write_vertices`` writes name -> array as one binary ``vertex`` element, each property in
the PLY type of its array's dtype, so that what was read writes back unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

__all__ = ["PlyError", "PlyVertices", "read_vertices", "write_vertices", "PLY_TYPES", "ply_type"]

#: PLY scalar type names -> numpy type codes (without byte order)
PLY_TYPES = {
    "char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1", "short": "i2", "int16": "i2",
    "ushort": "u2", "uint16": "u2", "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
    "float": "f4", "float32": "f4", "double": "f8", "float64": "f8",
}

#: numpy type codes -> the PLY type name ``write_vertices`` writes
_NAMES = {"i1": "char", "u1": "uchar", "i2": "short", "u2": "ushort", "i4": "int", "u4": "uint", "f4": "float", "f8": "double"}


class PlyError(ValueError):
    """A PLY file that cannot be read; the message names the file and the problem."""


@dataclass
class PlyVertices:
    """The vertex element of a PLY file: ``properties`` name -> (N,) array in the file's
    order (the declared type for binary files, float64 for ascii), its ``types`` (PLY type
    names), the header's ``comments`` and the ``format``."""

    properties: dict[str, np.ndarray]
    types: dict[str, str]
    comments: list[str] = field(default_factory=list)
    format: str = "binary_little_endian"

    def __len__(self) -> int:
        return len(next(iter(self.properties.values()))) if self.properties else 0

    def declared(self, name: str) -> np.ndarray:
        """Property ``name`` in its declared type (ascii values are read as float64)."""
        return np.asarray(self.properties[name]).astype(PLY_TYPES[self.types[name]], copy=False)


def _header(fh, path) -> tuple[str, list[tuple[str, int, list[tuple[str, str]]]], list[str]]:
    first = fh.readline()
    if first.strip() != b"ply":
        raise PlyError(f"{path}: not a PLY file (the first line is {first[:20]!r}, expected 'ply')")
    fmt = None
    elements: list[tuple[str, int, list[tuple[str, str]]]] = []
    comments: list[str] = []
    while True:
        line = fh.readline()
        if not line:
            raise PlyError(f"{path}: the header has no 'end_header' line")
        text = line.decode("ascii", errors="replace").strip()
        parts = text.split()
        if not parts or parts[0] == "obj_info":
            continue
        if parts[0] == "comment":
            comments.append(text[len("comment"):].strip())
            continue
        if parts[0] == "end_header":
            break
        if parts[0] == "format":
            if len(parts) < 2 or parts[1] not in ("ascii", "binary_little_endian", "binary_big_endian"):
                raise PlyError(f"{path}: unknown PLY format line {text!r}")
            fmt = parts[1]
        elif parts[0] == "element":
            if len(parts) != 3 or not parts[2].isdigit():
                raise PlyError(f"{path}: malformed element line {text!r}")
            elements.append((parts[1], int(parts[2]), []))
        elif parts[0] == "property":
            if not elements:
                raise PlyError(f"{path}: a property comes before any element")
            if len(parts) >= 2 and parts[1] == "list":
                if elements[-1][0] == "vertex":
                    raise PlyError(f"{path}: list properties in the vertex element are not supported")
                elements[-1][2].append((parts[-1], "list"))
                continue
            if len(parts) != 3 or parts[1] not in PLY_TYPES:
                raise PlyError(f"{path}: malformed property line {text!r}")
            elements[-1][2].append((parts[2], parts[1]))
        else:
            raise PlyError(f"{path}: unexpected header line {text!r}")
    if fmt is None:
        raise PlyError(f"{path}: the header has no format line")
    return fmt, elements, comments


def read_vertices(path, require: Sequence[str] = (), kind: str = "") -> PlyVertices:
    """The vertex element of the PLY file at ``path``; ``PlyError`` when the file is not a PLY
    file, its header is malformed, its first element is not ``vertex``, it lacks a property
    named in ``require`` (the message says it is not ``kind``, e.g. "a 3D Gaussian splatting
    file") or it is truncated; ``FileNotFoundError`` when there is no file."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such file")
    with open(path, "rb") as fh:
        fmt, elements, comments = _header(fh, path)
        if not elements or elements[0][0] != "vertex":
            raise PlyError(f"{path}: the first element must be 'vertex' (found {[e[0] for e in elements]})")
        _, n, props = elements[0]
        names = [p[0] for p in props]
        types = dict(props)
        missing = [r for r in require if r not in types]
        if missing:
            raise PlyError(f"{path}: " + (f"not {kind}: " if kind else "") + f"missing vertex properties {missing}")
        if fmt == "ascii":
            rows = []
            for i in range(n):
                vals = fh.readline().split()
                if len(vals) != len(props):
                    raise PlyError(f"{path}: vertex {i} has {len(vals)} values, the header declares {len(props)}")
                rows.append([float(v) for v in vals])
            table = np.array(rows, dtype=np.float64).reshape(n, len(props))
            arrays = {name: table[:, j].copy() for j, name in enumerate(names)}
        else:
            order = "<" if fmt == "binary_little_endian" else ">"
            dtype = np.dtype([(name, order + PLY_TYPES[t]) for name, t in props])
            raw = fh.read(dtype.itemsize * n)
            if len(raw) < dtype.itemsize * n:
                raise PlyError(f"{path}: truncated: {n} vertices declared, {len(raw) // max(dtype.itemsize, 1)} present")
            rec = np.frombuffer(raw, dtype=dtype, count=n)
            arrays = {name: np.array(rec[name]) for name in names}
    return PlyVertices(properties=arrays, types=types, comments=comments, format=fmt)


def ply_type(dtype) -> str:
    """The PLY type name of a numpy dtype (``float`` for float32, ``uchar`` for uint8, ...);
    ``PlyError`` for a dtype PLY has no scalar type for (int64, bool, ...)."""
    dt = np.dtype(dtype)
    code = f"{dt.kind}{dt.itemsize}"
    if code not in _NAMES:
        raise PlyError(f"PLY has no scalar type for {dt} (use one of int8/16/32, uint8/16/32, float32, float64)")
    return _NAMES[code]


def write_vertices(path, properties: Mapping[str, np.ndarray], comments: Sequence[str] = (),
                   byte_order: str = "<") -> None:
    """Write ``properties`` (name -> (N,) array, in this order) as the ``vertex`` element of a
    binary PLY file at ``path`` (``byte_order`` "<" little endian, ">" big endian), each in
    the PLY type of its dtype (``ply_type``), the ``comments`` in the header. ``PlyError``
    when the arrays differ in length, are not 1-D, or have a dtype PLY cannot store."""
    if byte_order not in ("<", ">"):
        raise PlyError(f"byte_order must be '<' (little endian) or '>' (big endian), got {byte_order!r}")
    cols = {name: np.asarray(a) for name, a in properties.items()}
    n = len(next(iter(cols.values()))) if cols else 0
    for name, a in cols.items():
        if a.ndim != 1 or len(a) != n:
            raise PlyError(f"{path}: property {name!r} has shape {a.shape}, expected ({n},) like the first property")
        if not name or not name.isascii() or any(c.isspace() for c in name):
            raise PlyError(f"{path}: property name {name!r} must be non-empty ascii without white space")
    for c in comments:
        if not str(c).isascii() or "\n" in str(c) or "\r" in str(c):
            raise PlyError(f"{path}: header comment {c!r} must be one line of ascii")
    types = {name: ply_type(a.dtype) for name, a in cols.items()}
    rec = np.empty(n, dtype=[(name, byte_order + PLY_TYPES[t]) for name, t in types.items()])
    for name, a in cols.items():
        rec[name] = a
    fmt = "binary_little_endian" if byte_order == "<" else "binary_big_endian"
    header = f"ply\nformat {fmt} 1.0\n" + "".join(f"comment {c}\n" for c in comments) + f"element vertex {n}\n"
    header += "".join(f"property {t} {name}\n" for name, t in types.items()) + "end_header\n"
    with open(Path(path), "wb") as fh:
        fh.write(header.encode("ascii"))
        fh.write(rec.tobytes())
