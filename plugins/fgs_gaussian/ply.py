"""The standard 3D Gaussian splatting PLY layout, written and read.

One ``vertex`` element, binary little-endian float32 properties in this order:
``x y z nx ny nz f_dc_0 f_dc_1 f_dc_2 f_rest_0 .. f_rest_44 opacity scale_0 scale_1 scale_2
rot_0 rot_1 rot_2 rot_3``, where ``opacity`` is a logit, ``scale_*`` are natural logs of the
standard deviations (metres) and ``rot_*`` a quaternion (w, x, y, z), not necessarily unit.
``f_rest`` are ordered channel-major as the reference implementation writes them.

``load`` reads files of other 3DGS tools too: any property order, extra properties ignored,
``f_rest`` of any degree (or none), ascii or binary (little or big endian), float or double.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from fgs_gaussian.model import GaussianModel

REQUIRED = ["x", "y", "z", "f_dc_0", "f_dc_1", "f_dc_2", "opacity", "scale_0", "scale_1", "scale_2",
            "rot_0", "rot_1", "rot_2", "rot_3"]
N_REST = 45  # degree-3 spherical harmonics, 15 coefficients x 3 channels

_PLY_TYPES = {
    "char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1", "short": "i2", "int16": "i2",
    "ushort": "u2", "uint16": "u2", "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
    "float": "f4", "float32": "f4", "double": "f8", "float64": "f8",
}


class PLYFormatError(ValueError):
    """A PLY file is not a readable 3DGS file; the message names the file and the problem."""


def field_names(n_rest: int = N_REST) -> list[str]:
    return (["x", "y", "z", "nx", "ny", "nz", "f_dc_0", "f_dc_1", "f_dc_2"] + [f"f_rest_{i}" for i in range(n_rest)]
            + ["opacity", "scale_0", "scale_1", "scale_2", "rot_0", "rot_1", "rot_2", "rot_3"])


def save(path, model: GaussianModel) -> None:
    """Write ``model`` to ``path`` in the standard layout (45 ``f_rest`` values, zero when the
    model has none)."""
    n = len(model)
    rest = np.zeros((n, N_REST), dtype=np.float32)
    if model.f_rest is not None and np.asarray(model.f_rest).size:
        fr = np.asarray(model.f_rest, dtype=np.float32)
        rest[:, : min(N_REST, fr.shape[1])] = fr[:, :N_REST]
    cols = [np.asarray(model.means, np.float32), np.zeros((n, 3), np.float32), np.asarray(model.f_dc, np.float32), rest,
            np.asarray(model.opacity_logits, np.float32).reshape(n, 1), np.asarray(model.log_scales, np.float32),
            np.asarray(model.quats, np.float32)]
    data = np.ascontiguousarray(np.concatenate(cols, axis=1), dtype="<f4")
    names = field_names()
    header = "ply\nformat binary_little_endian 1.0\n" + f"element vertex {n}\n"
    header += "".join(f"property float {name}\n" for name in names) + "end_header\n"
    path = Path(path)
    with open(path, "wb") as fh:
        fh.write(header.encode("ascii"))
        fh.write(data.tobytes())


def _parse_header(fh, path):
    first = fh.readline()
    if first.strip() != b"ply":
        raise PLYFormatError(f"{path}: not a PLY file (the first line is {first[:20]!r}, expected 'ply')")
    fmt = None
    elements: list[tuple[str, int, list[tuple[str, str]]]] = []
    while True:
        line = fh.readline()
        if not line:
            raise PLYFormatError(f"{path}: the header has no 'end_header' line")
        parts = line.decode("ascii", errors="replace").split()
        if not parts or parts[0] in ("comment", "obj_info"):
            continue
        if parts[0] == "end_header":
            break
        if parts[0] == "format":
            if len(parts) < 2 or parts[1] not in ("ascii", "binary_little_endian", "binary_big_endian"):
                raise PLYFormatError(f"{path}: unknown PLY format line {line.strip()!r}")
            fmt = parts[1]
        elif parts[0] == "element":
            if len(parts) != 3 or not parts[2].isdigit():
                raise PLYFormatError(f"{path}: malformed element line {line.strip()!r}")
            elements.append((parts[1], int(parts[2]), []))
        elif parts[0] == "property":
            if not elements:
                raise PLYFormatError(f"{path}: a property comes before any element")
            if parts[1] == "list":
                if elements[-1][0] == "vertex":
                    raise PLYFormatError(f"{path}: list properties in the vertex element are not supported")
                elements[-1][2].append((parts[-1], "list"))
                continue
            if len(parts) != 3 or parts[1] not in _PLY_TYPES:
                raise PLYFormatError(f"{path}: malformed property line {line.strip()!r}")
            elements[-1][2].append((parts[2], _PLY_TYPES[parts[1]]))
        else:
            raise PLYFormatError(f"{path}: unexpected header line {line.strip()!r}")
    if fmt is None:
        raise PLYFormatError(f"{path}: the header has no format line")
    return fmt, elements


def load_model(path) -> GaussianModel:
    """Read a 3DGS PLY file into a ``GaussianModel``; ``PLYFormatError`` when it is malformed."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such file")
    with open(path, "rb") as fh:
        fmt, elements = _parse_header(fh, path)
        if not elements or elements[0][0] != "vertex":
            raise PLYFormatError(f"{path}: the first element must be 'vertex' (found {[e[0] for e in elements]})")
        _, n, props = elements[0]
        names = [p[0] for p in props]
        missing = [r for r in REQUIRED if r not in names]
        if missing:
            raise PLYFormatError(f"{path}: not a 3D Gaussian splatting file: missing vertex properties {missing}")
        if fmt == "ascii":
            rows = []
            for i in range(n):
                line = fh.readline()
                vals = line.split()
                if len(vals) != len(props):
                    raise PLYFormatError(f"{path}: vertex {i} has {len(vals)} values, the header declares {len(props)}")
                rows.append([float(v) for v in vals])
            arr = {name: np.array([r[j] for r in rows], dtype=np.float64) for j, name in enumerate(names)}
        else:
            end = "<" if fmt == "binary_little_endian" else ">"
            dtype = np.dtype([(name, end + t) for name, t in props])
            raw = fh.read(dtype.itemsize * n)
            if len(raw) < dtype.itemsize * n:
                raise PLYFormatError(f"{path}: truncated: {n} vertices declared, {len(raw) // dtype.itemsize} present")
            rec = np.frombuffer(raw, dtype=dtype, count=n)
            arr = {name: rec[name].astype(np.float64) for name in names}

    def stack(keys):
        return np.stack([arr[k] for k in keys], axis=1).astype(np.float32)

    rest_keys = sorted((k for k in names if k.startswith("f_rest_")), key=lambda k: int(k.split("_")[-1]))
    quats = stack(["rot_0", "rot_1", "rot_2", "rot_3"]).astype(np.float64)
    norm = np.linalg.norm(quats, axis=1, keepdims=True)
    quats = np.where(norm > 0, quats / np.maximum(norm, 1e-12), np.array([[1.0, 0, 0, 0]]))
    model = GaussianModel(
        means=stack(["x", "y", "z"]),
        quats=quats.astype(np.float32),
        log_scales=stack(["scale_0", "scale_1", "scale_2"]),
        opacity_logits=arr["opacity"].astype(np.float32),
        f_dc=stack(["f_dc_0", "f_dc_1", "f_dc_2"]),
        f_rest=stack(rest_keys) if rest_keys else None,
        info={"source": str(path)},
    )
    finite = all(np.all(np.isfinite(a)) for a in (model.means, model.log_scales, model.opacity_logits, model.f_dc))
    if not finite:
        raise PLYFormatError(f"{path}: non-finite values in positions, scales, opacities or colours")
    return model


def load(path, workspace=None, table_height: float = 0.0, backend: str = "cpu"):
    """Read a 3DGS PLY file as a ``GaussianScene`` (no objects: every Gaussian is background;
    ``workspace`` defaults to the Gaussians' bounding box)."""
    from fgs_core.types import Bounds, SceneObject
    from fgs_gaussian.scene import GaussianScene

    model = load_model(path)
    ws = workspace or (Bounds.from_points(model.means) if len(model) else Bounds(np.zeros(3), np.zeros(3)))
    idx = np.arange(len(model))
    bg = SceneObject(id="background", label="background", points=model.means.astype(float), colors=model.colors, indices=idx)
    return GaussianScene(model, (), bg, ws, table_height, backend=backend)
