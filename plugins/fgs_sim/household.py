"""Household meshes the project makes itself (trimesh and numpy): a round bowl, a mug with a
handle and a plate, all concave, for tasks whose objects are ``shape: {kind: mesh}``.

``python -m fgs_sim.household conf/task/meshes`` writes them as OBJ files (the shipped copies
in ``conf/task/meshes/`` were made so); ``INTERIORS`` gives each one's interior, in the mesh's
own coordinates (metres, z up, the base on z = 0), as a task file declares it. The shapes are
closed surfaces, so V-HACD can decompose them.
"""

from __future__ import annotations

import math
import os
import sys

import numpy as np

__all__ = ["MESHES", "INTERIORS", "dish", "mug", "write_obj", "write_all"]


def _ring_profile(r0: float, r1: float, h: float, n: int, z0: float = 0.0) -> np.ndarray:
    """A quarter-ellipse from (r0, z0) (tangent level: a rounded base) to (r1, z0 + h) (tangent
    vertical: the rim), ``n`` points."""
    t = np.linspace(0.0, math.pi / 2, n)
    return np.stack([r0 + (r1 - r0) * np.sin(t), z0 + h * (1.0 - np.cos(t))], axis=1)


def dish(diameter: float, height: float, floor_diameter: float, wall: float, sections: int = 64, n: int = 12):
    """A round dish: a flat floor of ``floor_diameter`` and a wall curving up to the rim of
    ``diameter`` at ``height``, ``wall`` thick (a bowl when deep, a plate when shallow)."""
    import trimesh

    R, Rf = diameter / 2.0, floor_diameter / 2.0
    outer = _ring_profile(Rf, R, height, n)
    inner = _ring_profile(Rf - wall, R - wall, height - wall, n, z0=wall)[::-1]
    profile = np.concatenate([[[0.0, 0.0]], outer, inner, [[0.0, wall]]])
    return trimesh.creation.revolve(profile, sections=sections)


def _tube(path: np.ndarray, radius: float, sections: int = 16):
    """A closed tube of round cross-section along a polyline ``path`` (n,3), capped at both ends."""
    import trimesh

    n = len(path)
    tang = np.gradient(path, axis=0)
    tang /= np.linalg.norm(tang, axis=1, keepdims=True)
    ref = np.array([0.0, 1.0, 0.0])  # the path lies in the x-z plane: y is normal to it
    a = np.linspace(0, 2 * math.pi, sections, endpoint=False)
    rings = []
    for p, t in zip(path, tang):
        u = np.cross(t, ref)
        u /= np.linalg.norm(u)
        w = np.cross(u, t)
        rings.append(p + radius * (np.cos(a)[:, None] * u + np.sin(a)[:, None] * w))
    v = np.concatenate(rings + [path[:1], path[-1:]])
    faces = []
    for i in range(n - 1):
        for j in range(sections):
            a0, a1 = i * sections + j, i * sections + (j + 1) % sections
            b0, b1 = a0 + sections, a1 + sections
            faces += [[a0, a1, b1], [a0, b1, b0]]
    c0, c1 = n * sections, n * sections + 1
    last = (n - 1) * sections
    for j in range(sections):
        faces.append([c0, (j + 1) % sections, j])
        faces.append([c1, last + j, last + (j + 1) % sections])
    m = trimesh.Trimesh(vertices=v, faces=np.asarray(faces), process=True)
    m.fix_normals()
    return m


def mug(radius: float = 0.04, height: float = 0.095, wall: float = 0.005, floor: float = 0.008,
        handle_reach: float = 0.03, handle_height: float = 0.06, handle_thickness: float = 0.006):
    """A straight mug (outer ``radius``) with a D-shaped handle on +x whose ends sink into the
    wall: the hole between the handle and the wall is real."""
    import trimesh

    R = radius
    profile = np.array([[0, 0], [R, 0], [R, height], [R - wall, height], [R - wall, floor], [0, floor], [0, 0]], float)
    body = trimesh.creation.revolve(profile[:-1], sections=48)
    a = np.linspace(-math.pi / 2, math.pi / 2, 25)
    x0 = R - wall / 2  # the ends stand in the middle of the wall
    zc = floor + 0.55 * (height - floor)
    path = np.stack([x0 + (handle_reach + wall / 2) * np.cos(a), np.zeros_like(a), zc + handle_height / 2 * np.sin(a)], axis=1)
    handle = _tube(path, handle_thickness)
    return trimesh.util.concatenate([body, handle])


def _mesh_bowl():
    return dish(diameter=0.17, height=0.065, floor_diameter=0.1, wall=0.006)


def _plate():
    return dish(diameter=0.22, height=0.022, floor_diameter=0.15, wall=0.005)


MESHES = {"mesh_bowl": _mesh_bowl, "mug": mug, "plate": _plate}
# The interiors, in each mesh's own coordinates, as the task files declare them.
INTERIORS = {
    "mesh_bowl": {"kind": "cylinder", "center": [0.0, 0.0], "radius": 0.079, "z_floor": 0.006, "z_rim": 0.065},
    "mug": {"kind": "cylinder", "center": [0.0, 0.0], "radius": 0.035, "z_floor": 0.008, "z_rim": 0.095},
    "plate": {"kind": "cylinder", "center": [0.0, 0.0], "radius": 0.09, "z_floor": 0.005, "z_rim": 0.022},
}


def write_obj(mesh, path: str) -> None:
    """A plain OBJ (vertices and triangles, 6 decimals): the same bytes from the same mesh."""
    with open(path, "w", encoding="utf-8") as f:
        f.write(f"# {os.path.basename(path)}: made by fgs_sim.household (python -m fgs_sim.household)\n")
        f.writelines(f"v {x:.6f} {y:.6f} {z:.6f}\n" for x, y, z in np.asarray(mesh.vertices))
        f.writelines(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in np.asarray(mesh.faces))


def write_all(folder: str) -> list[str]:
    """Write every mesh of ``MESHES`` to ``folder/<name>.obj``; returns the paths."""
    os.makedirs(folder, exist_ok=True)
    out = []
    for name, make in MESHES.items():
        path = os.path.join(folder, f"{name}.obj")
        write_obj(make(), path)
        out.append(path)
    return out


if __name__ == "__main__":  # pragma: no cover - a command
    if len(sys.argv) != 2:
        sys.exit("usage: python -m fgs_sim.household OUTPUT_FOLDER")
    for p in write_all(sys.argv[1]):
        print(p)
