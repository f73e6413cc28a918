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

from fgs_core.ply import PlyError, read_vertices
from fgs_gaussian.model import GaussianModel

REQUIRED = ["x", "y", "z", "f_dc_0", "f_dc_1", "f_dc_2", "opacity", "scale_0", "scale_1", "scale_2",
            "rot_0", "rot_1", "rot_2", "rot_3"]
N_REST = 45  # degree-3 spherical harmonics, 15 coefficients x 3 channels

class PLYFormatError(PlyError):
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


def load_model(path) -> GaussianModel:
    """Read a 3DGS PLY file into a ``GaussianModel``; ``PLYFormatError`` when it is malformed."""
    path = Path(path)
    try:
        ply = read_vertices(path, require=REQUIRED, kind="a 3D Gaussian splatting file")
    except PlyError as exc:
        raise PLYFormatError(str(exc)) from None
    names = list(ply.properties)
    arr = {name: np.asarray(v, dtype=np.float64) for name, v in ply.properties.items()}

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
