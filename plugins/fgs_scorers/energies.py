"""Energies E_k of the spatial relations (pure functions, vectorised over candidates).

Each energy takes the moved object's geometry under K candidate transforms
(``geometry.CandidateGeometry``), the reference object (``SceneObject`` or None), the
relation's parameters (defaults merged in) and an ``EnergyContext``, and returns a (K,) array
of violations: 0 when the relation holds, growing with how badly it is broken. Energies are
in metres (angles are turned into metres by an arm length), so weights w_k are comparable
across kinds. ``docs/relations.md`` gives every formula and parameter.

Frames for directions: ``frame="robot"`` (the default) is the robot base frame with x forward
(away from the base) and y to the left, seen by a viewer standing at the base looking along
+x: ``left_of`` is +y, ``right_of`` -y, ``in_front_of`` is nearer the viewer (-x) and
``behind`` farther (+x). ``frame="camera:NAME"`` uses a named camera the same way (left is the
camera's -x, in front is towards the camera), the camera found in the scene's ``cameras``
(a mapping or sequence of ``CameraInfo``) or given as ``params["T_world_cam"]`` (4x4).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping

import numpy as np

from fgs_core.interfaces import ConfigError
from fgs_core.types import RELATION_KINDS, Relation, Scene, SceneObject

from fgs_scorers.geometry import (
    CandidateGeometry,
    object_geometry,
    polygon_signed_distance,
    reference_surface,
    support_function,
)

__all__ = [
    "Param",
    "EnergySpec",
    "ENERGIES",
    "EnergyContext",
    "resolve_params",
    "validate_relation",
    "frame_axes",
    "relation_direction",
    "relation_energy",
    "check_kinds",
    "DIRECTIONAL",
]


@dataclass(frozen=True)
class Param:
    """One relation parameter: its default, unit and meaning."""

    default: Any
    unit: str
    doc: str


@dataclass(frozen=True)
class EnergySpec:
    """A relation kind's energy: the function, whether it needs a reference, its parameters."""

    kind: str
    fn: Callable[..., np.ndarray]
    needs_reference: bool
    params: Mapping[str, Param]
    summary: str


@dataclass
class EnergyContext:
    """What energies may need besides the two objects: the scene (for cameras and the table)
    and the robot base's yaw in the world (rad) for ``frame="robot"``."""

    scene: Scene
    base_yaw: float = 0.0
    cache: dict = field(default_factory=dict)


DIRECTIONAL = ("left_of", "right_of", "in_front_of", "behind")
_SIDES = ("left", "right", "front", "back", "center")


# --------------------------------------------------------------------------- frames


def _camera_pose(name: str, scene: Scene, params: Mapping[str, Any]) -> np.ndarray:
    if params.get("T_world_cam") is not None:
        T = np.asarray(params["T_world_cam"], dtype=float)
        if T.shape != (4, 4):
            raise ConfigError(f"relation param T_world_cam must be a 4x4 matrix, got shape {T.shape}")
        return T
    cams = getattr(scene, "cameras", None)
    found: dict[str, np.ndarray] = {}
    if isinstance(cams, Mapping):
        for k, v in cams.items():
            found[str(k)] = np.asarray(getattr(v, "T_world_cam", v), dtype=float)
    elif cams is not None:
        for v in cams:
            found[str(getattr(v, "name", ""))] = np.asarray(v.T_world_cam, dtype=float)
    if name not in found:
        raise ConfigError(
            f"relation frame 'camera:{name}': the scene has no camera {name!r} "
            f"(cameras: {', '.join(sorted(found)) or 'none'}); use frame='robot' or give params.T_world_cam"
        )
    return found[name]


def frame_axes(frame: str, scene: Scene, params: Mapping[str, Any] | None = None, base_yaw: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """(forward, left) unit x,y vectors in the world for a relation frame: ``forward`` points
    away from the viewer, ``left`` to the viewer's left."""
    params = params or {}
    f = (frame or "robot").strip()
    if f in ("robot", "base", "world"):
        fwd = np.array([math.cos(base_yaw), math.sin(base_yaw)])
        return fwd, np.array([-fwd[1], fwd[0]])
    name = f[len("camera:"):] if f.startswith("camera:") else f
    T = _camera_pose(name, scene, params)
    fwd = T[:2, 2].copy()
    left = -T[:2, 0].copy()
    if np.linalg.norm(fwd) < 1e-6:  # a camera looking straight down: forward is its image up
        fwd = -T[:2, 1].copy()
    fwd /= np.linalg.norm(fwd)
    left = left - (left @ fwd) * fwd
    left = left / np.linalg.norm(left) if np.linalg.norm(left) > 1e-9 else np.array([-fwd[1], fwd[0]])
    return fwd, left


def _direction_of(word: str, fwd: np.ndarray, left: np.ndarray) -> np.ndarray:
    return {
        "left_of": left,
        "left": left,
        "right_of": -left,
        "right": -left,
        "in_front_of": -fwd,
        "front": -fwd,
        "behind": fwd,
        "back": fwd,
    }[word]


def relation_direction(relation: Relation, scene: Scene, base_yaw: float = 0.0) -> np.ndarray | None:
    """The world x,y unit direction a directional relation points to (None for others)."""
    if relation.kind not in DIRECTIONAL:
        return None
    p = resolve_params(relation)
    fwd, left = frame_axes(p["frame"], scene, p, base_yaw)
    return _direction_of(relation.kind, fwd, left)


# --------------------------------------------------------------------------- helpers


def _xy(a: np.ndarray) -> np.ndarray:
    return a[..., :2]


def _unit(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    n = np.linalg.norm(v, axis=-1)
    safe = np.where(n > 1e-9, n, 1.0)
    u = v / safe[..., None]
    u = np.where((n > 1e-9)[..., None], u, np.array([1.0, 0.0]))
    return u, n


def _gap(cand: CandidateGeometry, ref: SceneObject) -> np.ndarray:
    """Horizontal clearance (m) between the moved object and the reference along the line of
    their centroids: centroid distance minus each one's extent along that line."""
    rg = object_geometry(ref)
    d = _xy(cand.centroid) - rg.centroid[:2]
    u, dist = _unit(d)
    ext_ref = support_function(rg.polygon, rg.centroid[:2], u)
    ext_obj = support_function(_xy(cand.hull), _xy(cand.centroid), -u)
    return dist - ext_ref - ext_obj


def _relu(x: np.ndarray) -> np.ndarray:
    return np.maximum(x, 0.0)


def _wrap(a: np.ndarray, period: float) -> np.ndarray:
    return (a + period / 2) % period - period / 2


# --------------------------------------------------------------------------- energies


def energy_inside(cand, ref, p, ctx):
    surf = reference_surface(ref, "inside")
    sd_c = polygon_signed_distance(surf.polygon, _xy(cand.centroid))
    sd_f = polygon_signed_distance(surf.polygon, _xy(cand.footprint))
    rim = surf.height + surf.wall_height
    e = _relu(sd_c + p["margin"])
    e = e + p["footprint_weight"] * _relu(sd_f).mean(axis=1)
    e = e + _relu(cand.bottom - (rim + p["height_tol"] if surf.wall_height <= 0 else rim))
    e = e + _relu(surf.height - p["height_tol"] - cand.bottom)
    return e


def energy_on(cand, ref, p, ctx):
    surf = reference_surface(ref, "on")
    sd_c = polygon_signed_distance(surf.polygon, _xy(cand.centroid))
    sd_f = polygon_signed_distance(surf.polygon, _xy(cand.footprint))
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
    u = _direction_of(p["side"], fwd, left)
    return rg.centroid[:2] + u * float(support_function(rg.polygon, rg.centroid[:2], u[None])[0]) * p["side_fraction"]


def _energy_band(cand, ref, p, ctx):
    if p["side"] is not None:
        dist = np.linalg.norm(_xy(cand.centroid) - _side_anchor(ref, p, ctx), axis=1)
        return _relu(p["min_gap"] - dist) + _relu(dist - p["max_gap"])
    gap = _gap(cand, ref)
    return _relu(p["min_gap"] - gap) + _relu(gap - p["max_gap"])


def energy_near(cand, ref, p, ctx):
    return _energy_band(cand, ref, p, ctx)


def energy_next_to(cand, ref, p, ctx):
    return _energy_band(cand, ref, p, ctx)


def _energy_direction(kind):
    def fn(cand, ref, p, ctx):
        fwd, left = frame_axes(p["frame"], ctx.scene, p, ctx.base_yaw)
        a = _direction_of(kind, fwd, left)
        perp = np.array([-a[1], a[0]])
        rg = object_geometry(ref)
        d = _xy(cand.centroid) - rg.centroid[:2]
        along = d @ a
        ext_ref = float(support_function(rg.polygon, rg.centroid[:2], a[None])[0])
        ext_obj = support_function(_xy(cand.hull), _xy(cand.centroid), np.broadcast_to(-a, (len(cand), 2)))
        gap = along - ext_ref - ext_obj
        half_width = float(max(support_function(rg.polygon, rg.centroid[:2], perp[None])[0],
                               support_function(rg.polygon, rg.centroid[:2], -perp[None])[0]))
        lateral = np.abs(d @ perp)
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
    return _relu(p["min_gap"] - _gap(cand, ref))


_FRAME = Param("robot", "-", "direction frame: 'robot' (x forward, y left) or 'camera:NAME'")

ENERGIES: dict[str, EnergySpec] = {
    "inside": EnergySpec(
        "inside", energy_inside, True,
        {
            "margin": Param(0.01, "m", "the centroid must be at least this far inside the container's interior polygon"),
            "footprint_weight": Param(1.0, "-", "weight of the mean overhang of the footprint beyond the interior polygon"),
            "height_tol": Param(0.01, "m", "how far the bottom may sink below the floor"),
        },
        "containment in a container's interior, a margin from the walls, below the rim",
    ),
    "on": EnergySpec(
        "on", energy_on, True,
        {
            "margin": Param(0.0, "m", "the centroid must be at least this far inside the surface polygon"),
            "overlap": Param(0.6, "fraction", "the fraction of the footprint that must lie over the surface"),
            "height_tol": Param(0.01, "m", "allowed gap between the object's bottom and the surface"),
        },
        "resting on a support surface with enough footprint overlap",
    ),
    "near": EnergySpec(
        "near", energy_near, True,
        {
            "min_gap": Param(0.0, "m", "smallest clearance to the reference (or distance to the side anchor)"),
            "max_gap": Param(0.08, "m", "largest clearance to the reference (or distance to the side anchor)"),
            "side": Param(None, "-", "optional anchor on the reference: left, right, front, back or center"),
            "side_fraction": Param(0.8, "fraction", "how far from the reference's centre towards its edge the anchor lies"),
            "frame": _FRAME,
        },
        "a clearance band to the reference, or closeness to a side of it",
    ),
    "next_to": EnergySpec(
        "next_to", energy_next_to, True,
        {
            "min_gap": Param(0.0, "m", "smallest clearance to the reference"),
            "max_gap": Param(0.04, "m", "largest clearance to the reference"),
            "side": Param(None, "-", "optional anchor on the reference: left, right, front, back or center"),
            "side_fraction": Param(0.8, "fraction", "how far from the reference's centre towards its edge the anchor lies"),
            "frame": _FRAME,
        },
        "a tight clearance band to the reference",
    ),
    "away_from": EnergySpec(
        "away_from", energy_away_from, True,
        {"min_gap": Param(0.10, "m", "smallest clearance to the reference")},
        "keep-out: at least min_gap of clearance from the reference",
    ),
    "aligned_with": EnergySpec(
        "aligned_with", energy_aligned_with, True,
        {
            "offset_deg": Param(0.0, "deg", "wanted angle between the two principal axes (90: perpendicular)"),
            "tolerance_deg": Param(10.0, "deg", "allowed deviation before the energy grows"),
            "symmetric": Param(True, "bool", "axes are undirected (180 deg periodic)"),
        },
        "yaw alignment of the object's principal axis with the reference's",
    ),
    "upright": EnergySpec(
        "upright", energy_upright, False,
        {"max_tilt_deg": Param(10.0, "deg", "allowed tilt of the object's current vertical")},
        "the object keeps its current vertical",
    ),
}
for _k in DIRECTIONAL:
    ENERGIES[_k] = EnergySpec(
        _k, _energy_direction(_k), True,
        {
            "min_gap": Param(0.01, "m", "smallest clearance along the direction"),
            "max_gap": Param(0.20, "m", "largest clearance along the direction"),
            "lateral_slack": Param(0.03, "m", "allowed sideways offset beyond the reference's half width"),
            "frame": _FRAME,
        },
        f"{_k.replace('_', ' ')} the reference, seen from the frame's viewer",
    )


def check_kinds(kinds) -> None:
    """Raise ConfigError for a relation kind without an energy."""
    unknown = [k for k in kinds if k not in ENERGIES]
    if unknown:
        raise ConfigError(f"unknown relation kind(s) {unknown}; the constraints scorer knows: {', '.join(sorted(ENERGIES))}")


check_kinds(RELATION_KINDS)  # every kind of fgs_core.types has an energy

_warned: set[tuple[str, str]] = set()


def resolve_params(relation: Relation, overrides: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The relation's parameters with defaults filled in: defaults < ``overrides`` (config) <
    ``relation.params``. Values are type-checked; unknown keys are ignored with a warning."""
    spec = ENERGIES.get(relation.kind)
    if spec is None:
        check_kinds([relation.kind])
    out = {k: v.default for k, v in spec.params.items()}
    for source in (overrides or {}), relation.params or {}:
        for k, v in dict(source).items():
            if k in spec.params:
                out[k] = v
            elif k != "T_world_cam" and not str(k).startswith("_") and (relation.kind, k) not in _warned:
                _warned.add((relation.kind, k))
                warnings.warn(
                    f"relation {relation.kind!r}: unknown parameter {k!r} ignored; known: {', '.join(spec.params)}",
                    stacklevel=2,
                )
    if "T_world_cam" in (relation.params or {}):
        out["T_world_cam"] = relation.params["T_world_cam"]
    for k, prm in spec.params.items():
        v = out[k]
        if prm.unit in ("m", "deg", "fraction", "-") and isinstance(prm.default, float):
            try:
                out[k] = float(v)
            except (TypeError, ValueError):
                raise ConfigError(f"relation {relation.kind!r}: parameter {k!r} must be a number ({prm.unit}), got {v!r}") from None
    if "symmetric" in out:
        out["symmetric"] = out["symmetric"] not in (False, 0, "false", "False", "no")
    if "side" in out and out["side"] is not None and out["side"] not in _SIDES:
        raise ConfigError(f"relation {relation.kind!r}: side must be one of {', '.join(_SIDES)}, got {out['side']!r}")
    if "frame" in out and not isinstance(out["frame"], str):
        raise ConfigError(f"relation {relation.kind!r}: frame must be 'robot' or 'camera:NAME', got {out['frame']!r}")
    return out


def validate_relation(relation: Relation, scene: Scene | None = None) -> dict[str, Any]:
    """Check a relation against the energies (kind, reference, parameters); returns its
    resolved parameters. Raises ConfigError with the problem named."""
    check_kinds([relation.kind])
    spec = ENERGIES[relation.kind]
    if spec.needs_reference and not relation.reference:
        raise ConfigError(f"relation {relation.kind!r} on {relation.subject!r} needs a reference object")
    if scene is not None and relation.reference:
        ids = [o.id for o in scene.objects]
        if relation.reference not in ids:
            raise ConfigError(f"relation {relation.kind!r}: reference {relation.reference!r} is not in the scene ({', '.join(ids)})")
    return resolve_params(relation)


def relation_energy(
    relation: Relation,
    cand: CandidateGeometry,
    ctx: EnergyContext,
    overrides: Mapping[str, Any] | None = None,
) -> np.ndarray:
    """E_k (K,) of one relation for the candidates ``cand`` (unweighted)."""
    spec = ENERGIES.get(relation.kind)
    if spec is None:
        check_kinds([relation.kind])
    params = resolve_params(relation, overrides)
    ref = ctx.scene.object(relation.reference) if relation.reference else None
    if spec.needs_reference and ref is None:
        raise ConfigError(f"relation {relation.kind!r} on {relation.subject!r} needs a reference object")
    if len(cand) == 0:
        return np.zeros(0)
    e = spec.fn(cand, ref, params, ctx)
    return np.nan_to_num(np.asarray(e, dtype=float), nan=1e3, posinf=1e3)
