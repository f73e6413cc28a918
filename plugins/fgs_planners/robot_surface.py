"""The arm's visible surface as points, from the visual geometry of its URDF.

What a camera sees of the robot at a known joint state is an absolute reference for that
camera's pose: ``fgs_core.geometry.alignment.align_to_robot`` moves each camera so that its depth
points on the arm lie on these surfaces. Each link's visual (or collision) meshes, boxes,
cylinders and spheres are sampled once, evenly, in the link's frame; ``RobotModel.surface`` places them at a
configuration. Metres; link frame, then world frame.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np

from fgs_core.geometry.points import urdf_origin

__all__ = ["link_surfaces"]


def _origin(el: ET.Element | None) -> np.ndarray:
    return np.eye(4) if el is None else urdf_origin(el.get("xyz"), el.get("rpy"))


def _geometry_mesh(geom: ET.Element):
    """The trimesh of one URDF ``<geometry>`` (mesh paths already absolute), or None."""
    import trimesh

    mesh = geom.find("mesh")
    if mesh is not None:
        loaded = trimesh.load(mesh.get("filename"), force="mesh", process=False)
        scale = mesh.get("scale")
        if scale:
            loaded.apply_scale([float(v) for v in scale.split()])
        return loaded
    box = geom.find("box")
    if box is not None:
        return trimesh.creation.box(extents=[float(v) for v in box.get("size").split()])
    cyl = geom.find("cylinder")
    if cyl is not None:
        return trimesh.creation.cylinder(radius=float(cyl.get("radius")), height=float(cyl.get("length")))
    sph = geom.find("sphere")
    if sph is not None:
        return trimesh.creation.icosphere(radius=float(sph.get("radius")))
    return None


def link_surfaces(urdf_text: str, spacing_m: float = 0.01, geometry: str = "visual", seed: int = 0) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Per link with ``geometry`` ("visual" or "collision" elements): (N,3) surface points and (N,3) unit outward normals in
    the link's frame, about one point per ``spacing_m`` squared of surface. Deterministic
    for a given ``seed``. Mesh paths in ``urdf_text`` must be absolute
    (``robot_model.prepare_urdf`` makes them so)."""
    import trimesh

    if geometry not in ("visual", "collision"):
        raise ValueError(f"geometry must be 'visual' or 'collision', got {geometry!r}")
    rng = np.random.default_rng(seed)
    out: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for link in ET.fromstring(urdf_text).findall("link"):
        pts, nrm = [], []
        for vis in link.findall(geometry):
            geom = vis.find("geometry")
            mesh = _geometry_mesh(geom) if geom is not None else None
            if mesh is None or len(mesh.faces) == 0:
                continue
            count = max(20, int(math.ceil(float(mesh.area) / spacing_m**2)))
            p, face = trimesh.sample.sample_surface(mesh, count, seed=int(rng.integers(2**31)))
            T = _origin(vis.find("origin"))
            pts.append(np.asarray(p) @ T[:3, :3].T + T[:3, 3])
            nrm.append(np.asarray(mesh.face_normals)[face] @ T[:3, :3].T)
        if pts:
            out[link.get("name")] = (np.concatenate(pts), np.concatenate(nrm))
    return out
