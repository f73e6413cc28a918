"""Export a Plan as one timed joint trajectory that a real arm's driver can play.

The segments of the plan are concatenated on one clock (seconds from the plan's start). The
JSON file holds ``joint_names``, ``times``, ``positions`` (rad), ``velocities`` (rad/s), and
the gripper command per sample with the segment it belongs to; the CSV holds one row per
sample: ``time, segment, gripper, <joint>..., v_<joint>...``.
"""

from __future__ import annotations

import csv
import json
from typing import Any

import numpy as np

from fgs_core.types import Plan


def flatten_plan(plan: Plan) -> dict[str, Any]:
    """The plan's segments on one clock. Velocities are taken from the segments or, where a
    segment has none, by finite differences."""
    if not plan.segments:
        raise ValueError(f"plan with status {plan.status!r} has no segments to export")
    names = tuple(plan.segments[0].trajectory.joint_names)
    times, pos, vel, seg_names, grippers = [], [], [], [], []
    t_offset = 0.0
    for seg in plan.segments:
        tr = seg.trajectory
        if tuple(tr.joint_names) != names:
            raise ValueError(f"segment {seg.name!r} moves joints {tr.joint_names}, expected {names}")
        t = np.asarray(tr.times, dtype=float)
        p = np.asarray(tr.positions, dtype=float)
        if tr.velocities is not None:
            v = np.asarray(tr.velocities, dtype=float)
        elif len(t) > 1:
            v = np.gradient(p, t, axis=0)
        else:
            v = np.zeros_like(p)
        start = 1 if times and len(t) and abs(t[0]) < 1e-12 and np.allclose(p[0], pos[-1]) else 0
        for k in range(start, len(t)):
            times.append(t_offset + t[k])
            pos.append(p[k])
            vel.append(v[k])
            seg_names.append(seg.name)
            grippers.append(seg.gripper)
        t_offset += float(t[-1]) if len(t) else 0.0
    return {
        "joint_names": list(names),
        "times": np.asarray(times),
        "positions": np.asarray(pos),
        "velocities": np.asarray(vel),
        "segments": seg_names,
        "gripper": grippers,
    }


def write_trajectory(plan: Plan, stem: str) -> dict[str, str]:
    """Write ``stem.json`` and ``stem.csv``; returns {"trajectory_json": path, "trajectory_csv": path}."""
    flat = flatten_plan(plan)
    names = flat["joint_names"]
    with open(stem + ".json", "w") as f:
        json.dump(
            {
                "joint_names": names,
                "units": {"time": "s", "position": "rad", "velocity": "rad/s"},
                "times": flat["times"].tolist(),
                "positions": flat["positions"].tolist(),
                "velocities": flat["velocities"].tolist(),
                "segments": flat["segments"],
                "gripper": flat["gripper"],
            },
            f,
        )
    with open(stem + ".csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["time", "segment", "gripper", *names, *[f"v_{n}" for n in names]])
        for k in range(len(flat["times"])):
            w.writerow([f"{flat['times'][k]:.6f}", flat["segments"][k], flat["gripper"][k], *[f"{x:.6f}" for x in flat["positions"][k]], *[f"{x:.6f}" for x in flat["velocities"][k]]])
    return {"trajectory_json": stem + ".json", "trajectory_csv": stem + ".csv"}


def read_trajectory(path_json: str) -> dict[str, Any]:
    """Read a trajectory JSON written by ``write_trajectory`` (arrays as numpy)."""
    with open(path_json) as f:
        d = json.load(f)
    for k in ("times", "positions", "velocities"):
        d[k] = np.asarray(d[k], dtype=float)
    return d
