"""``scorer=support``: placement stability from the object's footprint over its support."""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from fgs_core.config import component_options
from fgs_core.types import Candidate, Scene, TaskSpec

from fgs_scorers.base import BatchScorer
from fgs_scorers.common import TermTable, moved_geometry, target_support
from fgs_core.geometry.placement import polygon_signed_distance
from fgs_scorers.config import SupportScorerConfig

__all__ = ["SupportScorer"]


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

    Candidates with Phi_support > ``reject_above`` are infeasible (None: never).
    """

    name = "support"

    def __init__(self, **options: Any) -> None:
        """``options``: the fields of ``fgs_scorers.config.SupportScorerConfig``, declared there once."""
        o = self.options = component_options(SupportScorerConfig, options, "scorer=support")
        self.margin, self.height_tol = o.margin, o.height_tol
        self.w = dict(com=o.w_com, overhang=o.w_overhang, tilt=o.w_tilt, gap=o.w_gap, room=o.w_room)
        self.preferred_room = o.preferred_room
        self.reject_above = None if o.reject_above is None else o.reject_above

    def score_table(self, scene: Scene, task: TaskSpec, candidates: Sequence[Candidate]) -> TermTable:
        g = moved_geometry(scene, task, candidates)
        surf, _ = target_support(scene, task)
        com = np.maximum(polygon_signed_distance(surf.polygon, g.centroid[:, :2]) + self.margin, 0.0)
        sd_foot = g.footprint_distance(surf.polygon)
        overhang = (sd_foot > 0).mean(axis=1)
        room = np.maximum(self.preferred_room + sd_foot.max(axis=1), 0.0)
        tilt = g.tilt
        gap = np.maximum(np.abs(g.bottom - surf.height) - self.height_tol, 0.0)
        half_h = 0.5 * (g.obj.above + g.obj.below)
        total = (
            self.w["com"] * com
            + self.w["overhang"] * overhang * g.obj.radius
            + self.w["tilt"] * tilt * half_h
            + self.w["gap"] * gap
            + self.w["room"] * room
        )
        k = len(candidates)
        table = TermTable(
            total=total,
            terms={
                "Phi_support": total,
                "support_com_m": com,
                "support_overhang": overhang,
                "support_tilt_rad": tilt,
                "support_gap_m": gap,
                "support_room_m": room,
            },
            feasible=np.ones(k, dtype=bool),
            reasons=[""] * k,
        )
        if self.reject_above is not None:
            table.reject(
                total > self.reject_above,
                lambda i: f"unstable support: Phi_support={total[i]:.3f} (com {com[i]*100:.1f} cm out, "
                f"overhang {overhang[i]:.0%}, tilt {np.degrees(tilt[i]):.0f} deg, gap {gap[i]*100:.1f} cm)",
            )
        return table
