"""``scorer=support``: placement stability from the object's footprint over its support."""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from fgs_core.config import component_options
from fgs_core.geometry.placement import polygon_signed_distance
from fgs_core.types import Candidate, Scene, TaskSpec
from fgs_scorers.base import BatchScorer
from fgs_scorers.common import TermTable, moved_geometry, target_support
from fgs_scorers.config import SupportScorerConfig

__all__ = ["SupportScorer", "footprint_area_samples", "support_coverage"]


def footprint_area_samples(polygon: np.ndarray, n: int = 100) -> np.ndarray:
    """About ``n`` x,y points spread evenly over the area of the convex ``polygon`` (a square
    lattice cut to it; the polygon's vertices when it is too thin for any)."""
    from fgs_core.geometry.polygons import points_in_polygon

    poly = np.asarray(polygon, dtype=float)
    lo, hi = poly.min(axis=0), poly.max(axis=0)
    area = 0.5 * abs(float(np.dot(poly[:, 0], np.roll(poly[:, 1], -1)) - np.dot(poly[:, 1], np.roll(poly[:, 0], -1))))
    step = max(float(np.sqrt(area / max(n, 1))), 1e-4)
    xs = np.arange(lo[0] + step / 2, hi[0], step)
    ys = np.arange(lo[1] + step / 2, hi[1], step)
    grid = np.stack(np.meshgrid(xs, ys), axis=-1).reshape(-1, 2)
    inside = grid[points_in_polygon(grid, poly)] if len(grid) else grid
    return inside if len(inside) >= 3 else poly


def support_coverage(g, polygon: np.ndarray, samples: np.ndarray, tolerance: float = 0.0) -> np.ndarray:
    """(K,) the fraction of the moved footprint's area over ``polygon``: ``samples`` (M,2), area
    samples of the object's footprint at its current pose, moved by each candidate's x,y part;
    a sample within ``tolerance`` (m) outside the polygon counts as over it."""
    T = np.asarray(g.T, dtype=float)
    moved = np.einsum("kij,mj->kmi", T[:, :2, :2], samples) + T[:, None, :2, 3]
    return (polygon_signed_distance(np.asarray(polygon, dtype=float), moved) <= tolerance).mean(axis=1)


class SupportScorer(BatchScorer):
    """Phi_support (m) = w_com * com + w_overhang * overhang * radius + w_tilt * tilt *
    half_height + w_gap * gap + w_room * room, over the surface the object is meant to rest on (the
    reference's container floor or flat surface for ``inside``/``on``, else the table):

    * ``support_com_m``: how far the centroid (the centre of mass, for a uniform object) lies
      outside the support polygon shrunk by ``margin`` (m);
    * ``support_overhang``: the fraction of the footprint outside the polygon (0..1);
    * ``support_tilt_rad``: the tilt of the object's vertical (rad);
    * ``support_gap_m``: |bottom - surface height| beyond ``height_tol`` (a floating or sunk
      object; m);
    * ``support_room_m``: how much less than ``preferred_room`` (m) the footprint's nearest
      point is from the polygon's edge (a container's walls, a tray's rim). A small, smooth
      preference for placements with room to spare: it orders the many candidates the hinge
      terms above all score 0, so the choice among them is stable under small changes of the
      scene (a re-observed container) and leaves room for the error of a real placement.

    ``support_uncovered`` (0..1): the fraction of the footprint's area not over the support
    polygon (area samples of the object's x,y hull, not its outline). A candidate covering less than
    ``min_coverage`` is infeasible: half an object hanging over a box's edge is a forecast a
    person rejects, though its centroid may still be over the box (null: never rejected).
    Footprint points within ``coverage_tolerance`` (m) outside the polygon count as covered: a
    footprint measured from points is wider than the object (the sides an oblique view sees,
    depth noise at its outline), by up to about a centimetre a side, where a support's top,
    measured from its top cells, is not; without it a block on a block of its own size is
    rejected as overhanging.

    Candidates with Phi_support > ``reject_above`` are infeasible (None: never).
    """

    name = "support"

    def __init__(self, **options: Any) -> None:
        """``options``: the fields of ``fgs_scorers.config.SupportScorerConfig``, declared there once."""
        o = self.options = component_options(SupportScorerConfig, options, "scorer=support")
        self.w = dict(com=o.w_com, overhang=o.w_overhang, tilt=o.w_tilt, gap=o.w_gap, room=o.w_room)

    def score_table(self, scene: Scene, task: TaskSpec, candidates: Sequence[Candidate]) -> TermTable:
        g = moved_geometry(scene, task, candidates)
        surf, _ = target_support(scene, task)
        com = np.maximum(polygon_signed_distance(surf.polygon, g.centroid[:, :2]) + self.options.margin, 0.0)
        sd_foot = g.footprint_distance(surf.polygon)
        overhang = (sd_foot > 0).mean(axis=1)
        room = np.maximum(self.options.preferred_room + sd_foot.max(axis=1), 0.0)
        tilt = g.tilt
        gap = np.maximum(np.abs(g.bottom - surf.height) - self.options.height_tol, 0.0)
        half_h = 0.5 * (g.obj.above + g.obj.below)
        coverage = support_coverage(g, surf.polygon, footprint_area_samples(g.obj.polygon), self.options.coverage_tolerance)
        total = (
            self.w["com"] * com
            + self.w["overhang"] * overhang * g.obj.radius
            + self.w["tilt"] * tilt * half_h
            + self.w["gap"] * gap
            + self.w["room"] * room
        )
        table = TermTable.of(total, {
            "Phi_support": total,
            "support_com_m": com,
            "support_overhang": overhang,
            "support_tilt_rad": tilt,
            "support_gap_m": gap,
            "support_room_m": room,
            "support_uncovered": 1.0 - coverage,
        })
        if self.options.min_coverage is not None:
            table.reject(
                coverage < self.options.min_coverage,
                lambda i: f"overhangs its support: {coverage[i]:.0%} of its footprint over it, below min_coverage {self.options.min_coverage:.0%}",
            )
        table.reject_above(
            total, self.options.reject_above,
            lambda i: f"unstable support: Phi_support={total[i]:.3f} (com {com[i]*100:.1f} cm out, "
            f"overhang {overhang[i]:.0%}, tilt {np.degrees(tilt[i]):.0f} deg, gap {gap[i]*100:.1f} cm)",
        )
        return table
