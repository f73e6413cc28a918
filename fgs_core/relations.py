"""The spatial relations' definitions: for each kind, whether it needs a reference object,
its parameters (default, unit, meaning) and a one-line summary; how parameters resolve; the
frames that give directional relations their direction.

One definition per kind, used by the grounders (which kinds exist), the samplers (the target
region's parameters and direction) and the scorers (whose energies, in
``fgs_scorers.energies``, read the resolved parameters). ``docs/relations.md`` gives each
relation's meaning in words and numbers.

Frames for directions: ``frame="robot"`` (the default) is the robot base frame with x forward
(away from the base) and y to the left, seen by a viewer standing at the base looking along
+x: ``left_of`` is +y, ``right_of`` -y, ``in_front_of`` is nearer the viewer (-x) and
``behind`` farther (+x). ``frame="camera:NAME"`` uses a named camera the same way (left is the
camera's -x, in front is towards the camera), the camera found in the scene's ``cameras``
(a mapping or sequence of ``CameraInfo``) or given as ``params["T_world_cam"]`` (4x4).

numpy only.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from fgs_core.interfaces import ConfigError
from fgs_core.types import RELATION_KINDS, Relation, Scene, TaskSpec

__all__ = [
    "Param",
    "RelationSpec",
    "RELATIONS",
    "DIRECTIONAL",
    "PLACEMENT_KINDS",
    "resolve_params",
    "validate_relation",
    "check_kinds",
    "frame_axes",
    "relation_direction",
    "primary_relation",
]


@dataclass(frozen=True)
class Param:
    """One relation parameter: its default, unit and meaning."""

    default: Any
    unit: str
    doc: str


@dataclass(frozen=True)
class RelationSpec:
    """A relation kind: whether it needs a reference object, its parameters, a summary."""

    kind: str
    needs_reference: bool
    params: Mapping[str, Param]
    summary: str


DIRECTIONAL = ("left_of", "right_of", "in_front_of", "behind")
_SIDES = ("left", "right", "front", "back", "center")


# --------------------------------------------------------------------------- frames


def _camera_pose(name: str, scene: Scene, params: Mapping[str, Any]) -> np.ndarray:
    if params.get("T_world_cam") is not None:
        T = np.asarray(params["T_world_cam"], dtype=float)
        if T.shape != (4, 4):
            raise ConfigError(f"relation param T_world_cam must be a 4x4 matrix, got shape {T.shape}")
        return T
    cams = scene.cameras if scene is not None else ()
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


# --------------------------------------------------------------------------- definitions


_FRAME = Param("robot", "-", "direction frame: 'robot' (x forward, y left) or 'camera:NAME'")

RELATIONS: dict[str, RelationSpec] = {
    "inside": RelationSpec(
        "inside", True,
        {
            "margin": Param(0.01, "m", "the centroid must be at least this far inside the container's interior polygon"),
            "footprint_weight": Param(1.0, "-", "weight of the mean overhang of the footprint beyond the interior polygon"),
            "height_tol": Param(0.01, "m", "how far the bottom may sink below the floor"),
        },
        "containment in a container's interior, a margin from the walls, below the rim",
    ),
    "on": RelationSpec(
        "on", True,
        {
            "margin": Param(0.0, "m", "the centroid must be at least this far inside the surface polygon"),
            "overlap": Param(0.6, "fraction", "the fraction of the footprint that must lie over the surface"),
            "height_tol": Param(0.01, "m", "allowed gap between the object's bottom and the surface"),
        },
        "resting on a support surface with enough footprint overlap",
    ),
    "near": RelationSpec(
        "near", True,
        {
            "min_gap": Param(0.0, "m", "smallest clearance to the reference (or distance to the side anchor)"),
            "max_gap": Param(0.08, "m", "largest clearance to the reference (or distance to the side anchor)"),
            "side": Param(None, "-", "optional anchor on the reference: left, right, front, back or center"),
            "side_fraction": Param(0.8, "fraction", "how far from the reference's centre towards its edge the anchor lies"),
            "frame": _FRAME,
        },
        "a clearance band to the reference, or closeness to a side of it",
    ),
    "next_to": RelationSpec(
        "next_to", True,
        {
            "min_gap": Param(0.0, "m", "smallest clearance to the reference"),
            "max_gap": Param(0.04, "m", "largest clearance to the reference"),
            "side": Param(None, "-", "optional anchor on the reference: left, right, front, back or center"),
            "side_fraction": Param(0.8, "fraction", "how far from the reference's centre towards its edge the anchor lies"),
            "frame": _FRAME,
        },
        "a tight clearance band to the reference",
    ),
    "away_from": RelationSpec(
        "away_from", True,
        {"min_gap": Param(0.10, "m", "smallest clearance to the reference")},
        "keep-out: at least min_gap of clearance from the reference",
    ),
    "aligned_with": RelationSpec(
        "aligned_with", True,
        {
            "offset_deg": Param(0.0, "deg", "wanted angle between the two principal axes (90: perpendicular)"),
            "tolerance_deg": Param(10.0, "deg", "allowed deviation before the energy grows"),
            "symmetric": Param(True, "bool", "axes are undirected (180 deg periodic)"),
        },
        "yaw alignment of the object's principal axis with the reference's",
    ),
    "upright": RelationSpec(
        "upright", False,
        {"max_tilt_deg": Param(10.0, "deg", "allowed tilt of the object's current vertical")},
        "the object keeps its current vertical",
    ),
}
for _k in DIRECTIONAL:
    RELATIONS[_k] = RelationSpec(
        _k, True,
        {
            "min_gap": Param(0.01, "m", "smallest clearance along the direction"),
            "max_gap": Param(0.20, "m", "largest clearance along the direction"),
            "lateral_slack": Param(0.03, "m", "allowed sideways offset beyond the reference's half width"),
            "frame": _FRAME,
        },
        f"{_k.replace('_', ' ')} the reference, seen from the frame's viewer",
    )


def check_kinds(kinds) -> None:
    """Raise ConfigError for a relation kind without a definition here."""
    unknown = [k for k in kinds if k not in RELATIONS]
    if unknown:
        raise ConfigError(f"unknown relation kind(s) {unknown}; the constraints scorer knows: {', '.join(sorted(RELATIONS))}")


check_kinds(RELATION_KINDS)  # every kind of fgs_core.types has a definition

_warned: set[tuple[str, str]] = set()


def resolve_params(relation: Relation, overrides: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The relation's parameters with defaults filled in: defaults < ``overrides`` (config) <
    ``relation.params``. Values are type-checked; unknown keys are ignored with a warning."""
    spec = RELATIONS.get(relation.kind)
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
    """Check a relation against its definition (kind, reference, parameters); returns its
    resolved parameters. Raises ConfigError with the problem named."""
    check_kinds([relation.kind])
    spec = RELATIONS[relation.kind]
    if spec.needs_reference and not relation.reference:
        raise ConfigError(f"relation {relation.kind!r} on {relation.subject!r} needs a reference object")
    if scene is not None and relation.reference:
        ids = [o.id for o in scene.objects]
        if relation.reference not in ids:
            raise ConfigError(f"relation {relation.kind!r}: reference {relation.reference!r} is not in the scene ({', '.join(ids)})")
    return resolve_params(relation)


PLACEMENT_KINDS = ("inside", "on")


def primary_relation(task: TaskSpec) -> Relation | None:
    """The relation that decides where the object goes: the first ``inside``/``on`` relation
    with a reference, else the first relation with a reference, else None."""
    for r in task.relations:
        if r.kind in PLACEMENT_KINDS and r.reference:
            return r
    for r in task.relations:
        if r.reference:
            return r
    return None
