"""The contracts of the component kinds (``KINDS``) and the capabilities a stage may declare.

Each kind is a ``typing.Protocol`` with one main method. A plugin implements the protocol (no
base class is required) and is checked by the conformance suite of its kind in
``fgs_core.testing``. Frames and units follow ``fgs_core.types``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Protocol, Sequence, runtime_checkable

if TYPE_CHECKING:  # pragma: no cover
    import numpy as np

    from fgs_core.types import Candidate, FeatureMap, Forecast, ObjectInstance, Observation, Outcome, Plan, RGBDFrame, RobotState, Scene, Score, TaskSpec

KINDS: tuple[str, ...] = (
    "env",
    "detector",
    "labeller",
    "features",
    "representation",
    "grounder",
    "sampler",
    "scorer",
    "selector",
    "planner",
)


@runtime_checkable
class Env(Protocol):
    """A world the pipeline observes and acts in (simulation or a real rig).

    ``reset(seed)`` puts the world in the initial state of trial ``seed`` (same seed, same
    state) and returns what the sensors see; ``instruction(seed)`` gives the trial's language
    instruction; ``execute(plan)`` runs a plan and returns the new observation (it must refuse
    a plan whose status is not ``ok``, and play a guarded segment, ``PlanSegment.until_contact``,
    only if it can sense the grasp, skipping it otherwise); ``evaluate(candidate)`` measures the outcome, with
    ``candidate`` the executed forecast so the forecast error can be measured.

    An env that can only observe (a recording) sets ``can_execute = False``: the pipeline then
    plans but skips execution. An env without ground truth (a real arm) returns an Outcome
    whose ``details["measured"]`` is False, and the episode is not counted as a failure.
    """

    def reset(self, seed: int) -> "Observation": ...

    def instruction(self, seed: int) -> str: ...

    def execute(self, plan: "Plan") -> "Observation": ...

    def evaluate(self, candidate: "Candidate | None" = None) -> "Outcome": ...


@runtime_checkable
class Detector(Protocol):
    """Finds object instances in frames that came without detections (a real camera's).

    ``detect(obs, vocabulary)`` returns a new ``Observation`` whose frames carry
    ``detections``: instance masks (H,W) bool, labels and confidences in [0, 1]. Everything
    else of the observation (images, cameras, order) is unchanged and ``obs`` is not modified.
    ``vocabulary`` is what the run may ask for (the instruction's nouns, the task's names and
    synonyms, a user's label list); a detector names instances from it where it can, and
    labels an instance nothing names ``object_<k>`` (``fgs_core.types.UNNAMED_PREFIX``). A
    detector that associates instances across views in 3D gives each the same
    ``Detection.instance_id`` in every frame. Raises ``DetectionError`` with a one-line reason
    (weights missing, nothing found for the vocabulary: say what was found instead).
    Optionally, the returned observation's ``metadata["detection_geometry"]`` says which table
    plane it chose and what it dropped as outside the table, for ``detections.png`` (the
    fields: ``fgs_core.app.detection``).
    """

    def detect(self, obs: "Observation", vocabulary: Sequence[str]) -> "Observation": ...


@runtime_checkable
class Labeller(Protocol):
    """Names class-agnostic instances (those of ``detector=geometric``).

    ``label(obs, instances, vocabulary)`` returns one mapping per instance, in order, from
    labels of ``vocabulary`` to scores in [0, 1], best first; an empty mapping leaves the
    instance unnamed. Must not modify its inputs.
    """

    def label(self, obs: "Observation", instances: "Sequence[ObjectInstance]", vocabulary: Sequence[str]) -> "list[dict[str, float]]": ...


@runtime_checkable
class FeatureExtractor(Protocol):
    """Per-pixel semantic features of one frame, with a label vocabulary embedded in the same
    space (``FeatureMap``). Must not modify the frame."""

    def extract(self, frame: "RGBDFrame") -> "FeatureMap": ...


@runtime_checkable
class Representation(Protocol):
    """Builds a ``Scene`` from an observation (and the features of its frames, in frame order,
    when a feature extractor is configured). The scene offers ``query``, ``transform``,
    ``render`` and ``export``."""

    def build(self, obs: "Observation", features: "Sequence[FeatureMap] | None" = None) -> "Scene": ...


@runtime_checkable
class Grounder(Protocol):
    """Turns an instruction into a ``TaskSpec`` over the scene's object ids; raises
    ``GroundingError`` when an object is missing, ambiguous or the instruction is not
    understood. Never executes model output."""

    def ground(self, instruction: str, scene: "Scene") -> "TaskSpec": ...


@runtime_checkable
class Sampler(Protocol):
    """Proposes ``n`` candidate transforms of ``task.object_id`` (world-frame rigid transforms
    about the vertical axis plus translation). Uses only ``rng`` for randomness, so the same
    seed gives the same candidates."""

    def sample(self, scene: "Scene", task: "TaskSpec", n: int, rng: "np.random.Generator") -> "list[Candidate]": ...


@runtime_checkable
class Scorer(Protocol):
    """Scores candidates in a batch: returns one ``Score`` per candidate, in the same order.
    Lower ``total`` is better; term names are stable across calls."""

    def score(self, scene: "Scene", task: "TaskSpec", candidates: "Sequence[Candidate]") -> "list[Score]": ...


@runtime_checkable
class Selector(Protocol):
    """Chooses the index of one candidate of a ranked forecast (an index into
    ``forecast.candidates``), or None when none is acceptable. ``context`` carries the scene,
    the task and the env for selectors that need them."""

    def select(self, forecast: "Forecast", context: "dict[str, Any]") -> "int | None": ...


@runtime_checkable
class Planner(Protocol):
    """Plans a grasp of ``task.object_id`` and its motion to the pose ``candidate`` forecasts,
    starting from ``robot_state``. Expected failures are a ``Plan`` status, never an
    exception."""

    def plan(self, scene: "Scene", task: "TaskSpec", candidate: "Candidate", robot_state: "RobotState") -> "Plan": ...


@runtime_checkable
class RobotSurface(Protocol):
    """Capability of a planner that knows the arm's geometry: world points (N,3, metres) on
    the arm's surface at the joint state ``robot`` and their unit outward normals (N,3),
    about one point per ``spacing_m`` squared, from the URDF's ``geometry`` elements
    ("visual": what a camera sees of a real arm; "collision"). Used to refine the cameras
    against the arm they see (``refine_cameras.robot``). Raises ``ConfigError`` when
    ``robot`` lacks joints of the model."""

    def robot_surface(self, robot: "RobotState", spacing_m: float = 0.01, geometry: str = "visual") -> "tuple[Any, Any]": ...


@runtime_checkable
class RobotAppearance(Protocol):
    """Capability of an env that draws its arm with other geometry than the URDF's visual
    meshes (the simulator draws the collision meshes, for speed): ``robot_geometry`` is
    "visual" or "collision", which the cameras see."""

    robot_geometry: str


@runtime_checkable
class NounSource(Protocol):
    """Capability of a grounder: the object names an instruction uses ("put the red apple in
    the bowl" -> ["apple", "bowl"]), read before the scene exists, for a detector's
    vocabulary."""

    def nouns(self, instruction: str) -> list[str]: ...


@runtime_checkable
class DescribesRoom(Protocol):
    """Capability of a sampler that can say how much room its target region leaves:
    ``describe_room(scene, task)`` returns ``fgs_core.geometry.occupancy.room_report``'s dict (the
    region's area, the free, outside-the-workspace and taken parts, by which objects). The
    pipeline asks only when no candidate is feasible, for the failure's message."""

    def describe_room(self, scene: "Scene", task: "TaskSpec") -> dict: ...


@runtime_checkable
class EnvBound(Protocol):
    """Capability of a component that reads the env it runs with (``labeller=sim`` reads the
    simulator's true masks): ``bind_env(env)`` is called once when the components are built,
    and raises ``ConfigError`` when the env cannot give what it needs."""

    def bind_env(self, env: Any) -> None: ...


@runtime_checkable
class ChecksEnv(Protocol):
    """Capability of a component that works only with some envs (the oracle selector needs
    the simulator's what-ifs): ``check_env(env)`` is called once when the components are
    built, before any episode, and raises ``ConfigError`` saying what the env lacks."""

    def check_env(self, env: Any) -> None: ...


@runtime_checkable
class ShowsOutcome(Protocol):
    """Capability of an env that can show the table as a person would see it:
    ``eval_image()`` is an (H,W,3) uint8 RGB image (``before.png``, ``after.png``)."""

    def eval_image(self) -> Any: ...


@runtime_checkable
class EvalCamera(Protocol):
    """Capability of an env with a camera of its own for pictures (``eval_camera``, a
    ``CameraInfo``): ``forecast.png`` is drawn from it, else from the first view."""

    eval_camera: Any


@runtime_checkable
class MayNotExecute(Protocol):
    """Capability flag of an env that may only observe (a recording): with ``can_execute``
    False the pipeline plans and stops before execution."""

    can_execute: bool


@runtime_checkable
class AsksAPerson(Protocol):
    """Capability flag of a selector whose choice is a person's (``selector=human``,
    ``human_viewer``): with ``asks_a_person`` True the sequence stage's look-ahead
    (``sequence.lookahead``) does not overrule the choice of a step."""

    asks_a_person: bool


@runtime_checkable
class Closeable(Protocol):
    """A component holding resources (a simulator, a connection, a server): ``close()`` is
    called once when the run ends, and must not raise."""

    def close(self) -> None: ...


@runtime_checkable
class NeedsScorer(Protocol):
    """Capability of a component that scores candidates itself (``sampler=cem`` ranks its
    rounds): ``bind_scorer(scorer)`` is called once when the components are built, with the
    configured scorer."""

    def bind_scorer(self, scorer: Any) -> None: ...


@runtime_checkable
class NeedsDetections(Protocol):
    """Capability flag of a feature extractor that paints instance masks (``sim_detector``):
    frames without detections need a detector first."""

    needs_detections: bool


@runtime_checkable
class TextEncoder(Protocol):
    """Embeds strings (labels, noun phrases) in one vector space; not a component kind, but a
    service plugins contribute through the ``fgs_text_encoders`` hook and everyone reaches
    through ``fgs_core.text``.

    ``name`` is the encoder's registered name, ``dim`` its embedding dimension D.
    ``embed(texts)`` returns a float32 array of shape (N, D), one unit row per text in input
    order (cosine similarity is a dot product), and (0, D) for no texts. It is deterministic:
    the same text gives the same row, whatever else is in the call. Must not modify ``texts``.
    """

    name: str
    dim: int

    def embed(self, texts: Sequence[str]) -> "np.ndarray": ...


PROTOCOLS: dict[str, type] = {
    "env": Env,
    "detector": Detector,
    "labeller": Labeller,
    "features": FeatureExtractor,
    "representation": Representation,
    "grounder": Grounder,
    "sampler": Sampler,
    "scorer": Scorer,
    "selector": Selector,
    "planner": Planner,
}
