"""The data that flows between the stages of forecast-gs.

Conventions, for every type in this module:

* World frame: z up, metres, right-handed. The robot base and the table live in it.
* Camera frames: OpenCV convention (x right, y down, z forward, into the scene).
* Rigid transforms are 4x4 homogeneous matrices ``T_a_b`` that map points in frame ``b``
  to frame ``a`` (``p_a = T_a_b @ p_b``).
* Rotations are 3x3 matrices; where a quaternion appears it is ``(w, x, y, z)`` and says so.
* Joint angles are radians, times seconds.

All types are frozen dataclasses holding numpy arrays. ``to_json()`` turns them into plain
Python data (lists, floats, strings) for ``episode.json``.
"""

from __future__ import annotations

import dataclasses
import math
import re
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Literal, Mapping, Sequence

import numpy as np

from fgs_core.errors import ConfigError

__all__ = [
    "Bounds",
    "CameraInfo",
    "Detection",
    "ObjectInstance",
    "UNNAMED_PREFIX",
    "RGBDFrame",
    "RobotState",
    "Observation",
    "SupportSurface",
    "SceneObject",
    "Scene",
    "Rendering",
    "FeatureMap",
    "Relation",
    "TaskSpec",
    "Candidate",
    "Score",
    "JointTrajectory",
    "PlanSegment",
    "Plan",
    "PLAN_STATUSES",
    "Forecast",
    "Outcome",
    "FAILURE_REASONS",
    "EpisodeResult",
    "to_jsonable",
    "make_transform",
]


def to_jsonable(value: Any) -> Any:
    """Convert numpy arrays, dataclasses and tuples into JSON-ready Python data."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        if hasattr(value, "to_json"):
            return value.to_json()
        return {f.name: to_jsonable(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, np.ndarray):
        return to_jsonable(value.tolist())
    if isinstance(value, (np.floating, float)):
        v = float(value)
        return v if math.isfinite(v) else None
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (np.bool_,)):
        return bool(value)
    if isinstance(value, Mapping):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_jsonable(v) for v in value]
    return value


def make_transform(rotation: np.ndarray | None = None, translation: Sequence[float] | None = None) -> np.ndarray:
    """Build a 4x4 rigid transform from a 3x3 rotation and a translation (metres)."""
    T = np.eye(4)
    if rotation is not None:
        T[:3, :3] = np.asarray(rotation, dtype=float)
    if translation is not None:
        T[:3, 3] = np.asarray(translation, dtype=float)
    return T


# --------------------------------------------------------------------------- sensing


@dataclass(frozen=True)
class Bounds:
    """An axis-aligned box in the world frame, metres."""

    lower: np.ndarray  # (3,)
    upper: np.ndarray  # (3,)

    @property
    def center(self) -> np.ndarray:
        return (np.asarray(self.lower) + np.asarray(self.upper)) / 2.0

    @property
    def extent(self) -> np.ndarray:
        return np.asarray(self.upper) - np.asarray(self.lower)

    def contains(self, points: np.ndarray) -> np.ndarray:
        """Boolean mask over (N,3) points inside the box (inclusive)."""
        p = np.atleast_2d(points)
        return np.all((p >= self.lower) & (p <= self.upper), axis=-1)

    @classmethod
    def from_points(cls, points: np.ndarray) -> "Bounds":
        p = np.asarray(points, dtype=float).reshape(-1, 3)
        return cls(lower=p.min(axis=0), upper=p.max(axis=0))

    def to_json(self) -> dict:
        return {"lower": to_jsonable(self.lower), "upper": to_jsonable(self.upper)}


@dataclass(frozen=True)
class CameraInfo:
    """A calibrated pinhole camera.

    ``K`` is the 3x3 intrinsic matrix (pixels), ``T_world_cam`` the 4x4 pose of the camera in
    the world with the camera frame in the OpenCV convention.
    """

    name: str
    K: np.ndarray
    width: int
    height: int
    T_world_cam: np.ndarray

    @property
    def T_cam_world(self) -> np.ndarray:
        return np.linalg.inv(self.T_world_cam)

    def project(self, points_world: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Project (N,3) world points: returns pixel coordinates (N,2) as (u, v) and depth (N,)."""
        p = np.asarray(points_world, dtype=float).reshape(-1, 3)
        Tcw = self.T_cam_world
        pc = p @ Tcw[:3, :3].T + Tcw[:3, 3]
        z = pc[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            uv = (pc[:, :2] / z[:, None]) @ self.K[:2, :2].T + self.K[:2, 2]
        return uv, z

    def to_json(self) -> dict:
        return {
            "name": self.name,
            "K": to_jsonable(self.K),
            "width": int(self.width),
            "height": int(self.height),
            "T_world_cam": to_jsonable(self.T_world_cam),
        }


@dataclass(frozen=True)
class Detection:
    """One instance mask from a detector: a boolean (H,W) mask, a label and its confidence.

    ``instance_id`` (>= 0) is set by detectors that associate instances across views (in 3D):
    detections of different frames with the same id are the same physical object; -1 when
    unknown (a per-image detector, the simulator's masks).
    """

    mask: np.ndarray
    label: str
    confidence: float = 1.0
    instance_id: int = -1


UNNAMED_PREFIX = "object_"  # label of an instance nothing has named yet: object_0, object_1, ...


@dataclass(frozen=True)
class ObjectInstance:
    """One class-agnostic object instance found in an observation, before it is named.

    ``masks`` holds one (H,W) boolean mask per frame of the observation, in frame order, or
    None where the instance is not visible; ``points`` (N,3) metres in the world frame and
    ``colors`` (N,3) in [0,1] are samples of its fused visible surface.
    """

    id: int
    masks: tuple[np.ndarray | None, ...]
    points: np.ndarray
    colors: np.ndarray


@dataclass(frozen=True)
class RGBDFrame:
    """One RGB-D image: ``rgb`` (H,W,3) uint8, ``depth`` (H,W) float32 metres along the optical
    axis, where 0 or NaN means missing; optional instance detections."""

    rgb: np.ndarray
    depth: np.ndarray
    camera: CameraInfo
    detections: tuple[Detection, ...] = ()

    def valid_depth(self) -> np.ndarray:
        """Boolean (H,W) mask of pixels with a usable depth."""
        d = self.depth
        return np.isfinite(d) & (d > 0)


@dataclass(frozen=True)
class RobotState:
    """Joint positions (radians) by joint name, and optionally the gripper's opening (metres)."""

    joint_names: tuple[str, ...]
    positions: np.ndarray
    gripper: float = 0.0

    def to_json(self) -> dict:
        return {"joint_names": list(self.joint_names), "positions": to_jsonable(self.positions), "gripper": self.gripper}


@dataclass(frozen=True)
class Observation:
    """Everything a pipeline sees of the world at one instant."""

    frames: tuple[RGBDFrame, ...]
    robot: RobotState | None
    workspace: Bounds
    timestamp: float = 0.0
    table_height: float = 0.0  # z of the table top in the world frame, metres, when known
    metadata: Mapping[str, Any] = field(default_factory=dict)


# --------------------------------------------------------------------------- scene


@dataclass(frozen=True)
class SupportSurface:
    """A horizontal surface an object offers to others: a container's floor, a tray's bed.

    ``polygon`` is (M,2) x,y vertices in the world frame (convex, counter-clockwise), ``height``
    the z of the surface, ``wall_height`` how far the rim rises above it (0 for a flat surface),
    ``kind`` is ``"container"`` (objects go inside) or ``"flat"`` (objects go on).
    """

    polygon: np.ndarray
    height: float
    wall_height: float = 0.0
    kind: Literal["container", "flat"] = "flat"

    def to_json(self) -> dict:
        return {"polygon": to_jsonable(self.polygon), "height": self.height, "wall_height": self.wall_height, "kind": self.kind}


@dataclass(frozen=True)
class SceneObject:
    """One object of a reconstructed scene, in the world frame.

    ``points`` (N,3) metres and ``colors`` (N,3) in [0,1] are samples of its visible surface;
    ``indices`` are the indices of its primitives (points or Gaussians) in the representation;
    ``label_scores`` maps vocabulary labels to [0,1] confidences, best first.
    ``supports`` are the surfaces it offers (``fgs_core.geometry.supports``) and ``support_evidence``
    says where they came from: ``"geometry"`` when the representation measured them from
    the object's shape (then no ``supports`` means the shape offers none: a round fruit),
    ``"unknown"`` when nothing was measured (too little of the shape seen, or a scene made
    without estimating them); only then may a consumer guess from the label.
    """

    id: str
    label: str
    points: np.ndarray
    colors: np.ndarray
    indices: np.ndarray
    label_scores: Mapping[str, float] = field(default_factory=dict)
    supports: tuple[SupportSurface, ...] = ()
    support_evidence: Literal["geometry", "unknown"] = "unknown"

    @property
    def bounds(self) -> Bounds:
        return Bounds.from_points(self.points)

    @property
    def centroid(self) -> np.ndarray:
        return np.asarray(self.points, dtype=float).mean(axis=0)

    def to_json(self) -> dict:
        b = self.bounds
        return {
            "id": self.id,
            "label": self.label,
            "label_scores": to_jsonable(dict(self.label_scores)),
            "num_points": int(len(self.points)),
            "centroid": to_jsonable(self.centroid),
            "bounds": b.to_json(),
            "supports": [s.to_json() for s in self.supports],
            "support_evidence": self.support_evidence,
        }


@dataclass(frozen=True)
class Rendering:
    """A rendered view: rgb (H,W,3) uint8, depth (H,W) float32 metres (0 = empty), and an
    instance-id image (H,W) int32 indexing ``object_ids`` (-1 = background)."""

    rgb: np.ndarray
    depth: np.ndarray
    instance: np.ndarray
    object_ids: tuple[str, ...] = ()


@dataclass(frozen=True)
class FeatureMap:
    """Per-pixel features of one frame: ``features`` (H,W,D) float32 (unit norm or zero where
    nothing was seen); ``vocabulary`` the labels and ``text_embeddings`` (V,D) their embeddings
    in the same space, so a pixel's label scores are ``features @ text_embeddings.T``."""

    features: np.ndarray
    vocabulary: tuple[str, ...]
    text_embeddings: np.ndarray


class Scene:
    """A reconstructed scene: its objects, its background and the representation behind them.

    A representation subclasses this to add its own primitives; the methods below are the
    contract every scene offers. Scenes are immutable: ``transform`` returns a new scene.
    """

    representation: str = "abstract"
    #: the cameras the scene was built from, by name or in order (``relation frame="camera:NAME"``);
    #: none unless a representation keeps them
    cameras: "Mapping[str, CameraInfo] | Sequence[CameraInfo]" = ()
    #: what the observation said about itself (``Observation.metadata``), when a representation keeps it
    metadata: Mapping[str, Any] = MappingProxyType({})

    def __init__(
        self,
        objects: Sequence[SceneObject],
        background: SceneObject | None,
        workspace: Bounds,
        table_height: float = 0.0,
    ) -> None:
        self.objects: tuple[SceneObject, ...] = tuple(objects)
        self.background = background
        self.workspace = workspace
        self.table_height = float(table_height)

    # -- lookup
    def object(self, object_id: str) -> SceneObject:
        for o in self.objects:
            if o.id == object_id:
                return o
        raise KeyError(f"no object {object_id!r} in the scene; objects are {[o.id for o in self.objects]}")

    @property
    def labels(self) -> list[str]:
        return [o.label for o in self.objects]

    def query(self, text: str) -> dict[str, float]:
        """Score every object for a text query: object id -> similarity in [0,1].

        The base implementation compares the query with each object's label scores by exact
        and word match; representations with semantic features override it.
        """
        q = text.lower().strip()
        out: dict[str, float] = {}
        for o in self.objects:
            best = 0.0
            for label, conf in {o.label: 1.0, **dict(o.label_scores)}.items():
                lab = label.lower()
                if lab == q:
                    best = max(best, float(conf))
                elif lab in q.split() or q in lab.split():
                    best = max(best, 0.8 * float(conf))
            out[o.id] = best
        return out

    # -- editing and output (overridden by representations)
    def with_supports(self, object_id: str, supports: Sequence[SupportSurface], evidence: Literal["geometry", "unknown"]) -> "Scene":
        """A new scene in which ``object_id`` offers ``supports`` (world frame) measured as
        ``evidence`` says; its primitives, points and every other object are unchanged (the
        places a step left are measured again: ``fgs_core.app.sequence``). A representation
        whose own state depends on the supports overrides it."""
        import copy

        k = [o.id for o in self.objects].index(self.object(object_id).id)  # KeyError naming the objects if absent
        new = copy.copy(self)
        objects = list(self.objects)
        objects[k] = dataclasses.replace(objects[k], supports=tuple(supports), support_evidence=evidence)
        new.objects = tuple(objects)
        return new

    def transform(self, object_id: str, T: np.ndarray) -> "Scene":
        """A new scene with object ``object_id`` moved by the world-frame rigid transform T."""
        raise NotImplementedError(f"{type(self).__name__} does not implement transform()")

    def render(self, camera: CameraInfo) -> Rendering:
        """Render the scene from ``camera``."""
        raise NotImplementedError(f"{type(self).__name__} does not implement render()")

    def export(self, path: str) -> None:
        """Write the scene's primitives to ``path`` (PLY)."""
        raise NotImplementedError(f"{type(self).__name__} does not implement export()")

    def to_json(self) -> dict:
        return {
            "representation": self.representation,
            "objects": [o.to_json() for o in self.objects],
            "table_height": self.table_height,
            "workspace": self.workspace.to_json(),
        }


# --------------------------------------------------------------------------- task


_RELATION_KIND_NAME = re.compile(r"^[a-z][a-z0-9_]*$")


@dataclass(frozen=True)
class Relation:
    """One spatial constraint on the moved object (``subject``) relative to ``reference``.

    ``kind`` names a registered relation kind (``fgs_core.relations.relation_kinds()``: the
    registry plugins fill, checked by ``validate_relation`` where a relation is used);
    ``params`` hold its parameters (margins in metres, distance bands, frames), ``weight`` is
    w_k in E = sum_k w_k E_k.
    """

    kind: str
    subject: str
    reference: str | None = None
    params: Mapping[str, Any] = field(default_factory=dict)
    weight: float = 1.0

    def __post_init__(self) -> None:
        if not isinstance(self.kind, str) or not _RELATION_KIND_NAME.match(self.kind):
            raise ValueError(f"relation kind {self.kind!r} is not a kind name (a lower-case identifier such as 'left_of')")

    def to_json(self) -> dict:
        return {
            "kind": self.kind,
            "subject": self.subject,
            "reference": self.reference,
            "params": to_jsonable(dict(self.params)),
            "weight": self.weight,
        }


@dataclass(frozen=True)
class TaskSpec:
    """A grounded instruction: which object moves, relative to which, under which relations.

    ``object_id`` and ``reference_ids`` are ids of the scene's objects; ``match_scores`` gives,
    for each noun phrase, the scores of the scene's objects that decided the match.
    """

    instruction: str
    object_id: str
    reference_ids: tuple[str, ...]
    relations: tuple[Relation, ...]
    match_scores: Mapping[str, Mapping[str, float]] = field(default_factory=dict)
    notes: tuple[str, ...] = ()

    @property
    def reference_id(self) -> str | None:
        return self.reference_ids[0] if self.reference_ids else None

    def to_json(self) -> dict:
        return {
            "instruction": self.instruction,
            "object": self.object_id,
            "references": list(self.reference_ids),
            "relations": [r.to_json() for r in self.relations],
            "match_scores": to_jsonable(self.match_scores),
            "notes": list(self.notes),
        }


# --------------------------------------------------------------------------- forecasting


@dataclass(frozen=True)
class Candidate:
    """A forecast final state: the object ``object_id`` moved by T (4x4, world frame), applied
    to its current primitives: x' = R x + t, covariances R S R^T. ``provenance`` says how it
    was made (sampler, round, raw parameters). T is where the object comes to rest (the region
    samplers put it on its support); ``provenance["release_m"]`` (m, optional) is how far above
    that pose it should be let go (``release_transform``)."""

    object_id: str
    T: np.ndarray
    provenance: Mapping[str, Any] = field(default_factory=dict)

    def release_transform(self) -> np.ndarray:
        """T raised by ``provenance["release_m"]`` (0 when absent): the pose to let the object
        go at, just above its forecast resting pose."""
        T = np.array(self.T, dtype=float)
        T[2, 3] += float(dict(self.provenance or {}).get("release_m", 0.0) or 0.0)
        return T

    def to_json(self) -> dict:
        return {"object": self.object_id, "transform": to_jsonable(self.T), "provenance": to_jsonable(dict(self.provenance))}


@dataclass(frozen=True)
class Score:
    """The score of one candidate: ``total`` (lower is better), ``terms`` each named term
    (E terms as ``E_<kind>``, feasibility as ``Phi_<name>``), ``feasible`` whether it survives the
    filters and ``reason`` why not."""

    total: float
    terms: Mapping[str, float] = field(default_factory=dict)
    feasible: bool = True
    reason: str = ""

    def to_json(self) -> dict:
        return {"total": to_jsonable(self.total), "terms": to_jsonable(dict(self.terms)), "feasible": self.feasible, "reason": self.reason}


# --------------------------------------------------------------------------- planning

PLAN_STATUSES: tuple[str, ...] = (
    "ok",
    "no_grasp",
    "no_ik",
    "collision",
    "start_in_collision",
    "goal_in_collision",
    "timeout",
    "unreachable",
    "invalid_input",
    "not_planned",
)


@dataclass(frozen=True)
class JointTrajectory:
    """A timed joint-space path: ``times`` (T,) seconds from the segment's start, increasing;
    ``positions`` (T,n) radians; ``velocities`` (T,n) rad/s or None."""

    joint_names: tuple[str, ...]
    times: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray | None = None

    @property
    def duration(self) -> float:
        return float(self.times[-1]) if len(self.times) else 0.0

    def to_json(self) -> dict:
        return {
            "joint_names": list(self.joint_names),
            "times": to_jsonable(self.times),
            "positions": to_jsonable(self.positions),
            "velocities": None if self.velocities is None else to_jsonable(self.velocities),
        }


@dataclass(frozen=True)
class PlanSegment:
    """One piece of a plan: a trajectory executed with the gripper held at ``gripper``
    (``"open"`` or ``"closed"``, commanded at the segment's start).

    ``until_contact``: a guarded probe. Its trajectory goes out along a path and comes back
    along the same path to its first waypoint (so the next segment starts there either way).
    An executor that can sense the grasp (the suction seals, the jaws touch) skips the segment
    when the grasp is already made when it starts, and otherwise follows it until the grasp is
    made, then retraces from there (``fgs_core.app.trajectory.retrace_index``). An executor that
    cannot sense the grasp must skip the segment, never play it blind.
    """

    name: str
    trajectory: JointTrajectory
    gripper: Literal["open", "closed"] = "open"
    until_contact: bool = False

    def to_json(self) -> dict:
        return {"name": self.name, "gripper": self.gripper, "until_contact": self.until_contact, "trajectory": self.trajectory.to_json()}


@dataclass(frozen=True)
class Plan:
    """The result of planning one candidate. ``status`` is one of ``PLAN_STATUSES``, never None;
    an expected failure is a status with ``diagnostics``, not an exception.

    ``grasp_pose`` and ``place_pose`` are 4x4 world poses of the tool centre point.
    """

    status: str
    segments: tuple[PlanSegment, ...] = ()
    grasp_pose: np.ndarray | None = None
    place_pose: np.ndarray | None = None
    candidate_index: int | None = None
    diagnostics: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.status not in PLAN_STATUSES:
            raise ValueError(f"unknown plan status {self.status!r}; valid: {', '.join(PLAN_STATUSES)}")

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    def to_json(self) -> dict:
        return {
            "status": self.status,
            "candidate_index": self.candidate_index,
            "grasp_pose": to_jsonable(self.grasp_pose),
            "place_pose": to_jsonable(self.place_pose),
            "duration_s": sum(s.trajectory.duration for s in self.segments),
            "segments": [s.to_json() for s in self.segments],
            "diagnostics": to_jsonable(dict(self.diagnostics)),
        }


@dataclass(frozen=True)
class Forecast:
    """Ranked candidates: ``candidates[i]`` scored by ``scores[i]``, ``ranking`` the candidate
    indices best first (feasible ones first), ``selected`` the chosen candidate index and
    ``selector`` how it was chosen."""

    candidates: tuple[Candidate, ...]
    scores: tuple[Score, ...]
    ranking: tuple[int, ...]
    selected: int | None = None
    selector: str = ""

    @classmethod
    def rank(cls, candidates: Sequence[Candidate], scores: Sequence[Score]) -> "Forecast":
        """Order candidates: feasible before infeasible, then by total score ascending."""
        if len(candidates) != len(scores):
            raise ValueError(f"{len(candidates)} candidates but {len(scores)} scores")
        order = sorted(range(len(scores)), key=lambda i: (not scores[i].feasible, scores[i].total, i))
        return cls(tuple(candidates), tuple(scores), tuple(order))

    @property
    def feasible_ranking(self) -> tuple[int, ...]:
        return tuple(i for i in self.ranking if self.scores[i].feasible)

    def checked_index(self, index: Any, source: str = "selector callback") -> int | None:
        """``index`` as a candidate index, or None; anything else (a bool, a float, out of
        range) raises ``ConfigError`` naming ``source``: what a person's answer must be."""
        if index is None:
            return None
        if isinstance(index, bool) or not isinstance(index, (int, np.integer)) or not 0 <= int(index) < len(self.candidates):
            raise ConfigError(f"{source} returned {index!r}; expected a candidate index in [0, {len(self.candidates)}) or None")
        return int(index)

    def with_selection(self, index: int | None, selector: str) -> "Forecast":
        return dataclasses.replace(self, selected=index, selector=selector)

    def to_json(self) -> dict:
        rank_of = {c: r for r, c in enumerate(self.ranking)}
        return {
            "selected": self.selected,
            "selector": self.selector,
            "ranking": list(self.ranking),
            "candidates": [
                {
                    "index": i,
                    "rank": rank_of[i],
                    "transform": to_jsonable(c.T),
                    "score": to_jsonable(s.total),
                    "terms": to_jsonable(dict(s.terms)),
                    "feasible": s.feasible,
                    "reason": s.reason,
                    "provenance": to_jsonable(dict(c.provenance)),
                }
                for i, (c, s) in enumerate(zip(self.candidates, self.scores))
            ],
        }


# --------------------------------------------------------------------------- outcome

FAILURE_REASONS: tuple[str, ...] = (
    "detection",
    "grounding",
    "no_feasible_candidate",
    "planning",
    "grasp_failed",
    "grasp_slipped",
    "collision_during_motion",
    "unstable_placement",
    "outside_target",
    "error",
)


@dataclass(frozen=True)
class Outcome:
    """What the env measured after execution (ground truth in simulation).

    ``final_position`` is the object's resting position (world, metres); distances are in cm.
    """

    success: bool
    failure_reason: str | None = None
    final_position: np.ndarray | None = None
    target_error_cm: float | None = None
    forecast_error_cm: float | None = None
    details: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.failure_reason is not None and self.failure_reason not in FAILURE_REASONS:
            raise ValueError(f"unknown failure reason {self.failure_reason!r}; valid: {', '.join(FAILURE_REASONS)}")


@dataclass
class EpisodeResult:
    """Everything about one trial; ``to_json`` gives the ``episode.json`` record."""

    task: str
    seed: int
    instruction: str
    variant: str = ""
    task_spec: TaskSpec | None = None
    forecast: Forecast | None = None
    plan: Plan | None = None
    plan_attempts: list[dict] = field(default_factory=list)
    outcome: Outcome | None = None
    failure_reason: str | None = None
    timings_s: dict[str, float] = field(default_factory=dict)
    plugins: list[dict] = field(default_factory=list)
    files: dict[str, str] = field(default_factory=dict)
    scene: dict | None = None
    camera_corrections: list[dict] | None = None  # level_cameras (fgs_core.geometry.extrinsics), then refine_cameras (method "robot", then "align"; fgs_core.geometry.alignment): one record per camera each
    detection: dict | None = None  # the detector stage: which frames it ran on, what it found (fgs_core.app.detection)
    sampling: dict | None = None  # the sampling stage: the rounds drawn (max_candidates) and, with no feasible candidate, why (fgs_core.geometry.occupancy)
    error: str | None = None
    traceback: str | None = None
    sequence: dict | None = None  # several goals (fgs_core.app.sequence): the plan, the order, each step; absent from the record otherwise

    @property
    def success(self) -> bool:
        return bool(self.outcome is not None and self.outcome.success)

    def to_json(self) -> dict:
        fc = self.forecast.to_json() if self.forecast is not None else {"candidates": [], "selected": None, "selector": ""}
        out = self.outcome
        return {
            "task": self.task,
            "seed": int(self.seed),
            "variant": self.variant,
            "instruction": self.instruction,
            "task_spec": self.task_spec.to_json() if self.task_spec is not None else None,
            "candidates": fc["candidates"],
            "ranking": fc.get("ranking", []),
            "selected": fc["selected"],
            "selector": fc["selector"],
            "plan": self.plan.to_json() if self.plan is not None else {"status": "not_planned"},
            "plan_attempts": to_jsonable(self.plan_attempts),
            "success": self.success,
            "forecast_error_cm": None if out is None else to_jsonable(out.forecast_error_cm),
            "target_error_cm": None if out is None else to_jsonable(out.target_error_cm),
            "final_position": None if out is None else to_jsonable(out.final_position),
            "outcome_details": {} if out is None else to_jsonable(dict(out.details)),
            "failure_reason": self.failure_reason,
            "timings_s": to_jsonable(self.timings_s),
            "plugins": to_jsonable(self.plugins),
            "files": dict(self.files),
            "scene": self.scene,
            "camera_corrections": to_jsonable(self.camera_corrections),
            "detection": to_jsonable(self.detection),
            "sampling": to_jsonable(self.sampling),
            "error": self.error,
            "traceback": self.traceback,
            **({"sequence": to_jsonable(self.sequence)} if self.sequence is not None else {}),
        }
