"""The standard 3D Gaussian splatting PLY layout, written and read (through ``fgs_core.geometry.ply``).

One ``vertex`` element, binary little-endian, float32 properties in this order:
``x y z [nx ny nz] f_dc_0 f_dc_1 f_dc_2 f_rest_0 .. f_rest_{R-1} opacity scale_0 scale_1
scale_2 rot_0 rot_1 rot_2 rot_3``, then any extra properties, where ``opacity`` is a logit,
``scale_*`` are natural logs of the standard deviations (metres), ``rot_*`` a quaternion
(w, x, y, z) and R = 3*((d+1)^2 - 1) for SH degree d (0, 9, 24 or 45 values; channel-major
as the 3DGS trainer writes them, see ``fgs_gaussian.sh``).

``load`` reads files of other 3DGS tools too: any property order, ascii or binary (little or
big endian), float or double, SH degree 0 to 3. What the model does not use (normals,
per-Gaussian confidences, ...) is kept in ``GaussianModel.extra`` and written back by
``save``, in its type; quaternions that are not unit length are normalised with a note in
``model.info["notes"]``, and the file's values are written back for the Gaussians whose
rotation has not changed. A file read and saved again has the same properties with the same
values (the standard ones as float32).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from fgs_core.geometry.ply import PlyError, read_vertices, write_vertices
from fgs_gaussian.model import GaussianModel
from fgs_gaussian.sh import REST_COUNTS

REQUIRED = ["x", "y", "z", "f_dc_0", "f_dc_1", "f_dc_2", "opacity", "scale_0", "scale_1", "scale_2",
            "rot_0", "rot_1", "rot_2", "rot_3"]
NORMALS = ["nx", "ny", "nz"]
N_REST = 45  # degree-3 spherical harmonics, 15 coefficients x 3 channels
QUAT_TOL = 1e-6  # quaternions whose length is further than this from 1 are noted as normalised


class PLYFormatError(PlyError):
    """A PLY file is not a readable 3DGS file; the message names the file and the problem."""


def field_names(n_rest: int = N_REST, normals: bool = True) -> list[str]:
    """The standard properties in the 3DGS trainer's order, for ``n_rest`` ``f_rest`` values."""
    return (["x", "y", "z"] + (NORMALS if normals else []) + ["f_dc_0", "f_dc_1", "f_dc_2"]
            + [f"f_rest_{i}" for i in range(n_rest)] + ["opacity", "scale_0", "scale_1", "scale_2", "rot_0", "rot_1", "rot_2", "rot_3"])


def _unit(q: np.ndarray) -> np.ndarray:
    """(N,4) float32 unit quaternions of ``q``; identity for a zero quaternion. Deterministic, so
    that ``save`` can tell which of the file's rotations are unchanged."""
    q = np.asarray(q, dtype=np.float64)
    norm = np.linalg.norm(q, axis=1, keepdims=True)
    return np.where(norm > 0, q / np.maximum(norm, 1e-300), np.array([[1.0, 0, 0, 0]])).astype(np.float32)


def save(path, model: GaussianModel, normals: bool = False) -> None:
    """Write ``model`` to ``path`` in the standard layout: ``f_rest`` of the model's SH degree
    (none for degree 0), ``nx ny nz`` where the model has them (read from a file) or, zero,
    when ``normals`` is true, then ``model.extra`` in its order and types."""
    n = len(model)
    f32 = np.float32

    def cols(a, k):
        a = np.asarray(a, dtype=f32).reshape(n, k)
        return [a[:, j] for j in range(k)]

    quats = np.asarray(model.quats, dtype=f32)
    if model.file_quats is not None:  # the file's values where the rotation is the one read
        same = np.all(_unit(model.file_quats) == quats, axis=1)
        quats = np.where(same[:, None], np.asarray(model.file_quats, dtype=f32), quats)
    extra = dict(model.extra)
    has_normals = all(k in extra for k in NORMALS)
    rest = np.zeros((n, 0), f32) if model.f_rest is None else np.asarray(model.f_rest, dtype=f32)
    values = cols(model.means, 3)
    if has_normals:
        values += [extra.pop(k) for k in NORMALS]
    elif normals:
        values += [np.zeros(n, f32)] * 3
    values += cols(model.f_dc, 3) + cols(rest, rest.shape[1]) + cols(model.opacity_logits, 1)
    values += cols(model.log_scales, 3) + cols(quats, 4)
    props = dict(zip(field_names(rest.shape[1], normals=has_normals or normals), values))
    clash = sorted(set(props) & set(extra))
    if clash:
        raise ValueError(f"GaussianModel.extra has standard 3DGS properties {clash}; remove them from extra")
    props.update(extra)
    write_vertices(Path(path), props)


def _refuse(path, msg: str):
    raise PLYFormatError(f"{path}: {msg}")


def load_model(path) -> GaussianModel:
    """Read a 3DGS PLY file into a ``GaussianModel``; ``PLYFormatError`` when it is malformed,
    including an ``f_rest`` count that matches no SH degree."""
    path = Path(path)
    try:
        ply = read_vertices(path, require=REQUIRED, kind="a 3D Gaussian splatting file")
    except PlyError as exc:
        raise PLYFormatError(str(exc)) from None
    names = list(ply.properties)
    rest_names = [k for k in names if k.startswith("f_rest_")]
    n_rest = len(rest_names)
    if n_rest not in REST_COUNTS.values():
        valid = ", ".join(f"{k} for degree {d}" for d, k in REST_COUNTS.items())
        _refuse(path, f"{n_rest} f_rest properties match no SH degree (3 x ((d+1)^2 - 1): {valid}); "
                      "write all the coefficients of one degree")
    if sorted(rest_names) != sorted(f"f_rest_{i}" for i in range(n_rest)):
        _refuse(path, f"the {n_rest} f_rest properties must be f_rest_0 .. f_rest_{n_rest - 1}, found {rest_names}")

    def stack(keys):
        return np.stack([np.asarray(ply.properties[k], dtype=np.float32) for k in keys], axis=1)

    raw_q = stack(["rot_0", "rot_1", "rot_2", "rot_3"])
    quats = _unit(raw_q)
    notes = []
    dev = np.abs(np.linalg.norm(raw_q.astype(np.float64), axis=1) - 1.0)
    bad = int(np.count_nonzero(dev > QUAT_TOL))
    if bad:
        notes.append(f"{bad} of {len(raw_q)} quaternions were not unit length (largest |norm - 1| {float(dev.max()):.3g}): "
                     "normalised; the file's values are written back where the rotation is unchanged")
    used = set(REQUIRED) | set(rest_names)
    info: dict = {"source": str(path)}
    if notes:
        info["notes"] = notes
    model = GaussianModel(
        means=stack(["x", "y", "z"]),
        quats=quats,
        log_scales=stack(["scale_0", "scale_1", "scale_2"]),
        opacity_logits=np.asarray(ply.properties["opacity"], dtype=np.float32),
        f_dc=stack(["f_dc_0", "f_dc_1", "f_dc_2"]),
        f_rest=stack([f"f_rest_{i}" for i in range(n_rest)]) if n_rest else None,
        info=info,
        extra={k: ply.declared(k) for k in names if k not in used},
        file_quats=raw_q if np.any(quats != raw_q) else None,
    )
    finite = all(np.all(np.isfinite(a)) for a in (model.means, model.log_scales, model.opacity_logits, model.f_dc))
    if not finite or (model.f_rest is not None and not np.all(np.isfinite(model.f_rest))):
        raise PLYFormatError(f"{path}: non-finite values in positions, scales, opacities or colours")
    return model


def load(path, workspace=None, table_height: float = 0.0, backend: str = "cpu", ply_normals: bool = False):
    """Read a 3DGS PLY file as a ``GaussianScene`` (no objects: every Gaussian is background;
    ``workspace`` defaults to the Gaussians' bounding box)."""
    from fgs_core.types import Bounds, SceneObject
    from fgs_gaussian.scene import GaussianScene

    model = load_model(path)
    ws = workspace or (Bounds.from_points(model.means) if len(model) else Bounds(np.zeros(3), np.zeros(3)))
    idx = np.arange(len(model))
    bg = SceneObject(id="background", label="background", points=model.means.astype(float), colors=model.colors, indices=idx)
    return GaussianScene(model, (), bg, ws, table_height, backend=backend, ply_normals=ply_normals)
