"""The contract of spatial relations, and the registry that plugins fill.

A relation kind (``inside``, ``left_of``, ...) is one ``RelationKind``: whether it needs a
reference object, its parameters (default, unit, meaning), its energy for the constraints
scorer, the target region samplers draw from, the success test a simulator applies to the
final state, its direction for directional kinds, and the phrases a rule-based grounder maps
to it. Plugins contribute kinds with the ``fgs_relations`` hook, the first-party ones
(``fgs_relations``) exactly as a third-party package does; the core holds the contract and the
registry, not the list. ``relation_kinds()`` is the registry of the process-wide plugin
system; grounders (the LLM grounder's schema), samplers, scorers and the simulator's task
files all read it, so a kind registered by a package is grounded, sampled, scored and judged
without any first-party file changing. ``docs/relations.md`` gives each first-party kind's
meaning in words and numbers; ``docs/plugins.md`` shows how to write one.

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
import re
import threading
import warnings
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Callable, Mapping

import numpy as np

from fgs_core.errors import ConfigError
from fgs_core.types import Relation, Scene, SceneObject, TaskSpec

if TYPE_CHECKING:  # pragma: no cover
    from fgs_core.geometry.placement import CandidateGeometry, ObjectGeometry, TargetRegion
    from fgs_core.registry import PluginSystem

__all__ = [
    "Param",
    "RelationKind",
    "EnergyContext",
    "RegionOptions",
    "FinalState",
    "SUPPORTS",
    "SIDES",
    "relation_kinds",
    "relation_kind",
    "relation_plugins",
    "check_kinds",
    "resolve_params",
    "validate_relation",
    "frame_axes",
    "direction_of",
    "relation_direction",
    "primary_relation",
    "placement_kinds",
]


@dataclass(frozen=True)
class Param:
    """One relation parameter: its default, unit and meaning."""

    default: Any
    unit: str
    doc: str


@dataclass
class EnergyContext:
    """What energies may need besides the two objects: the scene (for cameras and the table)
    and the robot base's yaw in the world (rad) for ``frame="robot"``; ``cache`` is scratch
    space shared by the energies of one scoring call."""

    scene: Scene
    base_yaw: float = 0.0
    cache: dict = field(default_factory=dict)


@dataclass(frozen=True)
class RegionOptions:
    """The samplers' settings a target region is built with.

    ``inset_inside``/``inset_on``: a support polygon is shrunk by this fraction of the moved
    object's horizontal radius; ``clearance`` (m): the object is released this far above its
    support; ``sector_half_angle_deg``: half the angle of a directional band's sector;
    ``band_width`` (m): a band's radial width when the relation has no ``max_gap``;
    ``base_yaw`` (rad): the robot base's yaw in the world."""

    inset_inside: float = 1.0
    inset_on: float = 0.5
    clearance: float = 0.005
    sector_half_angle_deg: float = 35.0
    band_width: float = 0.15
    base_yaw: float = 0.0


@dataclass(frozen=True)
class FinalState:
    """The true final state a simulator judges a relation on (world frame, metres).

    ``object_pose`` (4x4, world from object) and ``object_hull`` (N,3, its convex hull's
    vertices in its own frame) of the moved object once it has settled; ``reference_pose``
    and ``reference_hull`` of the reference (None without one); ``region``: the target region
    the task declares in the reference's frame (``kind`` ``box`` or ``cylinder``, ``center`` (2,), ``half_extents`` (2,) or ``radius``,
    ``z_floor``, ``z_rim``; None when it declares none); ``tolerances``: the task's success
    tolerances (``fully_inside``, ``footprint_tolerance``, ``rim_tolerance``,
    ``on_height_tolerance``, ...); ``table_height`` (m); ``base_yaw`` (rad); ``cameras``: name ->
    4x4 world-from-camera pose of the cameras a relation's ``frame='camera:NAME'`` may name (the
    true poses)."""

    object_pose: np.ndarray
    object_hull: np.ndarray
    reference_pose: np.ndarray | None = None
    reference_hull: np.ndarray | None = None
    region: Mapping[str, Any] | None = None
    tolerances: Mapping[str, Any] = field(default_factory=dict)
    table_height: float = 0.0
    base_yaw: float = 0.0
    cameras: Mapping[str, Any] = field(default_factory=dict)

    def frame_axes(self, frame: str) -> tuple[np.ndarray, np.ndarray]:
        """(forward, left) x,y unit vectors of a relation frame (``robot`` or ``camera:NAME``),
        as ``frame_axes`` gives them to the energies."""
        from types import SimpleNamespace

        return frame_axes(frame, SimpleNamespace(cameras=dict(self.cameras)), None, self.base_yaw)

    def in_reference_frame(self) -> tuple[np.ndarray, np.ndarray]:
        """The moved object's origin (3,) and hull vertices (N,3) in the reference's frame,
        the frame ``region`` is given in."""
        if self.reference_pose is None:
            raise ValueError("this success test needs the reference's pose, and the state has none")
        T = np.linalg.inv(np.asarray(self.reference_pose, dtype=float)) @ np.asarray(self.object_pose, dtype=float)
        return T[:3, 3], np.asarray(self.object_hull, dtype=float) @ T[:3, :3].T + T[:3, 3]

    @staticmethod
    def _world(pose, hull) -> np.ndarray | None:
        if pose is None or hull is None:
            return None
        T = np.asarray(pose, dtype=float)
        return np.asarray(hull, dtype=float) @ T[:3, :3].T + T[:3, 3]

    @property
    def object_vertices(self) -> np.ndarray:
        """The moved object's hull vertices (N,3) in the world."""
        return self._world(self.object_pose, self.object_hull)

    @property
    def reference_vertices(self) -> np.ndarray | None:
        """The reference's hull vertices (M,3) in the world (None without a reference)."""
        return self._world(self.reference_pose, self.reference_hull)


EnergyFn = Callable[["CandidateGeometry", "SceneObject | None", dict, EnergyContext], np.ndarray]
RegionFn = Callable[[Scene, Relation, "ObjectGeometry", dict, RegionOptions], "TargetRegion"]
HoldsFn = Callable[[FinalState, dict], bool]

SUPPORTS = ("inside", "on")
SIDES = ("left", "right", "front", "back")
_SIDES = ("left", "right", "front", "back", "center")
_KIND_NAME = re.compile(r"^[a-z][a-z0-9_]*$")


@dataclass(frozen=True)
class RelationKind:
    """One relation kind, as a plugin registers it.

    ``energy(cand, ref, params, ctx)`` returns the (K,) violations (m, 0 when the relation
    holds) of K candidate placements (``fgs_core.geometry.placement.CandidateGeometry``) against the
    reference (a ``SceneObject``, None for a kind without one), with ``params`` resolved
    (defaults filled in) and an ``EnergyContext``. ``support``: ``"inside"`` or ``"on"`` when
    the object comes to rest in or on the reference (its container floor or its top, from
    ``fgs_core.geometry.placement.reference_surface``): such a kind decides where the object goes
    (``primary_relation``) and what it rests on; None for a kind whose object rests on the
    table. ``direction``: ``left``, ``right``, ``front`` or ``back`` for a directional kind
    (its ``params["frame"]`` picks the frame). ``region(scene, relation, obj, params,
    options)`` returns the ``TargetRegion`` samplers draw centroids from; None takes the
    default: the reference's support polygon for a ``support`` kind
    (``placement.support_region``), else a band about the reference from the ``min_gap`` and
    ``max_gap`` parameters, a sector for a directional kind (``placement.band_region``).
    ``holds(state, params)`` is the success test on a simulator's true ``FinalState``; None: a
    simulator cannot judge the kind (a task cannot use it as its goal). ``phrases``: the
    prepositional phrases ("in the middle of") a rule-based grounder maps to the kind."""

    kind: str
    summary: str
    energy: EnergyFn
    needs_reference: bool = True
    params: Mapping[str, Param] = field(default_factory=dict)
    support: str | None = None
    direction: str | None = None
    region: RegionFn | None = None
    holds: HoldsFn | None = None
    phrases: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if not isinstance(self.kind, str) or not _KIND_NAME.match(self.kind):
            raise ConfigError(f"relation kind {self.kind!r}: a kind is a lower-case identifier such as 'left_of'")
        if not callable(self.energy):
            raise ConfigError(f"relation kind {self.kind!r}: energy must be a function (cand, ref, params, ctx) -> (K,) array")
        if self.support not in (None, *SUPPORTS):
            raise ConfigError(f"relation kind {self.kind!r}: support must be None, 'inside' or 'on', got {self.support!r}")
        if self.direction not in (None, *SIDES):
            raise ConfigError(f"relation kind {self.kind!r}: direction must be None or one of {', '.join(SIDES)}, got {self.direction!r}")
        if self.direction is not None and "frame" not in self.params:
            raise ConfigError(f"relation kind {self.kind!r}: a directional kind needs a 'frame' parameter")
        for name, p in self.params.items():
            if not isinstance(p, Param):
                raise ConfigError(f"relation kind {self.kind!r}: parameter {name!r} must be a fgs_core.relations.Param")
        for fn_name in ("region", "holds"):
            fn = getattr(self, fn_name)
            if fn is not None and not callable(fn):
                raise ConfigError(f"relation kind {self.kind!r}: {fn_name} must be a function or None")
        if self.support is not None and not self.needs_reference:
            raise ConfigError(f"relation kind {self.kind!r}: a support kind rests on its reference, so it needs one")
        if isinstance(self.phrases, str):
            object.__setattr__(self, "phrases", (self.phrases,))


# --------------------------------------------------------------------------- the registry

_lock = threading.Lock()
# id(system) -> (system, {kind: (plugin, RelationKind)}); the system is kept so that its id
# cannot be reused while the entry lives.
_slots: dict[int, tuple[Any, dict[str, tuple[str, RelationKind]]]] = {}


def _collect(system: "PluginSystem") -> dict[str, tuple[str, RelationKind]]:
    out: dict[str, tuple[str, RelationKind]] = {}
    for plugin, offered in system.offered("fgs_relations"):
        if isinstance(offered, RelationKind):
            offered = [offered]
        for spec in offered:
            if not isinstance(spec, RelationKind):
                raise ConfigError(
                    f"plugin {plugin!r}: fgs_relations must return RelationKind objects, got {type(spec).__name__}"
                )
            if spec.kind in out:
                raise ConfigError(
                    f"relation kind {spec.kind!r} registered twice: by {out[spec.kind][0]} and by {plugin}; "
                    "rename one of them"
                )
            out[spec.kind] = (plugin, spec)
    return out


def _slot(system: "PluginSystem | None") -> dict[str, tuple[str, RelationKind]]:
    if system is None:
        from fgs_core.registry import get_plugin_system

        system = get_plugin_system()
    with _lock:
        slot = _slots.get(id(system))
        if slot is None or slot[0] is not system:
            slot = (system, _collect(system))
            _slots[id(system)] = slot
        return slot[1]


def relation_kinds(system: "PluginSystem | None" = None) -> dict[str, RelationKind]:
    """Every registered relation kind, by name, in registration order (the process-wide
    plugin system unless ``system`` is given)."""
    return {k: v[1] for k, v in _slot(system).items()}


def relation_plugins(system: "PluginSystem | None" = None) -> dict[str, str]:
    """Relation kind -> the plugin module that registered it."""
    return {k: v[0] for k, v in _slot(system).items()}


def relation_kind(kind: str, system: "PluginSystem | None" = None) -> RelationKind:
    """The registered kind ``kind``; a ``ConfigError`` listing the registered kinds otherwise."""
    kinds = _slot(system)
    if kind not in kinds:
        check_kinds([kind], system)
    return kinds[kind][1]


def check_kinds(kinds, system: "PluginSystem | None" = None) -> None:
    """Raise ConfigError for relation kinds no plugin registers, naming the registered ones."""
    known = _slot(system)
    unknown = [k for k in kinds if k not in known]
    if unknown:
        import difflib

        close = [m for k in unknown for m in difflib.get_close_matches(str(k), list(known), n=1)]
        hint = f" (did you mean {', '.join(repr(c) for c in close)}?)" if close else ""
        raise ConfigError(
            f"unknown relation kind(s) {unknown}{hint}; registered kinds: {', '.join(known) or 'none'} "
            "(a plugin adds one with the fgs_relations hook, docs/plugins.md)"
        )


def placement_kinds(system: "PluginSystem | None" = None) -> tuple[str, ...]:
    """The kinds with a ``support``: those that decide where the object comes to rest."""
    return tuple(k for k, v in relation_kinds(system).items() if v.support is not None)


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


def direction_of(side: str, forward: np.ndarray, left: np.ndarray) -> np.ndarray:
    """The x,y unit vector of ``side`` (``left``, ``right``, ``front``, ``back``, or a
    directional kind's name such as ``left_of``) for a frame's ``forward`` and ``left`` axes."""
    return _direction_of(side, forward, left)


def relation_direction(relation: Relation, scene: Scene, base_yaw: float = 0.0) -> np.ndarray | None:
    """The world x,y unit direction a directional relation points to (None for a kind
    without ``direction``)."""
    spec = relation_kind(relation.kind)
    if spec.direction is None:
        return None
    p = resolve_params(relation)
    fwd, left = frame_axes(p.get("frame", "robot"), scene, p, base_yaw)
    return _direction_of(spec.direction, fwd, left)



# --------------------------------------------------------------------------- parameters

_warned: set[tuple[str, str]] = set()


def resolve_params(relation: Relation, overrides: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The relation's parameters with defaults filled in: defaults < ``overrides`` (config) <
    ``relation.params``. Values are type-checked; unknown keys are ignored with a warning."""
    spec = relation_kind(relation.kind)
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
    for k in ("min_gap", "max_gap"):
        if k in out and isinstance(out[k], float) and out[k] < 0:
            raise ConfigError(f"relation {relation.kind!r}: {k} must be >= 0 m (a clearance), got {out[k]}")
    if isinstance(out.get("min_gap"), float) and isinstance(out.get("max_gap"), float) and out["min_gap"] > out["max_gap"]:
        raise ConfigError(
            f"relation {relation.kind!r}: min_gap {out['min_gap']} m is above max_gap {out['max_gap']} m, so no placement can meet it; "
            "lower min_gap or raise max_gap"
        )
    return out


def check_configured_params(configured: Mapping[str, Any] | None) -> dict[str, dict[str, Any]]:
    """The root config's ``relations`` (kind -> parameters) as plain dicts, each kind registered
    and its parameters valid (``resolve_params``); a ``ConfigError`` naming the key otherwise."""
    out: dict[str, dict[str, Any]] = {}
    for kind, params in dict(configured or {}).items():
        if str(kind) not in relation_kinds():
            raise ConfigError(f"relations.{kind}: no plugin registers the relation kind {kind!r}; registered: {', '.join(relation_kinds())}")
        if params is not None and not isinstance(params, Mapping):
            raise ConfigError(f"relations.{kind} must map parameter names to values, got {params!r}")
        out[str(kind)] = {str(k): v for k, v in dict(params or {}).items()}
        try:
            resolve_params(Relation(str(kind), "_", "_", out[str(kind)]))
        except ConfigError as exc:
            raise ConfigError(f"relations.{kind}: {exc}") from None
    return out


def with_configured_params(task: TaskSpec, configured: Mapping[str, Any] | None) -> TaskSpec:
    """``task`` with the configured parameters of each relation's kind written into the
    relation (its own parameters win): the grounded record, the samplers' region and the
    scorer's energy then read the same numbers."""
    conf = check_configured_params(configured)
    if not conf:
        return task
    import dataclasses

    rels = tuple(dataclasses.replace(r, params={**conf.get(r.kind, {}), **dict(r.params or {})}) if r.kind in conf else r for r in task.relations)
    return dataclasses.replace(task, relations=rels)


def validate_relation(relation: Relation, scene: Scene | None = None) -> dict[str, Any]:
    """Check a relation against its definition (kind, reference, parameters); returns its
    resolved parameters. Raises ConfigError with the problem named."""
    spec = relation_kind(relation.kind)
    if spec.needs_reference and not relation.reference:
        raise ConfigError(f"relation {relation.kind!r} on {relation.subject!r} needs a reference object")
    if scene is not None and relation.reference:
        ids = [o.id for o in scene.objects]
        if relation.reference not in ids:
            raise ConfigError(f"relation {relation.kind!r}: reference {relation.reference!r} is not in the scene ({', '.join(ids)})")
    return resolve_params(relation)



def primary_relation(task: TaskSpec) -> Relation | None:
    """The relation that decides where the object goes: the first relation of a kind with a
    ``support`` (``inside``, ``on``, ...) and a reference, else the first relation with a
    reference, else None."""
    kinds = relation_kinds()
    for r in task.relations:
        spec = kinds.get(r.kind)
        if spec is not None and spec.support is not None and r.reference:
            return r
    for r in task.relations:
        if r.reference:
            return r
    return None
