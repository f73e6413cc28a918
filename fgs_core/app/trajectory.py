"""Export a Plan as one timed joint trajectory that a real arm's driver can play.

The segments of the plan are concatenated on one clock (seconds from the plan's start). The
JSON file holds ``joint_names``, ``times``, ``positions`` (rad), ``velocities`` (rad/s), and
the gripper command per sample with the segment it belongs to, and the names of the guarded
probe segments (``until_contact_segments``: a driver plays them only while it watches the
grasp sensor, see ``PlanSegment``); the CSV holds one row per sample:
``time, segment, gripper, <joint>..., v_<joint>...``.
"""

from __future__ import annotations

import csv
import json
from typing import Any

import numpy as np

from fgs_core.app.records import trajectory_problem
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


def retrace_index(positions: np.ndarray, k: int) -> int:
    """Where a guarded probe (``PlanSegment.until_contact``) goes on after contact at sample
    ``k``: the sample on its way back (after the sample farthest from the first) nearest in
    joint space to sample ``k``. ``k`` itself when contact comes on the way back already.

    ``positions``: (N, n) joint positions of the probe's trajectory, out and back along one
    path. The result is the index of the sample to command next (rad, the same joints)."""
    q = np.asarray(positions, dtype=float)
    if q.ndim != 2 or not 0 <= k < len(q):
        raise ValueError(f"retrace_index: sample {k} of positions of shape {q.shape}")
    turn = int(np.argmax(np.abs(q - q[0]).max(axis=1)))
    if k >= turn:
        return k
    back = q[turn:]
    return turn + int(np.argmin(np.abs(back - q[k]).max(axis=1)))


def write_trajectory(plan: Plan, stem: str) -> dict[str, str]:
    """Write ``stem.json`` and ``stem.csv``, each whole (``fgs_core.app.atomic``); returns {"trajectory_json": path, "trajectory_csv": path}."""
    from fgs_core.app.atomic import replacing, write_json

    flat = flatten_plan(plan)
    names = flat["joint_names"]
    write_json(stem + ".json", {
        "joint_names": names,
        "units": {"time": "s", "position": "rad", "velocity": "rad/s"},
        "times": flat["times"].tolist(),
        "positions": flat["positions"].tolist(),
        "velocities": flat["velocities"].tolist(),
        "segments": flat["segments"],
        "gripper": flat["gripper"],
        "until_contact_segments": [seg.name for seg in plan.segments if seg.until_contact],
    })
    with replacing(stem + ".csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["time", "segment", "gripper", *names, *[f"v_{n}" for n in names]])
        for k in range(len(flat["times"])):
            w.writerow([f"{flat['times'][k]:.6f}", flat["segments"][k], flat["gripper"][k], *[f"{x:.6f}" for x in flat["positions"][k]], *[f"{x:.6f}" for x in flat["velocities"][k]]])
    return {"trajectory_json": stem + ".json", "trajectory_csv": stem + ".csv"}


def read_trajectory(path_json: str) -> dict[str, Any]:
    """Read a trajectory JSON written by ``write_trajectory`` (arrays as numpy); a ``ValueError``
    naming the field when the file is not one (``fgs_core.app.records.trajectory_problem``)."""
    with open(path_json) as f:
        d = json.load(f)
    problem = trajectory_problem(d)
    if problem is not None:
        raise ValueError(problem)
    for k in ("times", "positions", "velocities"):
        d[k] = np.asarray(d[k], dtype=float)
    return d
