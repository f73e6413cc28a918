"""The first-party relations' success tests on a simulator's true final state.

``inside`` and ``on`` judge the moved object against the target region the task declares in
the reference's frame (``FinalState.region``): its centroid over the region's footprint (a box
or a cylinder), with ``tolerances["fully_inside"]`` every hull vertex too (within
``footprint_tolerance``); then, for ``inside``, the centroid between the floor (less 5 mm) and
the rim (plus ``rim_tolerance``); for ``on``, the lowest hull vertex within 1 cm below and
``on_height_tolerance`` above the region's floor. Stability (the object at rest) is the
simulator's own part of the test. numpy only.
"""

from __future__ import annotations

import numpy as np

from fgs_core.relations import FinalState

__all__ = ["holds_inside", "holds_on", "over_region"]


def over_region(region, pts: np.ndarray, grow: float) -> np.ndarray:
    """(n,) mask of reference-frame points whose x,y lie over the region's footprint grown by
    ``grow`` (m)."""
    ctr = np.asarray(region["center"], dtype=float)
    d = pts[:, :2] - ctr
    if region["kind"] == "cylinder":
        return np.hypot(d[:, 0], d[:, 1]) <= region["radius"] + grow
    h = np.asarray(region["half_extents"], dtype=float) + grow
    return np.all(np.abs(d) <= h, axis=1)


def _over(state: FinalState) -> tuple[bool, np.ndarray, np.ndarray]:
    if state.region is None:
        raise ValueError("inside/on are judged against the task's target region, and this state has none")
    c, verts = state.in_reference_frame()
    s = state.tolerances
    if not over_region(state.region, c[None], 0.0)[0]:
        return False, c, verts
    if s.get("fully_inside") and not np.all(over_region(state.region, verts, float(s.get("footprint_tolerance", 0.0)))):
        return False, c, verts
    return True, c, verts


def holds_inside(state: FinalState, params: dict) -> bool:
    ok, c, _ = _over(state)
    reg, s = state.region, state.tolerances
    return bool(ok and reg["z_floor"] - 0.005 <= c[2] <= reg["z_rim"] + float(s.get("rim_tolerance", 0.0)))


def holds_on(state: FinalState, params: dict) -> bool:
    ok, _, verts = _over(state)
    reg, s = state.region, state.tolerances
    low = float(verts[:, 2].min())
    return bool(ok and reg["z_floor"] - 0.01 <= low <= reg["z_floor"] + float(s.get("on_height_tolerance", 0.0)))
