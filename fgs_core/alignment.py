"""Refining each camera's x, y and heading by aligning the views with one another
(``refine_cameras.enabled=true``).

Re-levelling on the table (``fgs_core.extrinsics``) corrects a camera's tilt and height; a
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

Assumes the table is horizontal (z up) and the cameras have been levelled first (or were
level). Metres and degrees; world frame. numpy and scipy only.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from fgs_core.geometry import backproject
from fgs_core.types import Observation

__all__ = ["align_cameras"]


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
) -> tuple[Observation, list[dict[str, Any]]]:
    """The observation with each camera's ``T_world_cam`` moved in x, y and yaw so that the
    views agree (see the module doc), and one record per camera: ``camera``, ``applied``,
    ``shift_xy_m`` ([dx, dy], world), ``yaw_deg``, ``pairs`` and ``rmse_m`` (point-to-plane, after)
    and, when not applied, ``reason``. With fewer than two cameras that see enough of the
    objects, nothing changes. Depth and images are not touched; deterministic."""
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
    for i, c in enumerate(clouds):
        if i not in usable:
            records[i]["reason"] = f"{len(c)} object points seen, fewer than {min_points}"
    if len(usable) < 2:
        for i in usable:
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
            c, s = math.cos(dx[2]), math.sin(dx[2])
            x[i] = np.array([c * x[i][0] - s * x[i][1] + dx[0], s * x[i][0] + c * x[i][1] + dx[1], x[i][2] + dx[2]])
            stats[i] = (pairs, rmse)
            moved[i] = _apply(clouds[i], x[i], pivot)
        # the rig as a whole is free to drift while its cameras chase one another: hold its
        # average where the calibration put it, and measure convergence on what is left
        ids = [i for i in usable if i in stats]
        if ids:
            mean = np.mean([x[i] for i in ids], axis=0)
            for i in ids:
                x[i] = x[i] - mean
                d = x[i] - before[i]
                last[i] = float(np.hypot(d[0], d[1]) + abs(d[2]) * 0.3)  # yaw as the shift it makes 0.3 m out
        if ids and max(last[i] for i in ids) <= tolerance_m and reach <= 0.005:
            break
    frames = list(obs.frames)
    for i in usable:
        rec = records[i]
        if i not in stats:
            rec["reason"] = "too few points near the other cameras' surfaces to align"
            continue
        xi = x[i]
        rec.update(shift_xy_m=[float(xi[0]), float(xi[1])], yaw_deg=math.degrees(float(xi[2])), pairs=stats[i][0], rmse_m=stats[i][1])
        if last[i] > tolerance_m:
            rec["reason"] = f"did not converge (last step {1000 * last[i]:.1f} mm after {rounds} rounds)"
            continue
        if float(np.hypot(xi[0], xi[1])) > max_shift_m or abs(rec["yaw_deg"]) > max_yaw_deg:
            rec["reason"] = (f"correction of {100 * float(np.hypot(xi[0], xi[1])):.1f} cm and {rec['yaw_deg']:.2f} deg exceeds "
                             f"max_shift_m={max_shift_m} or max_yaw_deg={max_yaw_deg}")
            continue
        c, s = math.cos(xi[2]), math.sin(xi[2])
        C = np.eye(4)
        C[:2, :2] = [[c, -s], [s, c]]
        C[:3, 3] = pivot - C[:3, :3] @ pivot
        C[:2, 3] += xi[:2]
        T = np.asarray(frames[i].camera.T_world_cam, dtype=float)
        frames[i] = dataclasses.replace(frames[i], camera=dataclasses.replace(frames[i].camera, T_world_cam=C @ T))
        rec["applied"] = True
    return dataclasses.replace(obs, frames=tuple(frames)), records
