"""``env=sim``, the checks a plan passes before anything moves: one part of
``fgs_sim.env.SimEnv``, a mixin of its methods that uses the state ``SimEnv.__init__`` sets.
"""

from __future__ import annotations

import math

import numpy as np

from fgs_core.types import Plan


class ExecutionRefused(ValueError):
    """The env refused to execute a plan (failed status, bad joint names, too fast, not
    starting at the arm's current state); nothing moved."""


class PlanChecking:
    """The checks a plan passes before anything moves (mixed into ``SimEnv``)."""

    def _validate_plan(self, plan: Plan) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
        if not isinstance(plan, Plan):
            raise ExecutionRefused(f"execute() takes a fgs_core.types.Plan, got {type(plan).__name__}")
        if plan.status != "ok":
            raise ExecutionRefused(f"refusing to execute a plan with status {plan.status!r} (only 'ok' plans run)")
        if not plan.segments:
            raise ExecutionRefused("refusing to execute a plan with no segments")
        names = list(self.robot.arm_joints)
        out = []
        prev_end: np.ndarray | None = self.joint_positions()
        for si, seg in enumerate(plan.segments):
            tr = seg.trajectory
            where = f"segment {si} ({seg.name!r})"
            if seg.gripper not in ("open", "closed"):
                raise ExecutionRefused(f"{where}: gripper must be 'open' or 'closed', got {seg.gripper!r}")
            jn = list(tr.joint_names)
            unknown = [j for j in jn if j not in names]
            if unknown or sorted(jn) != sorted(names):
                raise ExecutionRefused(f"{where}: trajectory joints {jn} must be exactly robot.arm_joints {names}")
            order = [jn.index(n) for n in names]
            t = np.asarray(tr.times, float).reshape(-1)
            P = np.asarray(tr.positions, float).reshape(len(t), -1)[:, order]
            if len(t) == 0 or not np.all(np.isfinite(P)):
                raise ExecutionRefused(f"{where}: empty trajectory or non-finite positions")
            if np.any(np.diff(t) <= 0):
                raise ExecutionRefused(f"{where}: times must be strictly increasing")
            tol = self.cfg.start_tolerance_rad
            if prev_end is not None and np.abs(P[0] - prev_end).max() > tol:
                which = "the arm's current joints" if si == 0 else "the previous segment's end"
                raise ExecutionRefused(
                    f"{where}: starts {np.abs(P[0] - prev_end).max():.3f} rad away from {which} (tolerance {tol} rad)"
                )
            vmax = self._max_vel * self.cfg.max_velocity_ratio
            if len(t) > 1:
                v = np.abs(np.diff(P, axis=0)) / np.diff(t)[:, None]
                if np.any(v > vmax):
                    i, j = np.unravel_index(np.argmax(v / vmax), v.shape)
                    raise ExecutionRefused(
                        f"{where}: joint {names[j]} moves at {v[i, j]:.2f} rad/s, above its limit {self._max_vel[j]:.2f} rad/s"
                    )
            V = None
            if tr.velocities is not None:
                V = np.asarray(tr.velocities, float).reshape(len(t), -1)[:, order]
                if np.any(np.abs(V) > vmax[None]):
                    raise ExecutionRefused(f"{where}: commanded velocities above the joints' limits")
            # resample at the physics rate, from the segment's first waypoint
            n = max(1, int(math.ceil((t[-1] - t[0]) / self.dt)))
            ts = t[0] + np.minimum(np.arange(1, n + 1) * self.dt, t[-1] - t[0])
            Q = np.stack([np.interp(ts, t, P[:, j]) for j in range(P.shape[1])], axis=1)
            if V is not None:
                QD = np.stack([np.interp(ts, t, V[:, j]) for j in range(V.shape[1])], axis=1)
            elif len(t) > 1:
                k = np.clip(np.searchsorted(t, ts, side="left"), 1, len(t) - 1)
                QD = (P[k] - P[k - 1]) / (t[k] - t[k - 1])[:, None]
            else:
                QD = np.zeros_like(Q)
            out.append((ts, Q, QD))
            prev_end = P[-1]
        return out
