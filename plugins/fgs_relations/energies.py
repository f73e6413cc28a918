"""The first-party relations' energies E_k (pure functions, vectorised over candidates).

Each energy takes the moved object's geometry under K candidate transforms
(``fgs_core.geometry.placement.CandidateGeometry``), the reference object (``SceneObject`` or None), the
relation's parameters (defaults merged in) and an ``fgs_core.relations.EnergyContext``, and
returns a (K,) array of violations: 0 when the relation holds, growing with how badly it is
broken. Energies are in metres (angles are turned into metres by an arm length), so weights
w_k are comparable across kinds. ``docs/relations.md`` gives every formula and parameter.
numpy only.
"""

from __future__ import annotations

import math

import numpy as np

from fgs_core.geometry.placement import (
    CandidateGeometry,
    directional_offsets,
    footprint_clearance,
    object_geometry,
    polygon_signed_distance,
    reference_surface,
    side_anchor,
)
from fgs_core.relations import direction_of as _direction_of
from fgs_core.relations import frame_axes
from fgs_core.types import SceneObject

__all__ = [
    "energy_inside",
    "energy_on",
    "energy_near",
    "energy_next_to",
    "energy_away_from",
    "energy_aligned_with",
    "energy_upright",
    "energy_direction",
    "gap",
]


# --------------------------------------------------------------------------- helpers


def _xy(a: np.ndarray) -> np.ndarray:
    return a[..., :2]


def gap(cand: CandidateGeometry, ref: SceneObject) -> np.ndarray:
    """(K,) horizontal clearance (m) between the moved object's footprint and the reference's
    (``fgs_core.geometry.placement.footprint_clearance``: 0 when they touch or overlap), the measure the
    success tests judge too."""
    return footprint_clearance(cand.polygon, object_geometry(ref).polygon)


def _relu(x: np.ndarray) -> np.ndarray:
    return np.maximum(x, 0.0)


def _wrap(a: np.ndarray, period: float) -> np.ndarray:
    return (a + period / 2) % period - period / 2


# --------------------------------------------------------------------------- energies


def energy_inside(cand, ref, p, ctx):
    surf = reference_surface(ref, "inside")
    sd_c = polygon_signed_distance(surf.polygon, _xy(cand.centroid))
    sd_f = cand.footprint_distance(surf.polygon)
    rim = surf.height + surf.wall_height
    e = _relu(sd_c + p["margin"])
    e = e + p["footprint_weight"] * _relu(sd_f).mean(axis=1)
    e = e + _relu(cand.bottom - (rim + p["height_tol"] if surf.wall_height <= 0 else rim))
    e = e + _relu(surf.height - p["height_tol"] - cand.bottom)
    return e


def energy_on(cand, ref, p, ctx):
    surf = reference_surface(ref, "on")
    sd_c = polygon_signed_distance(surf.polygon, _xy(cand.centroid))
    sd_f = cand.footprint_distance(surf.polygon)
    frac = (sd_f <= 0.0).mean(axis=1)
    e = _relu(sd_c + p["margin"])
    e = e + _relu(p["overlap"] - frac) * cand.obj.radius
    e = e + _relu(np.abs(cand.bottom - surf.height) - p["height_tol"])
    return e


def _side_anchor(ref: SceneObject, p, ctx) -> np.ndarray:
    rg = object_geometry(ref)
    if p["side"] in (None, "", "center"):
        return rg.centroid[:2]
    fwd, left = frame_axes(p["frame"], ctx.scene, p, ctx.base_yaw)
    return side_anchor(rg.polygon, rg.centroid, _direction_of(p["side"], fwd, left), p["side_fraction"])


def _energy_band(cand, ref, p, ctx):
    if p["side"] is not None:
        dist = np.linalg.norm(_xy(cand.centroid) - _side_anchor(ref, p, ctx), axis=1)
        return _relu(p["min_gap"] - dist) + _relu(dist - p["max_gap"])
    g = gap(cand, ref)
    return _relu(p["min_gap"] - g) + _relu(g - p["max_gap"])


def energy_near(cand, ref, p, ctx):
    return _energy_band(cand, ref, p, ctx)


def energy_next_to(cand, ref, p, ctx):
    return _energy_band(cand, ref, p, ctx)


def energy_direction(kind):
    """The energy of the directional kind ``kind`` (``left_of``, ``right_of``, ``in_front_of``, ``behind``)."""
    def fn(cand, ref, p, ctx):
        fwd, left = frame_axes(p["frame"], ctx.scene, p, ctx.base_yaw)
        a = _direction_of(kind, fwd, left)
        gap, lateral, half_width = directional_offsets(cand.polygon, object_geometry(ref).polygon, a)
        return _relu(p["min_gap"] - gap) + _relu(gap - p["max_gap"]) + _relu(lateral - half_width - p["lateral_slack"])

    fn.__name__ = f"energy_{kind}"
    return fn


def energy_aligned_with(cand, ref, p, ctx):
    rg = object_geometry(ref)
    period = math.pi if p["symmetric"] else 2 * math.pi
    target = rg.axis_yaw + math.radians(p["offset_deg"])
    delta = np.abs(_wrap(cand.obj.axis_yaw + cand.yaw - target, period))
    return cand.obj.half_length * _relu(delta - math.radians(p["tolerance_deg"]))


def energy_upright(cand, ref, p, ctx):
    half_height = 0.5 * (cand.obj.above + cand.obj.below)
    return half_height * _relu(cand.tilt - math.radians(p["max_tilt_deg"]))


def energy_away_from(cand, ref, p, ctx):
    return _relu(p["min_gap"] - gap(cand, ref))


