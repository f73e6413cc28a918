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
