"""The contracts of the eight component kinds.

Each kind is a ``typing.Protocol`` with one main method. A plugin implements the protocol (no
base class is required) and is checked by the conformance suite of its kind in
``fgs_core.testing``. Frames and units follow ``fgs_core.types``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Protocol, Sequence, runtime_checkable

if TYPE_CHECKING:  # pragma: no cover
    import numpy as np

    from fgs_core.types import (
        Candidate,
        FeatureMap,
        Forecast,
        Observation,
        Outcome,
        Plan,
        RGBDFrame,
        RobotState,
        Scene,
        Score,
        TaskSpec,
    )

KINDS: tuple[str, ...] = (
    "env",
    "features",
    "representation",
    "grounder",
    "sampler",
    "scorer",
    "selector",
    "planner",
)


class FgsError(Exception):
    """Base class of the errors forecast-gs reports to the user (shown without a traceback)."""


class GroundingError(FgsError):
    """An instruction could not be grounded in the scene.

    ``candidates`` lists the scene objects that were considered (for ambiguous references),
    ``unparsed`` the parts of the instruction that were not understood, ``reply`` the raw
    model reply for LLM grounders.
    """

    def __init__(self, message: str, *, candidates: Sequence[str] = (), unparsed: str = "", reply: str | None = None):
        super().__init__(message)
        self.candidates = list(candidates)
        self.unparsed = unparsed
        self.reply = reply


class ConfigError(FgsError):
    """A configuration or input file is invalid; the message names the file and the field."""


class ObservationError(FgsError):
    """An observation is malformed (mismatched sizes, wrong depth unit, non-rigid extrinsics)."""


class NotBuiltError(FgsError):
    """A requested part of forecast-gs is not implemented yet."""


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


PROTOCOLS: dict[str, type] = {
    "env": Env,
    "features": FeatureExtractor,
    "representation": Representation,
    "grounder": Grounder,
    "sampler": Sampler,
    "scorer": Scorer,
    "selector": Selector,
    "planner": Planner,
}
