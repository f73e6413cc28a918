"""Refining each camera's x, y and heading by aligning the views with one another
(``refine_cameras.enabled=true``).

Re-levelling on the table (``fgs_core.geometry.extrinsics``) corrects a camera's tilt and height; a
plane says nothing about its horizontal position or its heading (yaw). Those errors show in
what the cameras see together: the sides of the objects. Seen through their reported poses,
two cameras put the same apple a centimetre apart. This module moves each camera, in x, y
and yaw about the middle of the objects seen, so that its points above the table lie on the surfaces
the other cameras see: point-to-plane ICP with three degrees of freedom, each camera against
the union of the others, a few rounds.

Aligning the views with one another fixes where the cameras are relative to each other, not
where the rig is: the average of the corrections is subtracted at the end, so the rig as a
whole stays where its calibration put it (with independent errors, the remaining error is
about that of the average camera, 1/sqrt(n) of one camera's). A correction above the limits,
or one that does not converge, is refused for that camera and recorded; its pose is kept.

``align_to_robot`` does the same for each camera on its own against an absolute reference:
the arm it sees, whose surface at the captured joint state comes from the URDF
(``fgs_core.interfaces.RobotSurface``). Where the arm is in view it fixes the rig's placement
too, which aligning the views with one another cannot.

Assumes the table is horizontal (z up) and the cameras have been levelled first (or were
level). Metres and degrees; world frame. numpy and scipy only.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Sequence

import numpy as np

from fgs_core.geometry.points import backproject
from fgs_core.types import Observation

__all__ = ["align_cameras", "align_to_robot"]


def _object_points(frame, lower: np.ndarray, upper: np.ndarray, table: float, above_m: float, stride: int) -> np.ndarray:
    """World points, through the frame's current pose, of the depth pixels in the workspace
    more than ``above_m`` above the table (the objects)."""
    depth = np.asarray(frame.depth, dtype=float)
    keep = np.zeros(depth.shape, dtype=bool)
    keep[::stride, ::stride] = True
    p, _ = backproject(depth, frame.camera, keep)
    inside = np.all((p >= lower) & (p <= upper), axis=1) & (p[:, 2] > table + above_m)
    return p[inside]


def _normals(points: np.ndarray, k: int = 12) -> tuple[np.ndarray, np.ndarray]:
    """Unit normals of (N,3) points from the PCA of their ``k`` nearest neighbours, and a
    planarity weight in [0,1] (1: a clean surface, 0: a corner or noise)."""
    from scipy.spatial import cKDTree

    k = min(k, len(points))
    _, idx = cKDTree(points).query(points, k=k)
    nb = points[idx] - points[idx].mean(axis=1, keepdims=True)
    cov = np.einsum("nki,nkj->nij", nb, nb) / k
    w, v = np.linalg.eigh(cov)
    n = v[:, :, 0]
    planar = 1.0 - w[:, 0] / np.maximum(w[:, 1], 1e-12)
    return n, np.clip(planar, 0.0, 1.0)


def _apply(points: np.ndarray, x: np.ndarray, pivot: np.ndarray) -> np.ndarray:
    """``points`` moved by (dx, dy, yaw) about the vertical axis through ``pivot``."""
    c, s = math.cos(x[2]), math.sin(x[2])
    q = points - pivot
    out = np.c_[c * q[:, 0] - s * q[:, 1], s * q[:, 0] + c * q[:, 1], q[:, 2]] + pivot
    out[:, :2] += x[:2]
    return out


def _step(src: np.ndarray, src_n: np.ndarray, dst: np.ndarray, dst_n: np.ndarray, dst_w: np.ndarray, pivot: np.ndarray,
          max_pair_m: float, min_pairs: int) -> tuple[np.ndarray, int, float] | None:
    """One point-to-plane Gauss-Newton step (dx, dy, yaw) moving ``src`` onto the surfaces of
    ``dst``; None with fewer than ``min_pairs`` pairs closer than ``max_pair_m``. A pair whose
    normals differ by more than 30 degrees is not used: where one camera sees a part of an
    object the other does not, its nearest point lies on the edge of the other's view, on
    another side of the object, and would pull the camera sideways."""
    from scipy.spatial import cKDTree

    d, j = cKDTree(dst).query(src, distance_upper_bound=max_pair_m)
    ok = np.isfinite(d)
    ok[ok] &= np.abs(np.einsum("ij,ij->i", src_n[ok], dst_n[j[ok]])) > math.cos(math.radians(30.0))
    if ok.sum() < min_pairs:
        return None
    p, q, n, w = src[ok], dst[j[ok]], dst_n[j[ok]], dst_w[j[ok]]
    # only normals with a horizontal part say anything about x, y and yaw
    r = np.einsum("ij,ij->i", n, p - q)
    rel = p - pivot
    J = np.c_[n[:, 0], n[:, 1], -n[:, 0] * rel[:, 1] + n[:, 1] * rel[:, 0]]
    # Huber weights on the residual, scaled by the pair's planarity
    scale = 0.004
    hub = np.where(np.abs(r) <= scale, 1.0, scale / np.maximum(np.abs(r), 1e-12))
    W = hub * w
    A = J.T @ (J * W[:, None])
    b = -J.T @ (W * r)
    if np.linalg.cond(A) > 1e8:
        return None
    return np.linalg.solve(A, b), int(ok.sum()), float(np.sqrt(np.average(r**2, weights=W)))


def align_cameras(
    obs: Observation,
    max_shift_m: float = 0.03,
    max_yaw_deg: float = 3.0,
    above_table_m: float = 0.008,
    max_pair_m: float = 0.02,
    rounds: int = 20,
    min_points: int = 150,
    stride: int = 2,
    tolerance_m: float = 0.0005,
    fixed: Sequence[str] = (),
) -> tuple[Observation, list[dict[str, Any]]]:
    """The observation with each camera's ``T_world_cam`` moved in x, y and yaw so that the
    views agree (see the module doc), and one record per camera: ``camera``, ``applied``,
    ``shift_xy_m`` ([dx, dy], world), ``yaw_deg``, ``pairs`` and ``rmse_m`` (point-to-plane, after)
    and, when not applied, ``reason``. With fewer than two cameras that see enough of the
    objects, nothing changes. Cameras named in ``fixed`` (placed already, against the arm)
    are references that do not move, and then the rig's average is not held: the others
    are aligned to them. Depth and images are not touched; deterministic."""
    lower, upper = np.asarray(obs.workspace.lower, dtype=float), np.asarray(obs.workspace.upper, dtype=float)
    table = float(obs.table_height)
    clouds = [_object_points(f, lower, upper, table, above_table_m, stride) for f in obs.frames]
    # turn about the middle of what is seen (yaw and shift decouple best there)
    seen = [c for c in clouds if len(c)]
    mid = np.concatenate(seen).mean(axis=0) if seen else np.array([(lower[0] + upper[0]) / 2, (lower[1] + upper[1]) / 2, table])
    pivot = np.array([mid[0], mid[1], table])
    names = [f.camera.name for f in obs.frames]
    records: list[dict[str, Any]] = [
        {"camera": n, "method": "align", "applied": False, "shift_xy_m": [0.0, 0.0], "yaw_deg": 0.0, "pairs": 0, "rmse_m": None}
        for n in names
    ]
    usable = [i for i, c in enumerate(clouds) if len(c) >= min_points]
    anchors = {i for i, n in enumerate(names) if n in set(fixed)}
    for i in anchors:
        records[i]["reason"] = "placed already (fixed)"
    for i, c in enumerate(clouds):
        if i not in usable:
            records[i]["reason"] = f"{len(c)} object points seen, fewer than {min_points}"
    if len(usable) < 2 or not set(usable) - anchors:
        for i in usable:
            if i not in anchors:
                records[i]["reason"] = "no other camera sees enough of the objects to align with"
        return obs, records
    normals = {i: _normals(clouds[i]) for i in usable}
    x = {i: np.zeros(3) for i in usable}
    last = {i: np.inf for i in usable}
    stats: dict[int, tuple[int, float]] = {}
    for r in range(int(rounds)):
        before = {i: x[i].copy() for i in usable}
        moved = {i: _apply(clouds[i], x[i], pivot) for i in usable}
        for i in usable:
            if i in anchors:
                continue
            others = [k for k in usable if k != i]
            dst = np.concatenate([moved[k] for k in others])
            # normals turn with their cloud's yaw
            dn = np.concatenate([_apply(normals[k][0], np.array([0.0, 0.0, x[k][2]]), np.zeros(3)) for k in others])
            dw = np.concatenate([normals[k][1] for k in others])
            sn = _apply(normals[i][0], np.array([0.0, 0.0, x[i][2]]), np.zeros(3))
            # pairs first within max_pair_m, closer as the views come together
            reach = max(0.005, max_pair_m * 0.5 ** (r // 3))
            got = _step(moved[i], sn, dst, dn, dw, pivot, reach, min_points // 2)
            if got is None:
                continue
            dx, pairs, rmse = got
            # compose the small step with the current correction (about the same pivot)
            x[i] = _compose(x[i], dx)
            stats[i] = (pairs, rmse)
            moved[i] = _apply(clouds[i], x[i], pivot)
        # the rig as a whole is free to drift while its cameras chase one another: hold its
        # average where the calibration put it, and measure convergence on what is left
        ids = [i for i in usable if i in stats]
        if ids:
            mean = np.zeros(3) if anchors else np.mean([x[i] for i in ids], axis=0)
            for i in ids:
                x[i] = x[i] - mean
                d = x[i] - before[i]
                last[i] = float(np.hypot(d[0], d[1]) + abs(d[2]) * 0.3)  # yaw as the shift it makes 0.3 m out
        if ids and max(last[i] for i in ids) <= tolerance_m and reach <= 0.005:
            break
    frames = list(obs.frames)
    for i in usable:
        rec = records[i]
        if i in anchors:
            continue
        if i not in stats:
            rec["reason"] = "too few points near the other cameras' surfaces to align"
            continue
        xi = x[i]
        rec.update(shift_xy_m=[float(xi[0]), float(xi[1])], yaw_deg=math.degrees(float(xi[2])), pairs=stats[i][0], rmse_m=stats[i][1])
        if not _accepted(rec, xi, last[i], rounds, tolerance_m, max_shift_m, max_yaw_deg):
            continue
        frames[i] = _corrected(frames[i], xi, pivot)
        rec["applied"] = True
    return dataclasses.replace(obs, frames=tuple(frames)), records


def seen_through(frame, surface_points: np.ndarray, surface_normals: np.ndarray, tolerance_m: float = 0.02) -> tuple[float, int]:
    """How much of the surface facing a camera the camera sees through: of the surface points
    in front of the camera that face it and fall on a pixel with depth, the fraction whose
    pixel shows something more than ``tolerance_m`` behind them (an arm where the joint
    state says cannot be there), and how many points were judged. Points with something in
    front of them (occluded) count neither way."""
    cam = frame.camera
    T = np.asarray(cam.T_world_cam, dtype=float)
    R, t = T[:3, :3], T[:3, 3]
    pc = (np.asarray(surface_points, dtype=float) - t) @ R
    nc = np.asarray(surface_normals, dtype=float) @ R
    front = (pc[:, 2] > 0.05) & (np.einsum("ij,ij->i", nc, pc) < 0.0)
    pc = pc[front]
    K = np.asarray(cam.K, dtype=float)
    u = np.round(K[0, 0] * pc[:, 0] / pc[:, 2] + K[0, 2]).astype(int)
    v = np.round(K[1, 1] * pc[:, 1] / pc[:, 2] + K[1, 2]).astype(int)
    depth = np.asarray(frame.depth, dtype=float)
    inside = (u >= 0) & (u < depth.shape[1]) & (v >= 0) & (v < depth.shape[0])
    d = depth[v[inside], u[inside]]
    z = pc[inside, 2]
    valid = np.isfinite(d) & (d > 0)
    d, z = d[valid], z[valid]
    behind = d > z + tolerance_m
    agree = np.abs(d - z) <= tolerance_m
    judged = int(behind.sum() + agree.sum())
    return (float(behind.sum()) / judged if judged else 1.0), judged


def _correction(x: np.ndarray, pivot: np.ndarray) -> np.ndarray:
    """The 4x4 world-frame motion of (dx, dy, yaw) about the vertical axis through ``pivot``."""
    c, s = math.cos(x[2]), math.sin(x[2])
    C = np.eye(4)
    C[:2, :2] = [[c, -s], [s, c]]
    C[:3, 3] = pivot - C[:3, :3] @ pivot
    C[:2, 3] += x[:2]
    return C


def _compose(x: np.ndarray, dx: np.ndarray) -> np.ndarray:
    """The correction ``dx`` after ``x``, both about the same pivot."""
    c, s = math.cos(dx[2]), math.sin(dx[2])
    return np.array([c * x[0] - s * x[1] + dx[0], s * x[0] + c * x[1] + dx[1], x[2] + dx[2]])


def _accepted(rec: dict[str, Any], x: np.ndarray, last_step_m: float, rounds: int, tolerance_m: float,
              max_shift_m: float, max_yaw_deg: float) -> bool:
    """Whether a view's correction ``x`` (dx, dy, yaw) may be applied: it converged (its last
    step within ``tolerance_m``) and stays within the bounds; else ``rec["reason"]`` says why."""
    if last_step_m > tolerance_m:
        rec["reason"] = f"did not converge (last step {1000 * last_step_m:.1f} mm after {rounds} rounds)"
        return False
    shift = float(np.hypot(x[0], x[1]))
    if shift > max_shift_m or abs(rec["yaw_deg"]) > max_yaw_deg:
        rec["reason"] = (f"correction of {100 * shift:.1f} cm and {rec['yaw_deg']:.2f} deg exceeds "
                         f"max_shift_m={max_shift_m} or max_yaw_deg={max_yaw_deg}")
        return False
    return True


def _corrected(frame, x: np.ndarray, pivot):
    """``frame`` with its camera moved by the correction ``x`` about ``pivot``."""
    T = np.asarray(frame.camera.T_world_cam, dtype=float)
    return dataclasses.replace(frame, camera=dataclasses.replace(frame.camera, T_world_cam=_correction(x, pivot) @ T))


def align_to_robot(
    obs: Observation,
    surface_points: np.ndarray,
    surface_normals: np.ndarray,
    max_shift_m: float = 0.03,
    max_yaw_deg: float = 3.0,
    above_table_m: float = 0.01,
    max_pair_m: float = 0.03,
    rounds: int = 30,
    min_points: int = 150,
    max_points_per_camera: int = 250000,
    tolerance_m: float = 0.0003,
    max_seen_through: float = 0.12,
) -> tuple[Observation, list[dict[str, Any]]]:
    """The observation with each camera's ``T_world_cam`` moved in x, y and yaw so that its
    depth points on the arm lie on the arm's surface (``surface_points``/``_normals``, world,
    at the joint state the frames were captured at), and one record per camera as
    ``align_cameras`` gives, with ``method`` "robot". A camera's points are those more than
    ``above_table_m`` above the table and, round by round, within a shrinking distance of the
    surface (``max_pair_m`` first); a camera that sees fewer than ``min_points`` of them, or whose
    correction does not converge or exceeds the limits, keeps its pose and the record says
    why. So does a camera that, through its corrected pose, sees through more than
    ``max_seen_through`` of the arm's surface facing it (``seen_through``, recorded): the arm is
    not where the joint state puts it (frames and joint state not captured together, another
    robot model). Each camera is turned about the middle of what it sees of the arm.
    Deterministic."""
    from scipy.spatial import cKDTree

    model = np.asarray(surface_points, dtype=float).reshape(-1, 3)
    model_n = np.asarray(surface_normals, dtype=float).reshape(-1, 3)
    table = float(obs.table_height)
    records: list[dict[str, Any]] = []
    frames = list(obs.frames)
    if len(model) == 0:
        return obs, [{"camera": f.camera.name, "method": "robot", "applied": False, "shift_xy_m": [0.0, 0.0], "yaw_deg": 0.0,
                      "pairs": 0, "rmse_m": None, "reason": "the arm's model has no surface"} for f in obs.frames]
    tree = cKDTree(model)
    weight = np.ones(len(model))
    for i, frame in enumerate(obs.frames):
        rec: dict[str, Any] = {"camera": frame.camera.name, "method": "robot", "applied": False, "shift_xy_m": [0.0, 0.0],
                               "yaw_deg": 0.0, "pairs": 0, "rmse_m": None}
        records.append(rec)
        depth = np.asarray(frame.depth, dtype=float)
        stride = max(1, int(math.ceil(math.sqrt(depth.size / max_points_per_camera))))
        keep = np.zeros(depth.shape, dtype=bool)
        keep[::stride, ::stride] = True
        p, _ = backproject(depth, frame.camera, keep)
        p = p[p[:, 2] > table + above_table_m]
        # the arm's points: near its surface within the largest correction allowed, and then some
        near = tree.query(p, distance_upper_bound=max_shift_m + max_pair_m)[0]
        src = p[np.isfinite(near)]
        if len(src) < min_points:
            rec["reason"] = f"{len(src)} points near the arm seen, fewer than {min_points}"
            continue
        src_n = _normals(src)[0]
        pivot = np.array([src[:, 0].mean(), src[:, 1].mean(), table])
        x = np.zeros(3)
        step_m, got = np.inf, None
        for r in range(int(rounds)):
            reach = max(0.01, max_pair_m * 0.5 ** (r // 4))
            moved = _apply(src, x, pivot)
            sn = _apply(src_n, np.array([0.0, 0.0, x[2]]), np.zeros(3))
            got = _step(moved, sn, model, model_n, weight, pivot, reach, min_points)
            if got is None:
                break
            x = _compose(x, got[0])
            step_m = float(np.hypot(got[0][0], got[0][1]) + abs(got[0][2]) * 0.3)
            if step_m <= tolerance_m and reach <= 0.01:
                break
        if got is None:
            rec["reason"] = f"fewer than {min_points} of the camera's points lie on the arm's surface"
            continue
        rec.update(shift_xy_m=[float(x[0]), float(x[1])], yaw_deg=math.degrees(float(x[2])), pairs=got[1], rmse_m=got[2])
        if not _accepted(rec, x, step_m, rounds, tolerance_m, max_shift_m, max_yaw_deg):
            continue
        moved = _corrected(frame, x, pivot)
        rec["seen_through"], judged = seen_through(moved, model, model_n)
        if rec["seen_through"] > max_seen_through:
            rec["reason"] = (f"sees through {100 * rec['seen_through']:.0f}% of the arm's surface facing it ({judged} points; "
                             f"max_seen_through={max_seen_through}): is the joint state the one the frames were captured at?")
            continue
        frames[i] = moved
        rec["applied"] = True
    return dataclasses.replace(obs, frames=tuple(frames)), records
