"""Checking a plan's timed joint trajectory against an arm's limits, before anything moves.

Pure numpy; no robot connection. Angles in radians, times in seconds; a ``speed_scale`` s in
(0, 1] runs the trajectory s times slower in velocity: times become t / s.
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from fgs_core.errors import ConfigError
from fgs_core.types import Plan

__all__ = ["JointLimits", "Violation", "TrajectoryReport", "check_plan", "format_report", "resample"]


@dataclass(frozen=True)
class JointLimits:
    """Position (rad) and velocity (rad/s) limits of the arm joints, in ``names`` order."""

    names: tuple[str, ...]
    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray

    @classmethod
    def from_urdf(cls, path: str, joints: Sequence[str]) -> "JointLimits":
        """Read ``<limit lower upper velocity>`` of ``joints`` from a URDF (continuous joints
        have no position limit). Namespaced attributes (``drake:acceleration``) are ignored."""
        with open(path) as fh:
            text = fh.read()
        text = re.sub(r"\s[A-Za-z_][\w.-]*:[\w.-]+=\"[^\"]*\"", "", text)  # drop prefixed attributes
        try:
            root = ET.fromstring(text)
        except ET.ParseError as exc:
            raise ConfigError(f"{path}: not a readable URDF ({exc})") from None
        found = {j.get("name"): j for j in root.findall("joint")}  # not the <joint>s of <transmission>s
        lo, hi, vel = [], [], []
        for name in joints:
            j = found.get(name)
            if j is None:
                raise ConfigError(f"{path}: no joint {name!r}; the URDF's joints are {sorted(k for k in found if k)}")
            lim = j.find("limit")
            if j.get("type") == "continuous":
                lo.append(-math.inf)
                hi.append(math.inf)
            elif lim is None or lim.get("lower") is None or lim.get("upper") is None:
                raise ConfigError(f"{path}: joint {name!r} has no position <limit>; give robot limits explicitly")
            else:
                lo.append(float(lim.get("lower")))
                hi.append(float(lim.get("upper")))
            if lim is None or lim.get("velocity") is None:
                raise ConfigError(f"{path}: joint {name!r} has no velocity limit; set env.max_joint_velocity")
            vel.append(float(lim.get("velocity")))
        return cls(tuple(joints), np.array(lo), np.array(hi), np.array(vel))

    def with_velocity(self, velocity: Sequence[float]) -> "JointLimits":
        v = np.asarray(velocity, dtype=float).reshape(-1)
        if v.shape != (len(self.names),) or np.any(v <= 0):
            raise ConfigError(f"max_joint_velocity must be {len(self.names)} positive values (rad/s), got {list(v)}")
        return JointLimits(self.names, self.lower, self.upper, v)


@dataclass(frozen=True)
class Violation:
    """One broken limit: ``kind`` is ``position``, ``velocity``, ``time``, ``joints``,
    ``start``, ``gap`` or ``finite``."""

    kind: str
    segment: str
    index: int
    joint: str
    value: float
    limit: float
    message: str


@dataclass
class TrajectoryReport:
    """What the check found: violations (empty means safe to run at ``speed_scale``), the
    scaled duration and the peak fraction of each joint's velocity limit."""

    speed_scale: float
    violations: list[Violation] = field(default_factory=list)
    duration_s: float = 0.0
    peak_velocity_ratio: dict[str, float] = field(default_factory=dict)
    segments: list[dict] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.violations


def _velocities(times: np.ndarray, q: np.ndarray) -> np.ndarray:
    if len(times) < 2:
        return np.zeros((0, q.shape[1]))
    return np.diff(q, axis=0) / np.diff(times)[:, None]


def check_plan(
    plan: Plan,
    limits: JointLimits,
    speed_scale: float = 1.0,
    start: np.ndarray | None = None,
    velocity_margin: float = 1.0,
    position_margin: float = 0.0,
    start_tolerance: float = 0.05,
    segment_gap: float = 0.01,
) -> TrajectoryReport:
    """Check every segment of ``plan``: joint names in the limits' order, finite values,
    strictly increasing times, positions inside the limits (less ``position_margin``), joint
    speeds (finite differences, and the trajectory's own velocities) times ``speed_scale``
    within ``velocity_margin`` x the limits, segments joined within ``segment_gap`` and the
    first point within ``start_tolerance`` of ``start`` (the measured joints) when given."""
    if not 0.0 < speed_scale <= 1.0:
        raise ConfigError(f"speed_scale must be in (0, 1], got {speed_scale}")
    rep = TrajectoryReport(speed_scale=float(speed_scale))
    vmax = limits.velocity * float(velocity_margin)
    lo, hi = limits.lower + position_margin, limits.upper - position_margin
    peak = np.zeros(len(limits.names))
    prev_end = None if start is None else np.asarray(start, dtype=float)
    prev_name = "the measured joint state"
    tol = start_tolerance
    first = True
    for seg in plan.segments:
        tr = seg.trajectory
        name = seg.name
        if tuple(tr.joint_names) != tuple(limits.names):
            rep.violations.append(Violation("joints", name, -1, "", 0.0, 0.0, f"segment {name!r}: joints {list(tr.joint_names)} are not the arm's {list(limits.names)}"))
            continue
        t = np.asarray(tr.times, dtype=float)
        q = np.asarray(tr.positions, dtype=float)
        if q.ndim != 2 or q.shape != (len(t), len(limits.names)) or len(t) == 0:
            rep.violations.append(Violation("joints", name, -1, "", 0.0, 0.0, f"segment {name!r}: positions of shape {q.shape} for {len(t)} times"))
            continue
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(q))):
            rep.violations.append(Violation("finite", name, -1, "", math.nan, 0.0, f"segment {name!r}: non-finite times or positions"))
            continue
        if np.any(np.diff(t) <= 0):
            k = int(np.flatnonzero(np.diff(t) <= 0)[0])
            rep.violations.append(Violation("time", name, k + 1, "", float(t[k + 1]), float(t[k]), f"segment {name!r}: time {t[k + 1]:.4f} s at sample {k + 1} does not increase"))
            continue
        if prev_end is not None:
            d = np.abs(q[0] - prev_end)
            j = int(np.argmax(d))
            if d[j] > tol:
                kind = "start" if first else "gap"
                rep.violations.append(
                    Violation(kind, name, 0, limits.names[j], float(q[0, j]), float(prev_end[j]),
                              f"segment {name!r} starts {d[j]:.3f} rad from {prev_name} at {limits.names[j]} (tolerance {tol} rad)")
                )
        out = (q < lo) | (q > hi)
        if out.any():
            k, j = map(int, np.argwhere(out)[0])
            rep.violations.append(
                Violation("position", name, k, limits.names[j], float(q[k, j]), float(lo[j] if q[k, j] < lo[j] else hi[j]),
                          f"segment {name!r} sample {k}: {limits.names[j]} at {q[k, j]:.3f} rad is outside [{lo[j]:.3f}, {hi[j]:.3f}]")
            )
        v = np.abs(_velocities(t, q)) * speed_scale
        if tr.velocities is not None:
            given = np.abs(np.asarray(tr.velocities, dtype=float)) * speed_scale
            if given.shape == q.shape:
                v = np.vstack([v, given]) if len(v) else given
        if len(v):
            peak = np.maximum(peak, v.max(axis=0) / limits.velocity)
            over = v > vmax
            if over.any():
                ratio = v / vmax
                k, j = np.unravel_index(int(np.argmax(ratio)), ratio.shape)
                rep.violations.append(
                    Violation("velocity", name, int(k % len(t)), limits.names[j], float(v[k, j]), float(vmax[j]),
                              f"segment {name!r}: {limits.names[j]} moves at {v[k, j]:.3f} rad/s at speed scale {speed_scale}, "
                              f"over its limit {vmax[j]:.3f} rad/s ({velocity_margin:g} x {limits.velocity[j]:.3f}); lower speed_scale "
                              f"below {speed_scale / ratio[k, j]:.3f} or re-time the plan")
                )
        rep.duration_s += float(t[-1] - t[0]) / speed_scale
        rep.segments.append({"name": name, "gripper": seg.gripper, "samples": int(len(t)), "duration_s": float(t[-1] - t[0]) / speed_scale})
        prev_end, prev_name, tol, first = q[-1], f"the end of segment {name!r}", segment_gap, False
    rep.peak_velocity_ratio = {n: float(p) for n, p in zip(limits.names, peak)}
    return rep


def format_report(rep: TrajectoryReport) -> str:
    """A human-readable table of the segments, the peak speeds and the violations."""
    lines = [f"trajectory at speed scale {rep.speed_scale:g}: {len(rep.segments)} segments, {rep.duration_s:.2f} s"]
    for s in rep.segments:
        lines.append(f"  {s['name']:<14} gripper {s['gripper']:<6} {s['samples']:>5} samples {s['duration_s']:7.2f} s")
    lines.append("  peak joint speed, fraction of the limit: " + ", ".join(f"{n} {r:.2f}" for n, r in rep.peak_velocity_ratio.items()))
    if rep.ok:
        lines.append("  limits: OK")
    for v in rep.violations:
        lines.append(f"  VIOLATION ({v.kind}): {v.message}")
    return "\n".join(lines)


def resample(times: np.ndarray, positions: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Positions linearly interpolated every ``dt`` seconds from the first to the last time
    (the last sample included)."""
    t = np.asarray(times, dtype=float)
    q = np.asarray(positions, dtype=float)
    span = float(t[-1] - t[0])
    grid = t[0] + dt * np.arange(int(math.floor(span / dt + 1e-9)) + 1)
    ts = grid if span - (grid[-1] - t[0]) < 1e-9 else np.append(grid, t[-1])
    out = np.stack([np.interp(ts, t, q[:, j]) for j in range(q.shape[1])], axis=1)
    return ts, out
