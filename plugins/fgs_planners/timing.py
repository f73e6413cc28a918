"""Time parameterisation of piecewise-linear joint paths within velocity and acceleration limits.

A path is (M,n) joint waypoints (radians). It is traversed along its arc length in the max-norm
(``s`` grows by the largest joint displacement of each edge), so ``|dq_i/ds| <= 1`` and a
trapezoidal profile on ``s`` with limits (v, a) keeps every joint within v and a on each edge.
Corners between nearly collinear edges (dense Cartesian lines) are passed at speed; with
``stop_at_vertices`` every vertex is reached at rest (exact limits for any corner).
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from fgs_core.types import JointTrajectory


def trapezoid(length: float, vmax: float, amax: float) -> tuple[float, float, float]:
    """(duration, cruise speed, acceleration time) of a rest-to-rest trapezoid over ``length``."""
    if length <= 0:
        return 0.0, 0.0, 0.0
    t_acc = vmax / amax
    if amax * t_acc * t_acc >= length:  # triangular: never reaches vmax
        t_acc = float(np.sqrt(length / amax))
        return 2 * t_acc, amax * t_acc, t_acc
    cruise = (length - amax * t_acc * t_acc) / vmax
    return 2 * t_acc + cruise, vmax, t_acc


def _profile(t: np.ndarray, length: float, v: float, a: float, t_acc: float, duration: float) -> tuple[np.ndarray, np.ndarray]:
    """s(t) and ds/dt(t) of the trapezoid."""
    s = np.empty_like(t)
    sd = np.empty_like(t)
    acc = t <= t_acc
    dec = t >= duration - t_acc
    mid = ~(acc | dec)
    s[acc] = 0.5 * a * t[acc] ** 2
    sd[acc] = a * t[acc]
    s[mid] = 0.5 * a * t_acc**2 + v * (t[mid] - t_acc)
    sd[mid] = v
    td = duration - t[dec]
    s[dec] = length - 0.5 * a * td**2
    sd[dec] = a * td
    return np.clip(s, 0, length), np.maximum(sd, 0)


def _sample_edges(path: np.ndarray, vmax: float, amax: float, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    seg = np.diff(path, axis=0)
    step = np.max(np.abs(seg), axis=1)
    keep = step > 1e-12
    pts = np.vstack([path[:1], path[1:][keep]])
    seg, step = seg[keep], step[keep]
    if len(step) == 0:
        return np.array([0.0]), path[:1].copy(), np.zeros((1, path.shape[1]))
    cum = np.concatenate([[0.0], np.cumsum(step)])
    length = float(cum[-1])
    duration, v, t_acc = trapezoid(length, vmax, amax)
    n = max(2, int(np.ceil(duration / dt)) + 1)
    t = np.linspace(0.0, duration, n)
    s, sd = _profile(t, length, v, amax, t_acc, duration)
    k = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(step) - 1)
    frac = (s - cum[k]) / step[k]
    q = pts[k] + seg[k] * frac[:, None]
    qd = (seg[k] / step[k][:, None]) * sd[:, None]
    q[-1] = pts[-1]
    qd[-1] = 0.0
    return t, q, qd


def time_parameterize(
    path: np.ndarray | Sequence[Sequence[float]],
    joint_names: Sequence[str],
    max_velocity: float | np.ndarray,
    max_acceleration: float | np.ndarray,
    dt: float = 0.02,
    stop_at_vertices: bool = False,
) -> JointTrajectory:
    """A ``JointTrajectory`` through ``path`` (M,n), sampled about every ``dt`` seconds,
    starting and ending at rest. Per-joint limits may be arrays; the tightest one is used
    for the shared path parameter."""
    P = np.atleast_2d(np.asarray(path, dtype=float))
    v = float(np.min(max_velocity))
    a = float(np.min(max_acceleration))
    if v <= 0 or a <= 0 or dt <= 0:
        raise ValueError("max_velocity, max_acceleration and dt must be > 0")
    if len(P) == 1 or not stop_at_vertices:
        t, q, qd = _sample_edges(P, v, a, dt)
    else:
        ts, qs, qds = [np.array([0.0])], [P[:1]], [np.zeros((1, P.shape[1]))]
        offset = 0.0
        for i in range(len(P) - 1):
            t, q, qd = _sample_edges(P[i : i + 2], v, a, dt)
            if len(t) < 2:
                continue
            ts.append(t[1:] + offset)
            qs.append(q[1:])
            qds.append(qd[1:])
            offset += float(t[-1])
        t, q, qd = np.concatenate(ts), np.vstack(qs), np.vstack(qds)
    # corners passed at speed change the velocity between samples; stretch time uniformly until
    # the sampled accelerations (finite differences) are within the limit too
    if len(t) > 2:
        acc = np.max(np.abs(np.diff(qd, axis=0)) / np.diff(t)[:, None])
        if acc > a:
            k = float(np.sqrt(acc / a)) * 1.001
            t, qd = t * k, qd / k
    return JointTrajectory(tuple(joint_names), t, q, qd)


def hold(q: Sequence[float], joint_names: Sequence[str], duration: float, dt: float = 0.02) -> JointTrajectory:
    """Stand still at ``q`` for ``duration`` seconds."""
    n = max(2, int(np.ceil(duration / dt)) + 1)
    t = np.linspace(0.0, max(duration, 0.0), n)
    q = np.tile(np.asarray(q, dtype=float), (n, 1))
    return JointTrajectory(tuple(joint_names), t, q, np.zeros_like(q))
