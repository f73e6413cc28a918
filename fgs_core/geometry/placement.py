"""Placement geometry shared by the samplers and the scorers: an object's footprint and
extent, its candidate poses, the convex polygons of support surfaces (pure, vectorised).

Everything is in the world frame (z up, metres). Polygons are (M,2) arrays of x,y vertices,
convex and counter-clockwise. Batched arrays put the candidate axis first: K candidates of
a moved object give transforms (K,4,4), centroids (K,3), footprints (K,F,2).

Nothing here imports anything heavier than numpy and scipy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from fgs_core.geometry.polygons import convex_hull_2d as _hull
from fgs_core.geometry.polygons import polygon_area
from fgs_core.types import Relation, Scene, SceneObject, SupportSurface

__all__ = [
    "convex_hull_2d",
    "polygon_area",
    "polygon_signed_distance",
    "shrink_polygon",
    "sample_polygon",
    "polygon_centroid",
    "support_function",
    "yaw_rotations",
    "yaw_transforms",
    "ObjectGeometry",
    "object_geometry",
    "CandidateGeometry",
    "candidate_geometry",
    "stack_transforms",
    "reference_surface",
    "TargetRegion",
    "inset_polygon",
    "convex_clearance",
    "footprint_clearance",
    "directional_offsets",
    "side_anchor",
    "support_region",
    "band_region",
]


# --------------------------------------------------------------------------- polygons


def convex_hull_2d(points: np.ndarray, pad: float = 1e-4) -> np.ndarray:
    """Convex hull of (N,2) points as a CCW polygon (M,2). Degenerate input (fewer than three
    distinct points, or collinear points) gives the axis-aligned bounding box grown by ``pad``
    (``fgs_core.geometry.polygons.convex_hull_2d`` with ``degenerate="box"``). The points are rounded
    to the nanometre and the polygon starts at its lowest-x vertex: ``object_geometry`` keeps
    every k-th vertex of a large hull as the footprint's ring."""
    return _hull(points, degenerate="box", pad=pad, decimals=9, from_lowest=True)


def _edges(poly: np.ndarray):
    a = poly
    b = np.roll(poly, -1, axis=0)
    e = b - a
    length = np.linalg.norm(e, axis=1)
    length = np.where(length > 0, length, 1.0)
    normal = np.stack([e[:, 1], -e[:, 0]], axis=1) / length[:, None]  # outward for CCW
    return a, b, e, length, normal


def polygon_signed_distance(poly: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Signed distance (m) from points (...,2) to a convex CCW polygon: negative inside (the
    distance to the nearest edge), positive outside (the distance to the polygon)."""
    pts = np.asarray(points, dtype=float)
    shape = pts.shape[:-1]
    q = pts.reshape(-1, 2)
    edges = _edges(np.asarray(poly, dtype=float))
    # Blocks of points small enough that the (points, edges) temporaries stay in the CPU's
    # cache: every point's value is computed by the same operations as in one block.
    step = max(1, _BLOCK // max(1, len(edges[0])))
    if len(q) <= step:
        return _signed_distance_block(q, *edges).reshape(shape)
    out = np.empty(len(q))
    for s in range(0, len(q), step):
        out[s:s + step] = _signed_distance_block(q[s:s + step], *edges)
    return out.reshape(shape)


_BLOCK = 1 << 15  # point-edge pairs of one block of polygon_signed_distance


def _signed_distance_block(q: np.ndarray, a: np.ndarray, b: np.ndarray, e: np.ndarray, length: np.ndarray, normal: np.ndarray) -> np.ndarray:
    rx = q[:, 0:1] - a[:, 0]  # (P,M)
    ry = q[:, 1:2] - a[:, 1]
    d = rx * normal[:, 0]
    d += ry * normal[:, 1]
    out = d.max(axis=1)  # exact inside a convex polygon
    o = out > 0
    if o.any():
        rxo, ryo = rx[o], ry[o]
        t = np.clip((rxo * e[:, 0] + ryo * e[:, 1]) / length**2, 0.0, 1.0)
        dx = rxo - t * e[:, 0]
        dy = ryo - t * e[:, 1]
        out[o] = np.sqrt((dx * dx + dy * dy).min(axis=1))
    return out


def convex_clearance(polys: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """The signed horizontal clearance (m) between each of K convex CCW polygons ``polys``
    (K,M,2) and the convex CCW polygon ``poly`` (N,2): their distance when apart; when they
    overlap, minus the depth of the overlap along the axis that separates them best (an
    edge normal of either). The one measure of "how far apart" of the band relations: their
    energies on candidates and their success tests on a final state both read it."""
    A = np.asarray(polys, dtype=float)
    B = np.asarray(poly, dtype=float)
    if A.ndim == 2:
        A = A[None]
    a0, _, _, _, nb = _edges(B)  # B's edges and outward normals (N,2)
    # separation along B's normals: min over A's vertices of (a - b_j) . n_j, best j
    sep_b = np.einsum("kmd,nd->kmn", A, nb) - np.einsum("nd,nd->n", a0, nb)
    sep = sep_b.min(axis=1).max(axis=1)
    # along A's normals (per polygon): min over B's vertices of (b - a_i) . n_i, best i
    eA = np.roll(A, -1, axis=1) - A
    lA = np.linalg.norm(eA, axis=2)
    lA = np.where(lA > 0, lA, 1.0)
    nA = np.stack([eA[..., 1], -eA[..., 0]], axis=2) / lA[..., None]
    sep_a = np.einsum("nd,kmd->knm", B, nA) - np.einsum("kmd,kmd->km", A, nA)[:, None, :]
    sep = np.maximum(sep, sep_a.min(axis=1).max(axis=1))
    out = sep.copy()
    apart = sep > 0
    if apart.any():
        Aa = A[apart]
        d_ab = polygon_signed_distance(B, Aa).min(axis=1)  # A's vertices to B
        # B's vertices to A's edges (point-segment distances)
        ea, la = eA[apart], lA[apart]
        r = B[None, :, None, :] - Aa[:, None, :, :]  # (K',N,M,2)
        t = np.clip(np.einsum("knmd,kmd->knm", r, ea) / la[:, None, :] ** 2, 0.0, 1.0)
        d = r - t[..., None] * ea[:, None, :, :]
        d_ba = np.sqrt((d**2).sum(axis=3)).min(axis=(1, 2))
        out[apart] = np.minimum(d_ab, d_ba)
    return out


def footprint_clearance(polys: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """(K,): the clearance (m) between each footprint of ``polys`` (K,M,2) and the footprint
    ``poly`` (N,2), all convex CCW: their distance, 0 when they touch or overlap (an object
    tucked under a bowl's flared rim is next to the bowl, not inside it)."""
    return np.maximum(convex_clearance(polys, poly), 0.0)


def directional_offsets(polys: np.ndarray, poly: np.ndarray, direction: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """Where footprints ``polys`` (K,M,2) lie along the x,y unit ``direction`` from the footprint
    ``poly`` (N,2): ``gap`` (K,) the clearance along it (the nearest point of each beyond the
    farthest of ``poly``; negative when they overlap along it), ``lateral`` (K,) the sideways
    offset of the middles of their extents across it, and ``half_width`` half of ``poly``'s
    extent across it (m)."""
    A = np.asarray(polys, dtype=float)
    A = A[None] if A.ndim == 2 else A
    B = np.asarray(poly, dtype=float)
    u = np.asarray(direction, dtype=float)
    perp = np.array([-u[1], u[0]])
    gap = (A @ u).min(axis=1) - float((B @ u).max())
    across_a, across_b = A @ perp, B @ perp
    mid_a = 0.5 * (across_a.max(axis=1) + across_a.min(axis=1))
    mid_b = 0.5 * float(across_b.max() + across_b.min())
    return gap, np.abs(mid_a - mid_b), 0.5 * float(across_b.max() - across_b.min())


def side_anchor(poly: np.ndarray, center: np.ndarray, direction: np.ndarray, fraction: float) -> np.ndarray:
    """The x,y point ``fraction`` of the way from ``center`` to the edge of the footprint
    ``poly`` along the unit ``direction``: where a band relation with a ``side`` measures from."""
    c = np.asarray(center, dtype=float)[:2]
    u = np.asarray(direction, dtype=float)
    return c + u * float(support_function(poly, c, u[None])[0]) * float(fraction)


def shrink_polygon(poly: np.ndarray, distance: float) -> np.ndarray | None:
    """The convex polygon of the points at least ``distance`` (m) inside ``poly`` (each edge
    moved inwards, Sutherland-Hodgman clipping). None when nothing is left."""
    poly = np.asarray(poly, dtype=float)
    if distance <= 0:
        return poly.copy()
    a, _, _, _, normal = _edges(poly)
    offsets = np.einsum("mk,mk->m", a, normal) - distance
    out = [v for v in poly]
    for n, c in zip(normal, offsets):
        if not out:
            break
        new: list[np.ndarray] = []
        for i in range(len(out)):
            p, q = out[i], out[(i + 1) % len(out)]
            dp, dq = float(n @ p - c), float(n @ q - c)
            if dp <= 0:
                new.append(p)
            if dp * dq < 0:
                s = dp / (dp - dq)
                new.append(p + s * (q - p))
        out = new
    if len(out) < 3:
        return None
    res = np.array(out)
    if polygon_area(res) < 1e-8:
        return None
    return res


def sample_polygon(poly: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Map unit-square samples u (n,2) to points uniformly distributed over a convex polygon.

    A polar, area-preserving map about the polygon's area centroid g: ``u[:,1]`` is the
    fraction of the area swept counter-clockwise from the ray g + t (1, 0) (world +x), which
    picks a boundary point e; ``u[:,0]`` places the point at g + sqrt(u0) (e - g). Both the
    centroid and the swept boundary point move continuously with the polygon's boundary, so a
    slightly different polygon (another vertex count, another first vertex, as a re-observed
    container gives) moves each sample slightly; a triangle fan from vertex 0 would not.
    """
    poly = _ccw(np.asarray(poly, dtype=float))
    u = np.asarray(u, dtype=float).reshape(-1, 2)
    g = polygon_centroid(poly)
    start = _split_at_ray(poly, g)
    a = start
    b = np.roll(start, -1, axis=0)
    areas = 0.5 * np.abs((a[:, 0] - g[0]) * (b[:, 1] - g[1]) - (a[:, 1] - g[1]) * (b[:, 0] - g[0]))
    total = float(areas.sum())
    if total <= 0:
        return np.repeat(g[None], len(u), axis=0)
    cdf = np.cumsum(areas) / total
    tri = np.minimum(np.searchsorted(cdf, u[:, 1], side="right"), len(areas) - 1)
    lo = np.where(tri > 0, cdf[np.maximum(tri - 1, 0)], 0.0)
    width = np.where(cdf[tri] - lo > 0, cdf[tri] - lo, 1.0)
    t = np.clip((u[:, 1] - lo) / width, 0.0, 1.0)  # the triangle's area is linear in t
    e = a[tri] + t[:, None] * (b[tri] - a[tri])
    return g + np.sqrt(u[:, 0])[:, None] * (e - g)


def polygon_centroid(poly: np.ndarray) -> np.ndarray:
    """The area centroid (2,) of a simple polygon (the vertex mean when it has no area)."""
    poly = np.asarray(poly, dtype=float)
    x, y = poly[:, 0], poly[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    cross = x * yn - xn * y
    area = 0.5 * cross.sum()
    if abs(area) < 1e-14:
        return poly.mean(axis=0)
    return np.array([((x + xn) * cross).sum(), ((y + yn) * cross).sum()]) / (6.0 * area)


def _ccw(poly: np.ndarray) -> np.ndarray:
    return poly[::-1].copy() if polygon_area(poly) < 0 else poly


def _split_at_ray(poly: np.ndarray, g: np.ndarray) -> np.ndarray:
    """The vertices of convex CCW ``poly`` starting at the point where the ray from ``g``
    along +x leaves it (inserted as a vertex)."""
    a = poly - g
    b = np.roll(a, -1, axis=0)
    # the edge crossed by the ray: y changes sign from below to at/above, crossing at x > 0
    cross = (a[:, 1] < 0) & (b[:, 1] >= 0)
    for i in np.flatnonzero(cross):
        s = -a[i, 1] / (b[i, 1] - a[i, 1])
        x = a[i, 0] + s * (b[i, 0] - a[i, 0])
        if x > 0:
            p = g + np.array([x, 0.0])
            return np.concatenate([p[None], np.roll(poly, -(i + 1), axis=0), p[None]], axis=0)[:-1]
    return poly


def support_function(points: np.ndarray, center: np.ndarray, directions: np.ndarray) -> np.ndarray:
    """How far a point set extends from ``center`` along unit ``directions`` (..,2):
    max_v (v - center) . d. ``points`` (M,2) shared, or (K,M,2) per candidate with
    ``center`` (K,2) and ``directions`` (K,2)."""
    pts = np.asarray(points, dtype=float)
    d = np.asarray(directions, dtype=float)
    if pts.ndim == 2:
        rel = pts - np.asarray(center, dtype=float)
        return np.max(d @ rel.T, axis=-1)
    rel = pts - np.asarray(center, dtype=float)[:, None, :]
    return np.max(np.einsum("kmj,kj->km", rel, d), axis=1)


# --------------------------------------------------------------------------- transforms


def yaw_rotations(yaw: np.ndarray) -> np.ndarray:
    """(K,3,3) rotations about the world z axis by ``yaw`` (K,) radians."""
    yaw = np.asarray(yaw, dtype=float).reshape(-1)
    c, s = np.cos(yaw), np.sin(yaw)
    R = np.zeros((len(yaw), 3, 3))
    R[:, 0, 0], R[:, 0, 1], R[:, 1, 0], R[:, 1, 1], R[:, 2, 2] = c, -s, s, c, 1.0
    return R


def yaw_transforms(centroid: np.ndarray, positions: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """(K,4,4) world-frame transforms that turn an object about the vertical axis through its
    current ``centroid`` (3,) by ``yaw`` (K,) and carry the centroid to ``positions`` (K,3):
    x' = R (x - c) + p, i.e. T = [R, p - R c]."""
    R = yaw_rotations(yaw)
    p = np.asarray(positions, dtype=float).reshape(-1, 3)
    c = np.asarray(centroid, dtype=float)
    T = np.zeros((len(p), 4, 4))
    T[:, :3, :3] = R
    T[:, :3, 3] = p - R @ c
    T[:, 3, 3] = 1.0
    return T


def stack_transforms(candidates: Sequence) -> np.ndarray:
    """(K,4,4) from a sequence of ``Candidate`` (or of 4x4 arrays)."""
    if len(candidates) == 0:
        return np.zeros((0, 4, 4))
    return np.stack([np.asarray(getattr(c, "T", c), dtype=float) for c in candidates])


# --------------------------------------------------------------------------- objects


@dataclass(frozen=True)
class ObjectGeometry:
    """A summary of one object's reconstructed points at its current pose (world frame).

    ``hull`` (V,3) are points on its convex hull (at most ``max_vertices``); ``footprint``
    (F,3) points spread over its horizontal extent at its bottom (at most 20 vertices of its
    x,y hull, the same pulled half-way to the centroid, and the centroid) for overlaps; ``polygon`` its x,y convex hull;
    ``radius`` the largest horizontal distance of a point from the centroid; ``below`` and
    ``above`` how far the points reach under and over the centroid (so an object whose
    centroid is at height h rests on a surface at h - below); ``axis_yaw`` the yaw (rad) of
    its horizontal principal axis and ``half_length`` its half extent along that axis.
    """

    id: str
    centroid: np.ndarray
    hull: np.ndarray
    footprint: np.ndarray
    polygon: np.ndarray
    radius: float
    below: float
    above: float
    axis_yaw: float
    half_length: float
    half_width: float
    z_min: float
    z_max: float


_GEOM_CACHE: dict[tuple, tuple[object, ObjectGeometry]] = {}

SNAP_TO_TABLE = 0.04  # m: an object whose lowest seen point is this close to the table rests on it


def object_geometry(obj: SceneObject, table_height: float | None = None, max_vertices: int = 48) -> ObjectGeometry:
    """The ``ObjectGeometry`` of a scene object (cached per object instance).

    The underside of an object is never seen, so when ``table_height`` is given and the
    lowest point lies within ``SNAP_TO_TABLE`` of it, the object is taken to rest on the
    table: the bottom of its point set is extended down to the table (the lowest hull
    points copied to z = table_height).
    """
    key = (id(obj), table_height, max_vertices)
    hit = _GEOM_CACHE.get(key)
    if hit is not None and hit[0] is obj:
        return hit[1]
    pts = np.asarray(obj.points, dtype=float).reshape(-1, 3)
    if len(pts) == 0:
        raise ValueError(f"object {obj.id!r} has no points")
    c = pts.mean(axis=0)  # the centroid of the seen points (SceneObject.centroid)
    if table_height is not None:
        zmin = float(pts[:, 2].min())
        if table_height <= zmin <= table_height + SNAP_TO_TABLE:
            low = pts[pts[:, 2] <= zmin + 0.005]
            pts = np.concatenate([pts, np.c_[low[:, :2], np.full(len(low), float(table_height))]])
    hull = _hull_points_3d(pts, max_vertices)
    poly = convex_hull_2d(pts[:, :2])
    xy = pts[:, :2] - c[:2]
    radius = float(np.sqrt((xy**2).sum(axis=1)).max())
    cov = np.cov(xy.T) if len(xy) > 2 else np.eye(2)
    w, v = np.linalg.eigh(cov)
    major = v[:, int(np.argmax(w))]
    axis_yaw = float(np.arctan2(major[1], major[0]))
    minor = np.array([-major[1], major[0]])
    half_length = float(np.abs(xy @ major).max())
    half_width = float(np.abs(xy @ minor).max())
    z_min, z_max = float(pts[:, 2].min()), float(pts[:, 2].max())
    ring = poly if len(poly) <= 20 else poly[np.round(np.linspace(0, len(poly) - 1, 20, endpoint=False)).astype(int)]
    ring3 = np.c_[ring, np.full(len(ring), z_min)]
    base_c = np.array([c[0], c[1], z_min])
    footprint = np.concatenate([ring3, base_c + 0.5 * (ring3 - base_c), base_c[None]], axis=0)
    geom = ObjectGeometry(
        id=obj.id,
        centroid=c,
        hull=hull,
        footprint=footprint,
        polygon=poly,
        radius=radius,
        below=float(c[2] - z_min),
        above=float(z_max - c[2]),
        axis_yaw=axis_yaw,
        half_length=half_length,
        half_width=half_width,
        z_min=z_min,
        z_max=z_max,
    )
    if len(_GEOM_CACHE) > 256:
        _GEOM_CACHE.clear()
    _GEOM_CACHE[key] = (obj, geom)
    return geom


def _hull_points_3d(pts: np.ndarray, max_vertices: int) -> np.ndarray:
    """Vertices of the 3D convex hull of ``pts`` (at most ``max_vertices``, spread evenly)."""
    try:
        from scipy.spatial import ConvexHull

        verts = pts[ConvexHull(pts).vertices] if len(pts) >= 4 else pts
    except Exception:  # flat or degenerate point sets: keep the extreme points per axis
        idx = np.unique(np.concatenate([np.argmin(pts, axis=0), np.argmax(pts, axis=0)]))
        verts = pts[idx]
    if len(verts) > max_vertices:
        extremes = np.unique(np.concatenate([np.argmin(verts, axis=0), np.argmax(verts, axis=0)]))
        verts = np.concatenate([verts[extremes], _farthest_points(verts, max_vertices - len(extremes))])
    return verts


def _farthest_points(pts: np.ndarray, k: int) -> np.ndarray:
    chosen = [int(np.argmax(np.linalg.norm(pts - pts.mean(axis=0), axis=1)))]
    d = np.linalg.norm(pts - pts[chosen[0]], axis=1)
    for _ in range(k - 1):
        i = int(np.argmax(d))
        chosen.append(i)
        d = np.minimum(d, np.linalg.norm(pts - pts[i], axis=1))
    return pts[chosen]


@dataclass(frozen=True)
class CandidateGeometry:
    """The moved object under K candidate transforms (world frame).

    ``T`` (K,4,4); ``centroid`` (K,3); ``hull`` (K,V,3) and ``footprint`` (K,F,3) the
    transformed point sets of ``ObjectGeometry``; ``bottom``/``top`` (K,) the lowest and
    highest z of the hull; ``yaw`` (K,) the rotation about z relative to the current pose;
    ``tilt`` (K,) the angle (rad) between the object's current vertical and its new one.
    """

    obj: ObjectGeometry
    T: np.ndarray
    centroid: np.ndarray
    hull: np.ndarray
    footprint: np.ndarray
    bottom: np.ndarray
    top: np.ndarray
    yaw: np.ndarray
    tilt: np.ndarray
    _distances: dict = field(default_factory=dict, repr=False, compare=False)

    def __len__(self) -> int:
        return len(self.T)

    @property
    def polygon(self) -> np.ndarray:
        """(K,R,2): the moved footprint's ring, the object's x,y hull (at most 20 vertices, CCW)."""
        return self.footprint[:, : (self.footprint.shape[1] - 1) // 2, :2]

    def footprint_distance(self, polygon: np.ndarray) -> np.ndarray:
        """``polygon_signed_distance(polygon, footprint[..., :2])`` (K,F), read-only, computed
        once per polygon: the relation energies and the support scorer ask for the same one."""
        poly = np.ascontiguousarray(polygon, dtype=float)
        key = (poly.shape, poly.tobytes())
        d = self._distances.get(key)
        if d is None:
            d = polygon_signed_distance(poly, self.footprint[..., :2])
            d.setflags(write=False)
            self._distances[key] = d
        return d


def _rotate_points(R: np.ndarray, v: np.ndarray) -> np.ndarray:
    """(K,V,3): the points v (V,3) rotated by each of R (K,3,3), R_k @ v_i summed term by term
    in the order j = 0, 1, 2. Three broadcast products instead of ``einsum("kij,vj->kvi")``,
    which takes a generic loop here (8 ms for 1,000 x 48 points against 1 ms); for rotations
    about z (every shipped sampler's) the two agree to the bit."""
    Rt = np.ascontiguousarray(R.transpose(0, 2, 1))  # (K,j,i)
    v = np.asarray(v, dtype=float)
    return (v[None, :, 0, None] * Rt[:, None, 0, :] + v[None, :, 1, None] * Rt[:, None, 1, :]) + v[None, :, 2, None] * Rt[:, None, 2, :]


def candidate_geometry(obj: ObjectGeometry, T: np.ndarray) -> CandidateGeometry:
    """Transform an object's geometry by K world-frame transforms T (K,4,4)."""
    T = np.asarray(T, dtype=float).reshape(-1, 4, 4)
    R = T[:, :3, :3]
    t = T[:, :3, 3]
    centroid = R @ obj.centroid + t
    hull = _rotate_points(R, obj.hull) + t[:, None, :]
    footprint = _rotate_points(R, obj.footprint) + t[:, None, :]
    yaw = np.arctan2(R[:, 1, 0], R[:, 0, 0])
    tilt = np.arccos(np.clip(R[:, 2, 2], -1.0, 1.0))
    return CandidateGeometry(
        obj=obj,
        T=T,
        centroid=centroid,
        hull=hull,
        footprint=footprint,
        bottom=hull[:, :, 2].min(axis=1) if hull.shape[1] else centroid[:, 2],
        top=hull[:, :, 2].max(axis=1) if hull.shape[1] else centroid[:, 2],
        yaw=yaw,
        tilt=tilt,
    )


# --------------------------------------------------------------------------- supports


def reference_surface(obj: SceneObject, kind: str) -> SupportSurface:
    """The support surface of ``obj`` for relation ``kind`` ("inside" wants a container,
    "on" a flat surface). Uses the object's own ``supports`` when it has a matching one (the
    first of the wanted kind, else the first one), else derives one from its points:

    * ``on``: the x,y convex hull of the points at the top (within 1 cm of the highest), at
      the highest z: the object's top face.
    * ``inside``: the x,y convex hull of all points shrunk by 10 % of its inradius (the inside
      of the walls), floor at the 10th percentile of the z of the points over the inner half
      of the hull, rim at the highest z.
    """
    wanted = "container" if kind == "inside" else "flat"
    for s in obj.supports:
        if s.kind == wanted:
            return s
    if obj.supports:
        return obj.supports[0]
    pts = np.asarray(obj.points, dtype=float).reshape(-1, 3)
    z_top = float(pts[:, 2].max())
    if wanted == "flat":
        top = pts[pts[:, 2] >= z_top - 0.01]
        poly = convex_hull_2d(top[:, :2] if len(top) >= 3 else pts[:, :2])
        return SupportSurface(polygon=poly, height=z_top, wall_height=0.0, kind="flat")
    poly = convex_hull_2d(pts[:, :2])
    g = poly.mean(axis=0)
    inradius = float(-polygon_signed_distance(poly, g[None])[0])
    inner = shrink_polygon(poly, 0.1 * max(inradius, 0.0)) if inradius > 0 else None
    poly_in = inner if inner is not None else poly
    core = shrink_polygon(poly, 0.5 * inradius) if inradius > 0 else None
    if core is not None:
        mask = polygon_signed_distance(core, pts[:, :2]) <= 0
    else:
        mask = np.zeros(len(pts), dtype=bool)
    floor = float(np.percentile(pts[mask, 2], 10)) if mask.sum() >= 3 else float(pts[:, 2].min())
    return SupportSurface(polygon=poly_in, height=floor, wall_height=max(z_top - floor, 0.0), kind="container")


# --------------------------------------------------------------------------- target regions


@dataclass(frozen=True)
class TargetRegion:
    """Where centroids go: ``kind`` is ``polygon`` (``polygon`` (M,2)) or ``band`` (an annulus
    about ``center`` (2,) from ``r_min`` to ``r_max`` m, within ``half_angle`` rad of the
    direction ``heading`` rad, or all round when ``heading`` is None). ``height`` is the z of
    the surface the object rests on; ``rest_z`` the z its centroid takes there."""

    kind: str
    height: float
    rest_z: float
    polygon: np.ndarray | None = None
    center: np.ndarray | None = None
    r_min: float = 0.0
    r_max: float = 0.0
    heading: float | None = None
    half_angle: float = math.pi
    reference_id: str | None = None
    relation: str | None = None

    def map_unit(self, u: np.ndarray) -> np.ndarray:
        """(n,2) points of the unit square -> (n,2) x,y in the region, area-uniform."""
        u = np.clip(np.asarray(u, dtype=float).reshape(-1, 2), 0.0, 1.0)
        if self.kind == "polygon":
            return sample_polygon(self.polygon, u)
        r = np.sqrt(self.r_min**2 + u[:, 0] * (self.r_max**2 - self.r_min**2))
        if self.heading is None:
            phi = 2 * math.pi * u[:, 1]
        else:
            phi = self.heading + (2 * u[:, 1] - 1) * self.half_angle
        return self.center + np.stack([r * np.cos(phi), r * np.sin(phi)], axis=1)

    def contains(self, xy: np.ndarray, tol: float = 1e-6) -> np.ndarray:
        """Boolean (n,) mask of points in the region."""
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        if self.kind == "polygon":
            return polygon_signed_distance(self.polygon, xy) <= tol
        d = xy - self.center
        r = np.linalg.norm(d, axis=1)
        ok = (r >= self.r_min - tol) & (r <= self.r_max + tol)
        if self.heading is not None:
            ang = np.abs((np.arctan2(d[:, 1], d[:, 0]) - self.heading + math.pi) % (2 * math.pi) - math.pi)
            ok &= ang <= self.half_angle + tol
        return ok

    def project(self, xy: np.ndarray) -> np.ndarray:
        """The nearest region point of each of (n,2) points (points inside are unchanged)."""
        xy = np.asarray(xy, dtype=float).reshape(-1, 2).copy()
        if self.kind == "polygon":
            out = ~self.contains(xy)
            if out.any():
                xy[out] = _nearest_on_polygon(self.polygon, xy[out])
            return xy
        d = xy - self.center
        r = np.clip(np.linalg.norm(d, axis=1), self.r_min, self.r_max)
        phi = np.arctan2(d[:, 1], d[:, 0])
        if self.heading is not None:
            rel = (phi - self.heading + math.pi) % (2 * math.pi) - math.pi
            phi = self.heading + np.clip(rel, -self.half_angle, self.half_angle)
        return self.center + np.stack([r * np.cos(phi), r * np.sin(phi)], axis=1)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper x,y corners of a box around the region."""
        if self.kind == "polygon":
            return self.polygon.min(axis=0), self.polygon.max(axis=0)
        return self.center - self.r_max, self.center + self.r_max

    def to_json(self) -> dict:
        return {
            "kind": self.kind,
            "height": self.height,
            "rest_z": self.rest_z,
            "polygon": None if self.polygon is None else self.polygon.tolist(),
            "center": None if self.center is None else self.center.tolist(),
            "r_min": self.r_min,
            "r_max": self.r_max,
            "heading": self.heading,
            "half_angle": self.half_angle,
            "reference": self.reference_id,
            "relation": self.relation,
        }


def _nearest_on_polygon(poly: np.ndarray, q: np.ndarray) -> np.ndarray:
    a = poly
    e = np.roll(poly, -1, axis=0) - a
    rel = q[:, None, :] - a[None]
    t = np.clip(np.einsum("pmk,mk->pm", rel, e) / np.maximum((e**2).sum(axis=1), 1e-12), 0, 1)
    c = a[None] + t[..., None] * e[None]
    d = np.linalg.norm(q[:, None, :] - c, axis=2)
    return c[np.arange(len(q)), np.argmin(d, axis=1)]


def inset_polygon(poly: np.ndarray, distance: float) -> np.ndarray:
    """Shrink by ``distance``; when nothing would be left, by less (halving), and at worst a
    5 mm disc about the polygon's centroid."""
    d = float(distance)
    for _ in range(8):
        out = shrink_polygon(poly, d)
        if out is not None:
            return out
        d *= 0.5
    g = poly.mean(axis=0)
    th = np.linspace(0, 2 * math.pi, 8, endpoint=False)
    return g + 0.005 * np.stack([np.cos(th), np.sin(th)], axis=1)


def support_region(scene: Scene, relation: Relation, obj: ObjectGeometry, params: dict, options) -> TargetRegion:
    """The default region of a kind with a ``support``: the reference's support polygon
    (``reference_surface`` for the kind's support) shrunk by the object's radius times the
    options' ``inset_inside`` or ``inset_on``; the object rests on that surface.
    ``options`` is a ``fgs_core.relations.RegionOptions``."""
    from fgs_core.relations import relation_kind

    support = relation_kind(relation.kind).support or "on"
    ref = scene.object(relation.reference)
    surf = reference_surface(ref, support)
    frac = options.inset_inside if support == "inside" else options.inset_on
    poly = inset_polygon(np.asarray(surf.polygon, dtype=float), frac * obj.radius)
    return TargetRegion("polygon", surf.height, surf.height + obj.below + options.clearance, polygon=poly,
                        reference_id=ref.id, relation=relation.kind)


def band_region(
    scene: Scene,
    relation: Relation,
    obj: ObjectGeometry,
    params: dict,
    options,
    min_gap: float | None = None,
    max_gap: float | None = None,
) -> TargetRegion:
    """The default region of a kind without a ``support``: an annulus about the reference
    from r_ref + r_obj + min_gap to r_ref + r_obj + max_gap (``min_gap``/``max_gap`` given, else
    the relation's parameters of those names, a missing ``max_gap`` being min_gap + the
    options' ``band_width``), a sector of +-``sector_half_angle_deg`` about the kind's
    direction for a directional kind; the object rests on the table."""
    from fgs_core.relations import relation_direction

    ref = object_geometry(scene.object(relation.reference))
    lo = float(params.get("min_gap", 0.0)) if min_gap is None else float(min_gap)
    hi = float(params.get("max_gap", lo + options.band_width)) if max_gap is None else float(max_gap)
    base = ref.radius + obj.radius
    direction = relation_direction(relation, scene, options.base_yaw)
    heading = None if direction is None else float(math.atan2(direction[1], direction[0]))
    return TargetRegion(
        "band",
        scene.table_height,
        scene.table_height + obj.below + options.clearance,
        center=ref.centroid[:2].copy(),
        r_min=max(base + lo, 0.0),
        r_max=max(base + hi, base + lo + 1e-3),
        heading=heading,
        half_angle=math.radians(options.sector_half_angle_deg) if heading is not None else math.pi,
        reference_id=ref.id,
        relation=relation.kind,
    )
