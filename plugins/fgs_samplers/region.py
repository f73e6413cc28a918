"""The target region a sampler draws placements from, and the map from the unit cube to it.

A region is where the moved object's centroid may go (x,y, world frame) and the height of
the surface it rests on:

* ``inside`` a container: the interior footprint polygon of the reference's container
  ``SupportSurface`` shrunk by the object's horizontal radius times ``inset_fraction`` (so its
  footprint clears the walls), resting on the container's floor;
* ``on`` a surface: the flat surface polygon shrunk the same way (with its own fraction);
* any other relation with a reference: a band (annulus) around the reference from
  r_ref + r_obj + min_gap to r_ref + r_obj + max_gap (the relation's gap parameters), limited to
  a sector of +-``sector_half_angle_deg`` about the relation's direction for ``left_of``,
  ``right_of``, ``in_front_of``, ``behind``; resting on the table;
* no reference at all: the workspace's x,y rectangle shrunk by the object's radius, on the
  table.

A reference without support surfaces gets one derived from its points
(``fgs_core.placement.reference_surface``). ``map_unit`` sends (n,2) samples of the unit
square onto the region's area uniformly, so uniform, Sobol and grid samplers share it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fgs_core.placement import (
    ObjectGeometry,
    object_geometry,
    polygon_signed_distance,
    reference_surface,
    sample_polygon,
    shrink_polygon,
)
from fgs_core.relations import primary_relation, relation_direction, resolve_params
from fgs_core.types import Scene, TaskSpec

__all__ = ["TargetRegion", "target_region"]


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


def _inset(poly: np.ndarray, distance: float) -> np.ndarray:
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


def target_region(
    scene: Scene,
    task: TaskSpec,
    inset_inside: float = 1.0,
    inset_on: float = 0.5,
    clearance: float = 0.005,
    sector_half_angle_deg: float = 35.0,
    band_width: float = 0.15,
    base_yaw: float = 0.0,
) -> tuple[TargetRegion, ObjectGeometry]:
    """The region of ``task`` in ``scene`` and the moved object's geometry.

    ``inset_inside``/``inset_on``: the polygon is shrunk by this fraction of the object's
    horizontal radius; ``clearance`` (m): the object is placed this far above its support so
    it is released just above it; ``band_width`` (m) the band's radial width when the relation
    has no ``max_gap``.
    """
    obj = object_geometry(scene.object(task.object_id), scene.table_height)
    rel = primary_relation(task)
    if rel is not None and rel.kind in ("inside", "on"):
        ref = scene.object(rel.reference)
        surf = reference_surface(ref, rel.kind)
        frac = inset_inside if rel.kind == "inside" else inset_on
        poly = _inset(np.asarray(surf.polygon, dtype=float), frac * obj.radius)
        return (
            TargetRegion("polygon", surf.height, surf.height + obj.below + clearance, polygon=poly, reference_id=ref.id, relation=rel.kind),
            obj,
        )
    rest = scene.table_height + obj.below + clearance
    if rel is not None:
        ref = object_geometry(scene.object(rel.reference))
        p = resolve_params(rel)
        min_gap = float(p.get("min_gap", 0.0))
        max_gap = float(p.get("max_gap", min_gap + band_width))
        if rel.kind == "away_from":
            max_gap = min_gap + band_width
        if rel.kind in ("aligned_with",):
            min_gap, max_gap = 0.0, 0.08
        base = ref.radius + obj.radius
        direction = relation_direction(rel, scene, base_yaw)
        heading = None if direction is None else float(math.atan2(direction[1], direction[0]))
        return (
            TargetRegion(
                "band",
                scene.table_height,
                rest,
                center=ref.centroid[:2].copy(),
                r_min=max(base + min_gap, 0.0),
                r_max=max(base + max_gap, base + min_gap + 1e-3),
                heading=heading,
                half_angle=math.radians(sector_half_angle_deg) if heading is not None else math.pi,
                reference_id=ref.id,
                relation=rel.kind,
            ),
            obj,
        )
    lo, hi = np.asarray(scene.workspace.lower, dtype=float), np.asarray(scene.workspace.upper, dtype=float)
    box = np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]])
    return TargetRegion("polygon", scene.table_height, rest, polygon=_inset(box, obj.radius), relation=None), obj
