"""Export a plan as a timed joint trajectory for a real arm's driver (JSON and CSV).

The file layout is the project's (``fgs_core.app.trajectory``: joint names, times in seconds from
the plan's start, positions in rad, velocities in rad/s, and per sample the segment and the
gripper command). This module adds explicit file paths and resampling to a fixed control
period, which streaming drivers (position servoing at 125-500 Hz) expect.
"""

from __future__ import annotations

import dataclasses
import os

import numpy as np

from fgs_core.app.trajectory import flatten_plan, read_trajectory
from fgs_core.app.trajectory import write_trajectory as _write_stem
from fgs_core.types import JointTrajectory, Plan


def resample(plan: Plan, rate_hz: float) -> Plan:
    """The same plan with every segment sampled at exactly ``rate_hz`` (cubic Hermite
    interpolation of positions and velocities between the original samples; each segment's
    last sample is kept, so segment ends and gripper switches stay exact)."""
    if not rate_hz > 0:
        raise ValueError(f"rate_hz must be > 0, got {rate_hz!r}")
    dt = 1.0 / float(rate_hz)
    segments = []
    for seg in plan.segments:
        tr = seg.trajectory
        t = np.asarray(tr.times, dtype=float)
        q = np.asarray(tr.positions, dtype=float)
        v = np.asarray(tr.velocities, dtype=float) if tr.velocities is not None else np.gradient(q, t, axis=0) if len(t) > 1 else np.zeros_like(q)
        if len(t) < 2:
            segments.append(seg)
            continue
        tn = np.arange(0.0, t[-1], dt)
        tn = np.append(tn, t[-1]) if t[-1] - tn[-1] > 1e-9 else tn
        k = np.clip(np.searchsorted(t, tn, side="right") - 1, 0, len(t) - 2)
        h = (t[k + 1] - t[k])[:, None]
        s = ((tn - t[k])[:, None]) / h
        h00, h10, h01, h11 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s, -2 * s**3 + 3 * s**2, s**3 - s**2
        qn = h00 * q[k] + h10 * h * v[k] + h01 * q[k + 1] + h11 * h * v[k + 1]
        d00, d10, d01, d11 = (6 * s**2 - 6 * s) / h, 3 * s**2 - 4 * s + 1, (-6 * s**2 + 6 * s) / h, 3 * s**2 - 2 * s
        vn = d00 * q[k] + d10 * v[k] + d01 * q[k + 1] + d11 * v[k + 1]
        qn[-1], vn[-1] = q[-1], v[-1]
        segments.append(dataclasses.replace(seg, trajectory=JointTrajectory(tr.joint_names, tn, qn, vn)))
    return Plan(plan.status, tuple(segments), plan.grasp_pose, plan.place_pose, plan.candidate_index, plan.diagnostics)


def write_trajectory(plan: Plan, path_json: str, path_csv: str | None = None, rate_hz: float | None = None) -> dict[str, str]:
    """Write the plan's trajectory to ``path_json`` (and ``path_csv``, default: beside it with
    the ``.csv`` suffix), optionally resampled at ``rate_hz``. Refuses a plan that is not ``ok``.
    Returns {"trajectory_json": ..., "trajectory_csv": ...}."""
    if not plan.ok:
        raise ValueError(f"refusing to export a plan with status {plan.status!r}: it must not be executed")
    if rate_hz is not None:
        plan = resample(plan, rate_hz)
    stem = os.path.splitext(path_json)[0]
    paths = _write_stem(plan, stem)
    if paths["trajectory_json"] != path_json:
        os.replace(paths["trajectory_json"], path_json)
        paths["trajectory_json"] = path_json
    if path_csv is not None and paths["trajectory_csv"] != path_csv:
        os.replace(paths["trajectory_csv"], path_csv)
        paths["trajectory_csv"] = path_csv
    return paths


__all__ = ["flatten_plan", "read_trajectory", "resample", "write_trajectory"]
