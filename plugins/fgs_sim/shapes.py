"""Procedural object geometry (trimesh): visual meshes, collision parts and container interiors.

Every shape is built in its object frame: origin at the centre of its bounding box, z up.
Containers (``bowl``, ``open_box``) get collision shapes that are really concave: a floor and
walls made of boxes, so an object dropped inside stays inside. A ``mesh`` collides as its convex
hull when it is convex and as a V-HACD decomposition (``fgs_sim.decompose``) when it is not; a
``compound`` is the union of its primitive parts. Lengths in metres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

try:
    import trimesh
except ImportError as exc:  # pragma: no cover
    raise ImportError("fgs_sim needs trimesh: install it with `pip install forecast-gs[sim]`") from exc

from scipy.spatial.transform import Rotation

__all__ = ["CollisionPart", "VisualPart", "ShapeGeometry", "build_shape"]


@dataclass
class CollisionPart:
    """One convex collision primitive in the object frame: ``kind`` box|cylinder|sphere|mesh."""

    kind: str
    pos: np.ndarray
    quat_xyzw: np.ndarray
    half_extents: np.ndarray | None = None
    radius: float = 0.0
    height: float = 0.0
    vertices: np.ndarray | None = None


@dataclass
class VisualPart:
    """A coloured triangle mesh in the object frame."""

    mesh: "trimesh.Trimesh"
    rgba: tuple[float, float, float, float]
    # a textured surface (env=sim_clutter): the mesh drawn instead, with texture coordinates
    # (an ``fgs_sim.clutter.UVMesh``), and the PNG it shows; None: ``mesh`` in ``rgba``
    uv: Any = None
    texture: str | None = None


@dataclass
class ShapeGeometry:
    """The geometry of one object.

    ``hull`` (N,3) are vertices of its convex hull (object frame) for containment tests;
    ``z_min`` its lowest point; ``footprint_radius`` the radius of its bounding circle in xy;
    ``interior`` for containers: ``kind`` ("cylinder" with ``radius``, or "box" with
    ``half_extents`` [hx, hy]), ``z_floor`` (top of the floor) and ``z_rim`` (top of the walls).
    """

    visuals: list[VisualPart]
    collisions: list[CollisionPart]
    hull: np.ndarray
    z_min: float
    z_max: float
    footprint_radius: float
    interior: dict | None = None
    extents: np.ndarray = field(default_factory=lambda: np.zeros(3))
    collision: str = "built-in"  # how a mesh collides: hull | vhacd (built-in for the other kinds)
    tight_footprint: bool = False  # footprint(): the hull's own outline, never a circle round it


_IDENTITY_Q = np.array([0.0, 0.0, 0.0, 1.0])


def _box_part(center, half) -> CollisionPart:
    return CollisionPart("box", np.asarray(center, float), _IDENTITY_Q.copy(), half_extents=np.asarray(half, float))


def _box_mesh(center, size, rotation: np.ndarray | None = None) -> "trimesh.Trimesh":
    T = np.eye(4)
    if rotation is not None:
        T[:3, :3] = rotation
    T[:3, 3] = center
    return trimesh.creation.box(extents=np.asarray(size, float), transform=T)


def _rounded_blob(radii, flat_bottom: float, subdivisions: int = 3) -> "trimesh.Trimesh":
    """An ellipsoid with its bottom cut flat (so it rests instead of rolling forever)."""
    m = trimesh.creation.icosphere(subdivisions=subdivisions, radius=1.0)
    v = m.vertices * np.asarray(radii, float)
    if flat_bottom > 0:
        cut = -math.sqrt(max(1.0 - flat_bottom**2, 0.0)) * radii[2]
        v[:, 2] = np.maximum(v[:, 2], cut)
    return trimesh.Trimesh(vertices=v, faces=m.faces, process=True)


def _apple(radius: float, squash: float, flat_bottom: float) -> tuple["trimesh.Trimesh", "trimesh.Trimesh"]:
    """An apple body (slightly squashed sphere, wider above its equator, dimpled top, flat
    bottom) and a stem."""
    m = trimesh.creation.icosphere(subdivisions=3, radius=1.0)
    v = m.vertices.copy()
    z = v[:, 2]
    widen = 1.0 + 0.06 * z  # wider shoulders than base
    v[:, 0] *= widen
    v[:, 1] *= widen
    rho = np.hypot(v[:, 0], v[:, 1])
    dimple = 0.18 * np.exp(-(rho / 0.3) ** 2) * (z > 0)
    v[:, 2] = z - dimple
    v *= radius
    v[:, 2] *= squash
    cut = -math.sqrt(max(1.0 - flat_bottom**2, 0.0)) * radius * squash
    v[:, 2] = np.maximum(v[:, 2], cut)
    body = trimesh.Trimesh(vertices=v, faces=m.faces, process=True)
    top = float(v[:, 2].max())
    stem = trimesh.creation.cylinder(radius=0.0025, height=0.014, sections=8)
    stem.apply_translation([0.0, 0.0, top + 0.003])
    return body, stem


def _bowl(D: float, h: float, wall: float, floor_d: float | None, segments: int):
    R = D / 2.0
    Rf = (floor_d if floor_d is not None else 0.6 * D) / 2.0
    alpha = math.atan2(R - Rf, h)  # flare from vertical
    wh = wall / math.cos(alpha)  # horizontal wall thickness
    R_in = R - wh
    Rf_in = max(Rf + wall * math.tan(alpha) - wh, 0.2 * Rf)
    profile = np.array([[0, 0], [Rf, 0], [R, h], [R_in, h], [Rf_in, wall], [0, wall], [0, 0]], float)
    vis = trimesh.creation.revolve(profile, sections=48)
    # floor: two crossed square boxes make an octagon inscribed in the floor circle (cheaper
    # contacts with the table than a cylinder)
    a = Rf / math.sqrt(2.0)
    parts = [
        CollisionPart("box", np.array([0, 0, wall / 2]), Rotation.from_euler("z", ang).as_quat(), half_extents=np.array([a, a, wall / 2]))
        for ang in (0.0, math.pi / 4)
    ]
    # walls: from the floor's top to the rim, so they never touch the table
    zb = wall
    slant = (h - zb) / math.cos(alpha)
    half_len = R * math.tan(math.pi / segments) * 1.15
    r_c = Rf + ((zb + h) / 2.0) * math.tan(alpha) - wh / 2.0
    for k in range(segments):
        phi = 2 * math.pi * k / segments
        # local frame: x tangent, y radial (outward), z along the wall; tilt top outward by alpha
        rot = Rotation.from_euler("z", phi - math.pi / 2) * Rotation.from_euler("x", -alpha)
        c = np.array([r_c * math.cos(phi), r_c * math.sin(phi), (zb + h) / 2])
        parts.append(CollisionPart("box", c, rot.as_quat(), half_extents=np.array([half_len, wall / 2, slant / 2])))
    interior = {"kind": "cylinder", "radius": R_in, "floor_radius": Rf_in, "z_floor": wall, "z_rim": h}
    return vis, parts, interior


def _open_box(size, wall: float, floor: float):
    sx, sy, sz = size
    boxes = [
        ((0, 0, floor / 2), (sx, sy, floor)),
        ((sx / 2 - wall / 2, 0, sz / 2), (wall, sy, sz)),
        ((-sx / 2 + wall / 2, 0, sz / 2), (wall, sy, sz)),
        ((0, sy / 2 - wall / 2, sz / 2), (sx - 2 * wall, wall, sz)),
        ((0, -sy / 2 + wall / 2, sz / 2), (sx - 2 * wall, wall, sz)),
    ]
    vis = trimesh.util.concatenate([_box_mesh(c, s) for c, s in boxes])
    parts = [_box_part(c, np.asarray(s) / 2) for c, s in boxes]
    interior = {"kind": "box", "half_extents": [sx / 2 - wall, sy / 2 - wall], "z_floor": floor, "z_rim": sz}
    return vis, parts, interior


def _light_hull(m: "trimesh.Trimesh", max_vertices: int = 120) -> np.ndarray:
    """Vertices of a convex hull of ``m`` with at most about ``max_vertices`` vertices (a
    farthest-point subset of the hull's vertices; collision checks scale with the count)."""
    v = np.asarray(m.convex_hull.vertices)
    if len(v) <= max_vertices:
        return v
    idx = [int(np.argmax(v[:, 2])), int(np.argmin(v[:, 2]))]  # keep the top and the flat bottom
    low = v[:, 2] <= v[:, 2].min() + 1e-6
    idx += [int(i) for i in np.flatnonzero(low)[:: max(1, int(low.sum()) // 12)]]
    d = np.full(len(v), np.inf)
    for i in idx:
        d = np.minimum(d, np.linalg.norm(v - v[i], axis=1))
    while len(idx) < max_vertices:
        i = int(np.argmax(d))
        idx.append(i)
        d = np.minimum(d, np.linalg.norm(v - v[i], axis=1))
    return v[sorted(set(idx))]


def _rgba(c) -> tuple[float, float, float, float]:
    c = list(c)
    return tuple(c) if len(c) == 4 else (*c, 1.0)  # type: ignore[return-value]


def _declared_interior(shape: Mapping[str, Any]) -> dict | None:
    """A ``mesh``'s or ``compound``'s declared interior (its own frame, before re-centring)."""
    it = shape.get("interior")
    if not it:
        return None
    out = {k: v for k, v in dict(it).items() if v is not None}
    out["center"] = list(out.get("center", [0.0, 0.0]))
    return out


def _primitive_part(part: Mapping[str, Any]) -> tuple["trimesh.Trimesh", CollisionPart]:
    """One part of a ``compound``: its visual mesh and its collision primitive, at its pose."""
    rot = Rotation.from_euler("xyz", part["rpy_deg"], degrees=True)
    pos = np.asarray(part["pos"], float)
    T = np.eye(4)
    T[:3, :3] = rot.as_matrix()
    T[:3, 3] = pos
    q = rot.as_quat()
    k = part["kind"]
    if k == "box":
        size = np.asarray(part["size"], float)
        return trimesh.creation.box(extents=size, transform=T), CollisionPart("box", pos, q, half_extents=size / 2)
    if k == "cylinder":
        r, h = float(part["radius"]), float(part["height"])
        return trimesh.creation.cylinder(radius=r, height=h, sections=32, transform=T), CollisionPart("cylinder", pos, q, radius=r, height=h)
    r = float(part["radius"])
    m = trimesh.creation.icosphere(subdivisions=2, radius=r)
    m.apply_transform(T)
    return m, CollisionPart("sphere", pos, q, radius=r)


def build_shape(shape: Mapping[str, Any], rgba) -> ShapeGeometry:
    """Build the geometry of a validated shape dict (see ``fgs_sim.task.SHAPE_KINDS``)."""
    kind = shape["kind"]
    rgba = _rgba(rgba)
    visuals: list[VisualPart] = []
    parts: list[CollisionPart] = []
    interior = None
    collision = "built-in"
    if kind == "sphere":
        r = shape["radius"]
        visuals.append(VisualPart(trimesh.creation.icosphere(subdivisions=3, radius=r), rgba))
        parts.append(CollisionPart("sphere", np.zeros(3), _IDENTITY_Q.copy(), radius=r))
    elif kind == "apple":
        body, stem = _apple(shape["radius"], shape["squash"], shape["flat_bottom"])
        visuals += [VisualPart(body, rgba), VisualPart(stem, (0.35, 0.22, 0.1, 1.0))]
        parts.append(CollisionPart("mesh", np.zeros(3), _IDENTITY_Q.copy(), vertices=_light_hull(body)))
    elif kind == "ellipsoid":
        m = _rounded_blob(shape["radii"], shape["flat_bottom"])
        visuals.append(VisualPart(m, rgba))
        parts.append(CollisionPart("mesh", np.zeros(3), _IDENTITY_Q.copy(), vertices=_light_hull(m)))
    elif kind == "box":
        sx, sy, sz = shape["size"]
        lh = shape["top_layer_height"]
        if lh > 0:
            visuals.append(VisualPart(_box_mesh((0, 0, -lh / 2), (sx, sy, sz - lh)), rgba))
            visuals.append(VisualPart(_box_mesh((0, 0, sz / 2 - lh / 2), (sx, sy, lh)), _rgba(shape["top_layer_color"] or (0.1, 0.5, 0.2))))
        else:
            visuals.append(VisualPart(_box_mesh((0, 0, 0), (sx, sy, sz)), rgba))
        parts.append(_box_part((0, 0, 0), (sx / 2, sy / 2, sz / 2)))
    elif kind == "cylinder":
        r, h = shape["radius"], shape["height"]
        visuals.append(VisualPart(trimesh.creation.cylinder(radius=r, height=h, sections=32), rgba))
        prism = trimesh.creation.cylinder(radius=r, height=h, sections=24)
        parts.append(CollisionPart("mesh", np.zeros(3), _IDENTITY_Q.copy(), vertices=np.asarray(prism.vertices)))
    elif kind == "knife":
        L, W, H, bl = shape["length"], shape["width"], shape["height"], shape["blade_length"]
        hl = L - bl
        hc = (-L / 2 + hl / 2, 0.0, 0.0)
        bh, bw = 0.6 * H, min(0.003, W / 3)
        bc = (L / 2 - bl / 2, 0.0, -H / 2 + bh / 2 + 0.15 * H)
        visuals.append(VisualPart(_box_mesh(hc, (hl, W, H)), rgba))
        # the blade: a thin wedge (a box sheared to a point at the tip)
        blade = _box_mesh(bc, (bl, bw, bh))
        v = blade.vertices.copy()
        tip = v[:, 0] > bc[0]
        v[tip & (v[:, 2] > bc[2]), 2] = bc[2] - bh / 2 + 0.25 * bh
        blade = trimesh.Trimesh(vertices=v, faces=blade.faces, process=False)
        visuals.append(VisualPart(blade, _rgba(shape["blade_color"])))
        parts.append(_box_part(hc, (hl / 2, W / 2, H / 2)))
        parts.append(_box_part(bc, (bl / 2, max(bw, 0.002) / 2, bh / 2)))
    elif kind == "bowl":
        vis, parts, interior = _bowl(shape["diameter"], shape["height"], shape["wall"], shape["floor_diameter"], shape["segments"])
        visuals.append(VisualPart(vis, rgba))
    elif kind == "open_box":
        vis, parts, interior = _open_box(shape["size"], shape["wall"], shape["floor"])
        visuals.append(VisualPart(vis, rgba))
    elif kind == "mesh":
        from fgs_sim.decompose import decompose, hull_gap, load_mesh

        m = load_mesh(shape["file"])
        s = shape["scale"]
        scale = np.asarray(s, float) if isinstance(s, (list, tuple)) else np.full(3, float(s))
        m.apply_scale(scale)
        visuals.append(VisualPart(m, rgba))
        mode = shape.get("collision", "auto")
        if mode == "auto":  # concave: its hull stands off it by over 5 % of its size (at least 2 mm)
            mode = "vhacd" if hull_gap(m) > max(2e-3, 0.05 * float(np.max(m.extents))) else "hull"
        if mode == "hull":
            parts.append(CollisionPart("mesh", np.zeros(3), _IDENTITY_Q.copy(), vertices=np.asarray(m.convex_hull.vertices)))
        else:
            for v in decompose(shape["file"], shape.get("vhacd")):
                parts.append(CollisionPart("mesh", np.zeros(3), _IDENTITY_Q.copy(), vertices=v * scale))
        collision = mode
        interior = _declared_interior(shape)
    elif kind == "compound":
        for part in shape["parts"]:
            vis, cp = _primitive_part(part)
            visuals.append(VisualPart(vis, _rgba(part["color"]) if part.get("color") is not None else rgba))
            parts.append(cp)
        interior = _declared_interior(shape)
    else:  # pragma: no cover - the task validator rejects unknown kinds
        raise ValueError(f"unknown shape kind {kind!r}")

    # Re-centre everything on the bounding box of the visual geometry.
    allv = np.concatenate([np.asarray(v.mesh.vertices) for v in visuals])
    lo, hi = allv.min(axis=0), allv.max(axis=0)
    c = (lo + hi) / 2.0
    if np.linalg.norm(c) > 1e-9:
        for v in visuals:
            v.mesh = v.mesh.copy()
            v.mesh.apply_translation(-c)
        for p in parts:
            p.pos = p.pos - c
        if interior is not None:
            interior = dict(interior)
            interior["z_floor"] = float(interior["z_floor"] - c[2])
            interior["z_rim"] = float(interior["z_rim"] - c[2])
            interior["center"] = (np.asarray(interior.get("center", [0.0, 0.0]), float) - c[:2]).tolist()
        allv = allv - c
    if interior is not None:
        interior.setdefault("center", [0.0, 0.0])
    hull = np.asarray(trimesh.convex.convex_hull(allv).vertices)
    return ShapeGeometry(
        visuals=visuals,
        collisions=parts,
        hull=hull,
        z_min=float(allv[:, 2].min()),
        z_max=float(allv[:, 2].max()),
        footprint_radius=float(np.hypot(allv[:, 0], allv[:, 1]).max()),
        interior=interior,
        extents=hi - lo,
        collision=collision,
        tight_footprint=kind in ("mesh", "compound"),
    )


def footprint(geom: ShapeGeometry, max_vertices: int = 24) -> np.ndarray:
    """The convex footprint of a shape in xy (M,2), counter-clockwise, object frame.

    A hull outline of more than ``max_vertices`` corners is replaced by a cheaper polygon
    around it: for the built-in round kinds a regular polygon round its bounding circle, for a
    ``mesh`` or a ``compound`` (``geom.tight_footprint``) the polygon of its supporting lines in
    ``max_vertices`` directions, which keeps an elongated object elongated."""
    from scipy.spatial import ConvexHull

    xy = np.asarray(geom.hull)[:, :2]
    hull = ConvexHull(xy)
    poly = xy[hull.vertices]  # counter-clockwise for 2-D hulls
    if len(poly) > max_vertices and geom.tight_footprint:
        return _supporting_polygon(poly, max_vertices)
    if len(poly) > max_vertices:  # keep it cheap: a regular polygon circumscribing the hull
        r = float(np.hypot(*poly.T).max()) / math.cos(math.pi / max_vertices)
        a = np.linspace(0, 2 * math.pi, max_vertices, endpoint=False)
        poly = np.stack([r * np.cos(a), r * np.sin(a)], axis=1)
    return poly


def _supporting_polygon(poly: np.ndarray, k: int) -> np.ndarray:
    """The k-gon bounded by the supporting lines of ``poly`` with outward normals at k evenly
    spaced angles: it contains ``poly`` and is counter-clockwise."""
    a = np.linspace(0, 2 * math.pi, k, endpoint=False)
    u = np.stack([np.cos(a), np.sin(a)], axis=1)
    h = (poly @ u.T).max(axis=0)
    u2, h2 = np.roll(u, -1, axis=0), np.roll(h, -1)
    det = u[:, 0] * u2[:, 1] - u[:, 1] * u2[:, 0]
    x = (h * u2[:, 1] - h2 * u[:, 1]) / det
    y = (u[:, 0] * h2 - u2[:, 0] * h) / det
    return np.stack([x, y], axis=1)
