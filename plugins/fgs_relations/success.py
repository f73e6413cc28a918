"""The first-party relations' success tests on a simulator's true final state.

``inside`` and ``on`` judge the moved object against the target region the task declares in
the reference's frame (``FinalState.region``): its centroid over the region's footprint (a box
or a cylinder), with ``tolerances["fully_inside"]`` every hull vertex too (within
``footprint_tolerance``); then, for ``inside``, the centroid between the floor (less 5 mm) and
the rim (plus ``rim_tolerance``); for ``on``, the lowest hull vertex within 1 cm below and
``on_height_tolerance`` above the region's floor. The kinds beside a reference judge the
footprints (the x,y convex hulls of the true hulls): ``near``/``next_to`` a clearance band,
``away_from`` a least clearance, the directional kinds a clearance along the direction in the
relation's frame (the robot's, or a camera's at its true pose) and a sideways offset, each
resting on the table, all through the measures the energies use
(``fgs_core.geometry.placement.footprint_clearance``, ``directional_offsets``, ``side_anchor``); ``upright`` the tilt of the
object's own vertical. ``footprint_tolerance`` widens every band. Stability (the object at rest)
is the simulator's own part of the test. numpy and the core's geometry only.
"""

from __future__ import annotations

import numpy as np

from fgs_core.relations import FinalState

__all__ = ["holds_inside", "holds_on", "over_region", "holds_band", "holds_away", "holds_direction", "holds_upright", "footprint_gap"]


def over_region(region, pts: np.ndarray, grow: float) -> np.ndarray:
    """(n,) mask of reference-frame points whose x,y lie over the region's footprint grown by
    ``grow`` (m)."""
    ctr = np.asarray(region["center"], dtype=float)
    d = pts[:, :2] - ctr
    if region["kind"] == "cylinder":
        return np.hypot(d[:, 0], d[:, 1]) <= region["radius"] + grow
    h = np.asarray(region["half_extents"], dtype=float) + grow
    return np.all(np.abs(d) <= h, axis=1)


def _over(state: FinalState) -> tuple[bool, np.ndarray, np.ndarray]:
    if state.region is None:
        raise ValueError("inside/on are judged against the task's target region, and this state has none")
    c, verts = state.in_reference_frame()
    s = state.tolerances
    if not over_region(state.region, c[None], 0.0)[0]:
        return False, c, verts
    if s.get("fully_inside") and not np.all(over_region(state.region, verts, float(s.get("footprint_tolerance", 0.0)))):
        return False, c, verts
    return True, c, verts


def holds_inside(state: FinalState, params: dict) -> bool:
    ok, c, _ = _over(state)
    reg, s = state.region, state.tolerances
    return bool(ok and reg["z_floor"] - 0.005 <= c[2] <= reg["z_rim"] + float(s.get("rim_tolerance", 0.0)))


def holds_on(state: FinalState, params: dict) -> bool:
    ok, _, verts = _over(state)
    reg, s = state.region, state.tolerances
    low = float(verts[:, 2].min())
    return bool(ok and reg["z_floor"] - 0.01 <= low <= reg["z_floor"] + float(s.get("on_height_tolerance", 0.0)))


# --------------------------------------------------------------------------- on the table, beside the reference


def _footprint(vertices: np.ndarray) -> np.ndarray:
    from fgs_core.geometry.polygons import convex_hull_2d

    return convex_hull_2d(np.asarray(vertices, dtype=float)[:, :2])


def footprint_gap(state: FinalState) -> float:
    """The horizontal clearance (m) between the object's and the reference's footprints (the
    x,y convex hulls of their hulls), 0 when they overlap: ``fgs_core.geometry.placement.footprint_clearance``,
    the measure the energies use on candidates."""
    from fgs_core.geometry.placement import footprint_clearance

    return float(footprint_clearance(_footprint(state.object_vertices)[None], _footprint(state.reference_vertices))[0])


def _on_the_table(state: FinalState) -> bool:
    low = float(np.asarray(state.object_vertices)[:, 2].min())
    tol = float(state.tolerances.get("on_height_tolerance", 0.015))
    return state.table_height - 0.01 <= low <= state.table_height + tol


def _slack(state: FinalState) -> float:
    return float(state.tolerances.get("footprint_tolerance", 0.0))


def holds_band(state: FinalState, params: dict) -> bool:
    """``near``/``next_to``: resting on the table with its footprint's clearance to the
    reference's in [min_gap, max_gap] (less/plus ``footprint_tolerance``); with ``side``, the
    distance of its centre (the mean of its hull's vertices) from that side's anchor
    (``fgs_core.geometry.placement.side_anchor``) in that band instead."""
    if not _on_the_table(state):
        return False
    if params.get("side") is not None:
        from fgs_core.geometry.placement import side_anchor
        from fgs_core.relations import direction_of

        ref = np.asarray(state.reference_vertices, dtype=float)
        centre = ref[:, :2].mean(axis=0)
        if params["side"] not in ("", "center"):
            fwd, left = state.frame_axes(str(params.get("frame", "robot")))
            centre = side_anchor(_footprint(ref), centre, direction_of(params["side"], fwd, left), params["side_fraction"])
        dist = float(np.linalg.norm(np.asarray(state.object_vertices, dtype=float)[:, :2].mean(axis=0) - centre))
        return bool(params["min_gap"] - _slack(state) <= dist <= params["max_gap"] + _slack(state))
    gap = footprint_gap(state)
    return bool(params["min_gap"] - _slack(state) <= gap <= params["max_gap"] + _slack(state))


def holds_away(state: FinalState, params: dict) -> bool:
    """``away_from``: at least ``min_gap`` of clearance between the footprints."""
    return bool(footprint_gap(state) >= params["min_gap"] - _slack(state))


def holds_direction(side: str):
    """The success test of a directional kind: resting on the table, beyond the reference along
    the direction (robot frame: the base's yaw) by a clearance in [min_gap, max_gap], and not
    more than its half width + ``lateral_slack`` to the side."""
    from fgs_core.geometry.placement import directional_offsets
    from fgs_core.relations import direction_of

    def holds(state: FinalState, params: dict) -> bool:
        if not _on_the_table(state):
            return False
        fwd, left = state.frame_axes(str(params.get("frame", "robot")))
        a, b = _footprint(state.object_vertices), _footprint(state.reference_vertices)
        gap, lateral, half_width = (float(np.asarray(x).ravel()[0]) for x in directional_offsets(a[None], b, direction_of(side, fwd, left)))
        slack = _slack(state)
        return bool(params["min_gap"] - slack <= gap <= params["max_gap"] + slack
                    and lateral <= half_width + params["lateral_slack"] + slack)

    holds.__name__ = f"holds_{side}"
    return holds


def holds_upright(state: FinalState, params: dict) -> bool:
    """``upright``: the object's own vertical (its frame's z axis) within ``max_tilt_deg`` of
    the world's."""
    z = np.asarray(state.object_pose, dtype=float)[:3, 2]
    tilt = float(np.degrees(np.arccos(np.clip(z[2] / max(np.linalg.norm(z), 1e-12), -1.0, 1.0))))
    return tilt <= params["max_tilt_deg"]
