"""Suction grasps from an object's reconstructed points (never the simulator's ground truth).

A grasp is the world pose of the tool centre point (TCP, the cup's tip) at first contact: its
z axis is the approach direction (pointing into the object), its origin the contact point on
the object's top surface. Pure numpy; frames are the world's.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy as np
from scipy.spatial.transform import Rotation


@dataclass(frozen=True)
class Grasp:
    """A suction grasp: ``T_world_tcp`` at contact (4x4), the contact point and outward surface
    normal estimate (world), the tilt of the approach from vertical (rad), the horizontal
    clearance (m) to the nearest other object's points and a ranking cost (lower is better)."""

    T_world_tcp: np.ndarray
    contact: np.ndarray
    normal: np.ndarray
    tilt: float
    clearance: float
    cost: float
    kind: str = "top"
    info: dict = field(default_factory=dict)


def tool_down_rotation(yaw: float) -> np.ndarray:
    """Rotation of a TCP whose z axis points straight down (world -z), turned by ``yaw`` about
    the vertical: x axis = (cos yaw, sin yaw, 0)."""
    return Rotation.from_euler("z", yaw).as_matrix() @ np.diag([1.0, -1.0, -1.0])


def robust_top(z: np.ndarray, band: float = 0.005, support: float = 0.3, percentile: float = 90.0) -> float:
    """Height of the highest well-supported surface in a set of heights (m).

    A height counts when at least ``support`` times as many points lie within ``band`` below
    it as in the densest such band (and at least 3), so isolated outliers above the surface
    (flying pixels) are skipped; the result is the ``percentile`` of z within that band.
    """
    zs = np.sort(np.asarray(z, dtype=float))[::-1]
    if len(zs) < 3:
        return float(np.median(zs))
    below = np.searchsorted(-zs, -(zs - band), side="right") - np.arange(len(zs))
    need = max(3.0, support * float(below.max()))
    i = int(np.argmax(below >= need))
    top = zs[i]
    inside = zs[(zs <= top) & (zs >= top - band)]
    return float(np.percentile(inside, percentile))


def top_contact(
    points: np.ndarray, radius: float = 0.015, percentile: float = 90.0, min_points: int = 8, top_band: float = 0.01
) -> tuple[np.ndarray, np.ndarray]:
    """Contact point on the top surface near the xy centre, and its surface normal.

    The xy centre is the middle of the (5th to 95th percentile) xy extent of the points within
    ``top_band`` of the object's top; the height is that of the
    highest well-supported surface (``robust_top``, with ``percentile`` inside its band) among
    the points within ``radius`` of it (widened until ``min_points`` are inside), so noisy
    points above the surface do not lift the contact. The normal is the smallest principal
    axis of the points near the contact, oriented up.
    """
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    # the xy centre of the top: the middle of the 5th-95th percentile extent of the points near
    # the object's top (the median of all points leans toward the sides the cameras saw most)
    top_all = robust_top(p[:, 2], percentile=50.0)
    cap = p[p[:, 2] >= top_all - top_band]
    cap = cap if len(cap) >= 3 else p
    centre = 0.5 * (np.percentile(cap[:, :2], 5, axis=0) + np.percentile(cap[:, :2], 95, axis=0))
    d = np.linalg.norm(p[:, :2] - centre, axis=1)
    r = radius
    near = d <= r
    while near.sum() < min(min_points, len(p)):
        r *= 1.5
        near = d <= r
    z = robust_top(p[near, 2], percentile=percentile)
    contact = np.array([centre[0], centre[1], z])
    # normal from the points near the contact, in 3D
    d3 = np.linalg.norm(p - contact, axis=1)
    local = p[d3 <= max(2 * r, 0.02)]
    normal = np.array([0.0, 0.0, 1.0])
    if len(local) >= 6:
        c = local - local.mean(axis=0)
        _, s, vt = np.linalg.svd(c, full_matrices=False)
        n = vt[-1]
        if n[2] < 0:
            n = -n
        # trust the fit only for a reasonably flat, well-spread patch
        if s[-1] < 0.5 * s[-2]:
            normal = n / np.linalg.norm(n)
    return contact, normal


def horizontal_clearance(point: np.ndarray, obstacles: np.ndarray | None, tree=None) -> float:
    """Distance in xy from ``point`` to the nearest obstacle point (m); ``tree`` is an optional
    ``scipy.spatial.cKDTree`` over the obstacles' xy."""
    if obstacles is None or len(obstacles) == 0:
        return float("inf")
    if tree is not None:
        return float(tree.query(np.asarray(point, dtype=float)[:2])[0])
    o = np.asarray(obstacles, dtype=float).reshape(-1, 3)
    return float(np.min(np.linalg.norm(o[:, :2] - point[:2], axis=1)))


def suction_grasps(
    points: np.ndarray,
    obstacles: np.ndarray | None = None,
    *,
    yaw: float = 0.0,
    tilts_deg: Sequence[float] = (15.0, 30.0),
    tilt_directions: int = 4,
    contact_radius: float = 0.015,
    z_percentile: float = 90.0,
    clearance_target: float = 0.06,
) -> list[Grasp]:
    """Suction grasp candidates on an object's top surface, best first.

    One top-down grasp at the top contact (z axis straight down, x axis at ``yaw``), then tilted
    ones: the approach axis leaning by each of ``tilts_deg`` toward ``tilt_directions``
    azimuths (the cup then comes in from the opposite side). Ranked by tilt (prefer vertical),
    by deviation from the estimated surface normal and by clearance to ``obstacles`` (the other
    objects' points); the planner re-ranks by reachability.
    """
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    if len(p) == 0:
        return []
    contact, normal = top_contact(p, radius=contact_radius, percentile=z_percentile)
    R0 = tool_down_rotation(yaw)
    options: list[tuple[np.ndarray, float, str]] = [(R0, 0.0, "top")]
    for tilt in tilts_deg:
        t = np.deg2rad(float(tilt))
        for k in range(int(tilt_directions)):
            az = yaw + 2 * np.pi * k / max(1, int(tilt_directions))
            axis = np.array([-np.sin(az), np.cos(az), 0.0])  # horizontal axis to lean about
            R = Rotation.from_rotvec(axis * t).as_matrix() @ R0
            options.append((R, t, f"tilt{int(round(tilt))}_{k}"))
    tree = None
    if obstacles is not None and len(obstacles):
        from scipy.spatial import cKDTree

        tree = cKDTree(np.asarray(obstacles, dtype=float).reshape(-1, 3)[:, :2])
    out: list[Grasp] = []
    for R, tilt, kind in options:
        approach = R[:, 2]  # into the object
        # the cup's body extends back along -approach; sample its axis for clearance
        back = contact - approach * 0.10
        clear = min(horizontal_clearance(contact, obstacles, tree), horizontal_clearance(back, obstacles, tree))
        normal_dev = float(np.arccos(np.clip(-approach @ normal, -1.0, 1.0)))
        cost = tilt + 0.5 * normal_dev + max(0.0, clearance_target - clear) * 10.0
        T = np.eye(4)
        T[:3, :3] = R
        T[:3, 3] = contact
        out.append(Grasp(T, contact.copy(), normal.copy(), tilt, clear, cost, kind, {"normal_deviation": normal_dev}))
    out.sort(key=lambda g: g.cost)
    return out


def parallel_grasps(
    points: np.ndarray,
    obstacles: np.ndarray | None = None,
    *,
    yaw: float = 0.0,
    max_opening: float = 0.08,
    finger_depth: float = 0.02,
    finger_clearance: float = 0.01,
    floor: float = 0.0,
    floor_clearance: float = 0.02,
    tilts_deg: Sequence[float] = (15.0,),
    clearance_target: float = 0.06,
) -> list[Grasp]:
    """Parallel-jaw grasps across the object's narrow horizontal axis, best first.

    The TCP is the point between the fingertips: its z axis the approach (straight down, or
    leaning by ``tilts_deg`` within the plane across the jaws), its y axis the closing
    direction. The jaws close across the narrow principal axis of the points' footprint (then
    the long one, if it fits too), ``finger_depth`` below the robust top but at least ``floor_clearance``
    above ``floor`` (fingertips reach a little beyond the TCP). A grasp is kept only when the width across the jaws plus ``finger_clearance`` on
    each side fits within ``max_opening``; ``info["opening"]`` is the opening to command (m).
    Of the two symmetric yaws, the one nearer ``yaw`` is used.
    """
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    if len(p) < 3:
        return []
    top = robust_top(p[:, 2], percentile=50.0)
    xy = p[:, :2]
    mean = xy.mean(axis=0)
    _, _, vt = np.linalg.svd(xy - mean, full_matrices=False)
    long_axis, narrow_axis = vt[0], vt[1]
    proj = {k: (xy - mean) @ a for k, a in (("long", long_axis), ("narrow", narrow_axis))}
    lo = {k: np.percentile(v, 2) for k, v in proj.items()}
    hi = {k: np.percentile(v, 98) for k, v in proj.items()}
    centre_xy = mean + long_axis * (lo["long"] + hi["long"]) / 2 + narrow_axis * (lo["narrow"] + hi["narrow"]) / 2
    bottom = float(np.percentile(p[:, 2], 2))
    z = max(top - min(finger_depth, 0.6 * (top - bottom)), floor + floor_clearance)
    centre = np.array([centre_xy[0], centre_xy[1], z])
    tree = None
    if obstacles is not None and len(obstacles):
        from scipy.spatial import cKDTree

        tree = cKDTree(np.asarray(obstacles, dtype=float).reshape(-1, 3)[:, :2])
    out: list[Grasp] = []
    for name, close_axis in (("narrow", narrow_axis), ("long", long_axis)):
        width = float(hi[name] - lo[name])
        opening = width + 2 * finger_clearance
        if opening > max_opening:
            continue
        # TCP y along the closing axis, z down; of the two yaws choose the one nearer ``yaw``
        y_axis = np.array([close_axis[0], close_axis[1], 0.0])
        best = None
        for sign in (1.0, -1.0):
            yv = sign * y_axis
            zv = np.array([0.0, 0.0, -1.0])
            xv = np.cross(yv, zv)
            a = np.arctan2(xv[1], xv[0])
            d = abs((a - yaw + np.pi) % (2 * np.pi) - np.pi)
            if best is None or d < best[0]:
                best = (d, np.column_stack([xv, yv, zv]))
        R0 = best[1]
        for tilt in (0.0, *[float(t) for t in tilts_deg]):
            for side in ((1.0,) if tilt == 0.0 else (1.0, -1.0)):
                R = Rotation.from_rotvec(R0[:, 1] * side * np.deg2rad(tilt)).as_matrix() @ R0
                T = np.eye(4)
                T[:3, :3] = R
                T[:3, 3] = centre
                # fingers reach out along the closing axis: clearance from their tips
                tips = [centre + R[:, 1] * (opening / 2 + 0.01), centre - R[:, 1] * (opening / 2 + 0.01)]
                clear = min(horizontal_clearance(t, obstacles, tree) for t in tips)
                cost = np.deg2rad(tilt) + 0.3 * opening / max_opening + (0.0 if name == "narrow" else 0.2) + max(0.0, clearance_target - clear) * 10.0
                kind = f"parallel_{name}" + (f"_tilt{int(round(tilt))}{'+' if side > 0 else '-'}" if tilt else "")
                out.append(Grasp(T, centre.copy(), np.array([0.0, 0.0, 1.0]), np.deg2rad(tilt), clear, float(cost), kind,
                                 {"opening": opening, "width": width}))
    out.sort(key=lambda g: g.cost)
    return out


def _local_patch(p: np.ndarray, xy: np.ndarray, radius: float, min_points: int, percentile: float):
    """Height and upward normal of the object's top surface around ``xy`` (the points within
    ``radius`` in xy, as in ``top_contact``); None when fewer than ``min_points`` lie there."""
    d = np.linalg.norm(p[:, :2] - xy, axis=1)
    near = d <= radius
    if near.sum() < min_points:
        return None
    z = robust_top(p[near, 2], percentile=percentile)
    contact = np.array([xy[0], xy[1], z])
    local = p[np.linalg.norm(p - contact, axis=1) <= max(2 * radius, 0.02)]
    normal = np.array([0.0, 0.0, 1.0])
    if len(local) >= 6:
        _, s, vt = np.linalg.svd(local - local.mean(axis=0), full_matrices=False)
        n = vt[-1] if vt[-1][2] >= 0 else -vt[-1]
        if s[-1] < 0.5 * s[-2]:
            normal = n / np.linalg.norm(n)
    return contact, normal


def rising_clearance(point: np.ndarray, obstacles: np.ndarray | None, above: float, tree=None, heights=None) -> float:
    """Distance in xy from ``point`` to the nearest obstacle point higher than ``above`` (m):
    what a tool coming down onto ``point`` from above can meet (lower neighbours cannot)."""
    if obstacles is None or len(obstacles) == 0:
        return float("inf")
    o = np.asarray(obstacles, dtype=float).reshape(-1, 3)
    high = o[o[:, 2] > above]
    if len(high) == 0:
        return float("inf")
    return float(np.min(np.linalg.norm(high[:, :2] - np.asarray(point, dtype=float)[:2], axis=1)))


def spread_suction_grasps(
    points: np.ndarray,
    obstacles: np.ndarray | None = None,
    *,
    yaw: float = 0.0,
    along: Sequence[float] = (0.0, -0.5, 0.5),
    across: Sequence[float] = (0.0, -0.5, 0.5),
    min_offset: float = 0.008,
    tilts_deg: Sequence[float] = (15.0, 30.0),
    tilt_directions: int = 4,
    contact_radius: float = 0.015,
    z_percentile: float = 90.0,
    min_points: int = 8,
    tool_radius: float = 0.02,
    tool_length: float = 0.10,
    wrist_radius: float = 0.06,
    clearance_target: float = 0.01,
    offset_cost: float = 2.0,
) -> list[Grasp]:
    """Suction grasps spread over the object's top, ranked by the room around their approach.

    Contact points on a grid of the footprint's principal axes: ``along`` and ``across`` are
    fractions of the half-extent (5th to 95th percentile) along the long and the narrow axis
    (an offset under ``min_offset`` m is left out as the centre again). Each point takes the
    height and normal of the top surface within ``contact_radius`` (``min_points`` at least,
    else it is off the object). Every point has the top-down grasp and the tilted ones of
    ``suction_grasps``. A grasp's clearance is the xy room (m) from its approach line to the
    other objects' points that rise above it: around the tool (a cylinder of ``tool_radius``,
    ``tool_length`` long) the points above the contact, around the wrist beyond it
    (``wrist_radius``) the points above the tool's back end; the tighter of the two margins is
    ``Grasp.clearance``. Ranked by tilt, deviation from the surface normal, a penalty when the
    clearance is under ``clearance_target``, and ``offset_cost`` per metre off the centre.
    """
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    if len(p) == 0:
        return []
    centre_contact, _ = top_contact(p, radius=contact_radius, percentile=z_percentile)
    xy = p[:, :2]
    mean = xy.mean(axis=0)
    _, _, vt = np.linalg.svd(xy - mean, full_matrices=False) if len(p) >= 2 else (None, None, np.eye(2))
    axes = (vt[0], vt[1])
    half = []
    for a in axes:
        proj = (xy - centre_contact[:2]) @ a
        half.append(0.5 * float(np.percentile(proj, 95) - np.percentile(proj, 5)))
    spots: list[tuple[np.ndarray, str]] = []
    seen: list[np.ndarray] = []
    for fa in along:
        for fc in across:
            off = axes[0] * fa * half[0] + axes[1] * fc * half[1]
            if (fa or fc) and np.linalg.norm(off) < min_offset:
                continue
            q = centre_contact[:2] + off
            if any(np.linalg.norm(q - s) < min_offset for s in seen):
                continue
            seen.append(q)
            spots.append((q, "c" if not (fa or fc) else f"a{fa:+.2f}c{fc:+.2f}"))
    obst = None if obstacles is None or len(obstacles) == 0 else np.asarray(obstacles, dtype=float).reshape(-1, 3)
    R0 = tool_down_rotation(yaw)
    rotations: list[tuple[np.ndarray, float, str]] = [(R0, 0.0, "top")]
    for tilt in tilts_deg:
        t = np.deg2rad(float(tilt))
        for k in range(int(tilt_directions)):
            az = yaw + 2 * np.pi * k / max(1, int(tilt_directions))
            axis = np.array([-np.sin(az), np.cos(az), 0.0])
            rotations.append((Rotation.from_rotvec(axis * t).as_matrix() @ R0, t, f"tilt{int(round(tilt))}_{k}"))
    out: list[Grasp] = []
    for q, name in spots:
        if name == "c":
            contact, normal = top_contact(p, radius=contact_radius, percentile=z_percentile)
        else:
            patch = _local_patch(p, q, contact_radius, min_points, z_percentile)
            if patch is None:
                continue
            contact, normal = patch
        off_centre = float(np.linalg.norm(contact[:2] - centre_contact[:2]))
        for R, tilt, kind in rotations:
            approach = R[:, 2]
            back = contact - approach * tool_length
            # the tool's room: obstacle points above the contact, from the contact and the tool's back end
            tool_room = min(rising_clearance(contact, obst, contact[2] + 0.003), rising_clearance(back, obst, contact[2] + 0.003)) - tool_radius
            # the wrist's room: points above the tool's back end, around the line above it
            wrist_room = rising_clearance(back, obst, back[2] - 0.02) - wrist_radius
            clear = min(tool_room, wrist_room)
            normal_dev = float(np.arccos(np.clip(-approach @ normal, -1.0, 1.0)))
            cost = tilt + 0.5 * normal_dev + max(0.0, clearance_target - clear) * 10.0 + offset_cost * off_centre
            T = np.eye(4)
            T[:3, :3] = R
            T[:3, 3] = contact
            out.append(Grasp(T, contact.copy(), normal.copy(), tilt, clear, float(cost), f"{kind}@{name}",
                             {"normal_deviation": normal_dev, "tool_room_m": tool_room, "wrist_room_m": wrist_room, "off_centre_m": off_centre}))
    out.sort(key=lambda g: g.cost)
    return out
