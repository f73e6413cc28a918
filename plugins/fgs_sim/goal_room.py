"""Whether a drawn layout leaves the task's goal any room: a free spot on the table where the
manipulated object, placed there, would pass the goal's own success test.

A beside-the-reference goal ("behind the cup", "next to the bowl") can be made impossible by
the layout alone: a distractor standing in the whole band behind the cup, or the band running
off the workspace. Such a trial measures nothing about the method, so ``env=sim`` draws the
layout again (``SimEnvConfig.require_goal_room``). The test is the relation kind's registered
``holds`` on a ``FinalState`` of the object resting on the table at the spot; the spot is free
when the object's footprint keeps ``clearance`` metres from every other object but itself (it
is the one that moves) and does not overlap the reference. Goals that rest on their reference (``inside``, ``on``) and goals
without a reference are always given room here: the reference's own interior or top is the
room, and the layout cannot take it.

Units: metres, radians; frame: the world (the table top is z = 0, x forward from the robot).
"""

from __future__ import annotations

import math
from typing import Mapping

import numpy as np

from fgs_sim.task import placed_footprint

__all__ = ["goal_has_room", "spots_to_try"]


def _pose(x: float, y: float, z: float, yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    T = np.eye(4)
    T[:2, :2] = [[c, -s], [s, c]]
    T[:3, 3] = [x, y, z]
    return T


def spots_to_try(centre: np.ndarray, reach: float, lower: np.ndarray, upper: np.ndarray, step: float) -> np.ndarray:
    """(K,2) grid points ``step`` apart within ``reach`` of ``centre`` and inside the
    workspace's x,y box, nearest first."""
    n = int(math.ceil(reach / step))
    g = np.arange(-n, n + 1) * step
    pts = np.stack(np.meshgrid(g, g, indexing="ij"), axis=-1).reshape(-1, 2)
    pts = pts[np.hypot(pts[:, 0], pts[:, 1]) <= reach] + np.asarray(centre, dtype=float)[:2]
    inside = np.all((pts >= np.asarray(lower, float)[:2]) & (pts <= np.asarray(upper, float)[:2]), axis=1)
    pts = pts[inside]
    return pts[np.argsort(np.hypot(*(pts - np.asarray(centre, float)[:2]).T), kind="stable")]


def goal_has_room(
    task,
    layout: Mapping[str, tuple[float, float, float]],
    footprints: Mapping[str, np.ndarray],
    hulls: Mapping[str, np.ndarray],
    cameras: Mapping[str, np.ndarray] | None = None,
    clearance: float = 0.01,
    step: float = 0.01,
    yaws: int = 4,
) -> bool:
    """True when some spot lets the task's manipulated object meet its goal in ``layout``.

    ``task`` is an ``fgs_sim.task.TaskDef``; ``layout[name]`` the (x, y, yaw) of each active
    object; ``footprints[name]`` its convex CCW footprint (M,2) and ``hulls[name]`` its convex
    hull's vertices (N,3), both in its own frame; ``cameras`` the world-from-camera poses a
    ``frame='camera:NAME'`` relation is judged in. Spots are tried ``step`` apart within the
    band's reach of the reference, each at ``yaws`` yaws, nearest the reference first; the
    answer comes at the first spot that is free and passes the test.
    """
    from fgs_core.geometry.placement import convex_clearance
    from fgs_core.relations import FinalState, relation_kind

    kind = relation_kind(task.relation)
    if kind.support is not None or not kind.needs_reference or kind.holds is None:
        return True
    params = dict(task.relation_params)
    obj, ref = task.target_object, task.reference
    fp, hull = np.asarray(footprints[obj], float), np.asarray(hulls[obj], float)
    z_rest = -float(hull[:, 2].min())  # resting on the table top, z = 0
    rx, ry, ryaw = layout[ref]
    ref_hull = np.asarray(hulls[ref], float)
    ref_pose = _pose(rx, ry, -float(ref_hull[:, 2].min()), ryaw)
    # how far from the reference's centre a spot of the goal can lie at most
    max_gap = float(params.get("max_gap") or 0.0)
    if not math.isfinite(max_gap) or max_gap <= 0.0:  # away_from: no upper bound, the table is the limit
        max_gap = float(np.max(np.asarray(task.workspace_upper[:2]) - np.asarray(task.workspace_lower[:2])))
    reach = max_gap + float(np.hypot(*fp.T).max()) + float(np.hypot(*ref_hull[:, :2].T).max())
    spots = spots_to_try(np.array([rx, ry]), reach, task.workspace_lower, task.workspace_upper, step)
    # every other object keeps ``clearance``; the reference only may be touched (its own test
    # says how near the goal wants it)
    r_obj = float(np.hypot(*fp.T).max())
    others = []
    for n in layout:
        if n != obj:
            poly = placed_footprint(footprints[n], *layout[n])
            others.append((poly, np.asarray(layout[n][:2], float), float(np.hypot(*np.asarray(footprints[n], float).T).max()), 0.0 if n == ref else clearance))
    tolerances = dict(task.success)
    for yaw in np.arange(yaws) * (math.pi / max(yaws, 1)):
        for chunk in np.array_split(spots, max(1, int(math.ceil(len(spots) / 64)))):
            free = np.ones(len(chunk), dtype=bool)
            for poly, centre, r_other, keep in others:
                # only spots whose bounding circles come near the other object need the polygons
                near = free & (np.hypot(*(chunk - centre).T) < r_obj + r_other + keep)
                if near.any():
                    polys = np.stack([placed_footprint(fp, x, y, yaw) for x, y in chunk[near]])
                    free[near] = convex_clearance(polys, poly) >= keep
            for x, y in chunk[free]:
                state = FinalState(
                    object_pose=_pose(x, y, z_rest, yaw),
                    object_hull=hull,
                    reference_pose=ref_pose,
                    reference_hull=ref_hull,
                    tolerances=tolerances,
                    table_height=0.0,
                    base_yaw=0.0,
                    cameras=dict(cameras or {}),
                )
                if kind.holds(state, params):
                    return True
    return False
