"""Where the viewer's camera starts: the scene's up axis and a view that frames its bounds.

The project's own files are in the robot's world frame, +z up. Files of other tools often are
not: nerfstudio and INRIA 3DGS scenes (COLMAP's frame) are usually y-down. ``fgs view PATH
--up -y`` names the up axis, one of the six axis directions.

``frame`` looks at the scene's bounds from above and in front, at a distance where they fill
the view. The bounds are the 1st..99th percentiles of the points on each axis, so a few far
floaters do not shrink the scene to a dot.
"""

from __future__ import annotations

import numpy as np

from fgs_viewer.data import ViewerError

__all__ = ["UP_AXES", "parse_up", "robust_bounds", "frame"]

#: the up axes ``--up`` takes, with their directions
UP_AXES = {"+x": (1.0, 0.0, 0.0), "-x": (-1.0, 0.0, 0.0), "+y": (0.0, 1.0, 0.0), "-y": (0.0, -1.0, 0.0),
           "+z": (0.0, 0.0, 1.0), "-z": (0.0, 0.0, -1.0)}


def parse_up(text: str | None) -> str:
    """``text`` as one of ``UP_AXES`` (``x`` is read as ``+x``); ``ViewerError`` in one line
    for anything else."""
    t = "+z" if text is None else str(text).strip().lower()
    if t in ("x", "y", "z"):
        t = "+" + t
    if t not in UP_AXES:
        raise ViewerError(f"up axis {text!r} is not one of {', '.join(UP_AXES)} (the scene's up direction; "
                          "nerfstudio and INRIA 3DGS scenes are often -y: --up -y)")
    return t


def robust_bounds(points: np.ndarray, q: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) of the finite ``points`` (N,3): the ``q``-th and (100-q)-th percentile
    on each axis (all of them for fewer than 200 points)."""
    P = np.asarray(points, float).reshape(-1, 3)
    P = P[np.all(np.isfinite(P), axis=1)]
    if not len(P):
        return np.zeros(3), np.zeros(3)
    if len(P) < 200:
        return P.min(axis=0), P.max(axis=0)
    return np.percentile(P, q, axis=0), np.percentile(P, 100.0 - q, axis=0)


def frame(lower: np.ndarray, upper: np.ndarray, up: str = "+z", fov: float = np.radians(75.0),
          min_radius: float = 0.02) -> dict:
    """The camera that frames the box ``lower``..``upper`` with ``up`` (one of ``UP_AXES``)
    up: ``position``, ``look_at``, ``up`` (3-vectors) and ``near``, ``far`` (metres, scene
    units). It looks at the box's centre from a direction 35 degrees above the box's
    horizontal, from the side of the lowest-numbered horizontal axis, at the distance where
    the box's enclosing sphere fills the vertical ``fov``."""
    lo, hi = np.asarray(lower, float), np.asarray(upper, float)
    u = np.asarray(UP_AXES[parse_up(up)], float)
    centre = 0.5 * (lo + hi)
    radius = max(0.5 * float(np.linalg.norm(hi - lo)), float(min_radius))
    axis = int(np.argmax(np.abs(u)))
    h1, h2 = [np.eye(3)[i] for i in range(3) if i != axis]
    side = h1 + 0.6 * h2
    side /= np.linalg.norm(side)
    direction = np.cos(np.radians(35.0)) * side + np.sin(np.radians(35.0)) * u
    dist = 1.15 * radius / np.sin(0.5 * float(fov))
    return {"position": centre + dist * direction, "look_at": centre, "up": u,
            "near": max(1e-4, 0.01 * radius), "far": max(1000.0, 20.0 * (dist + radius))}
