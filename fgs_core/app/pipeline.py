"""The episode runner, ``Episode``: the one place that runs the stages in order.

observe -> detection (frames without masks only) -> representation (features + build) ->
grounding -> sampling -> scoring -> selection -> planning (walking down the ranking) ->
execution (execute + evaluate). Each stage is timed
and followed by the ``fgs_after_stage`` hook. Expected failures end the episode with a
``failure_reason``; an exception inside a plugin is recorded with its traceback.
``fgs run`` and ``fgs bench`` run whole episodes; ``fgs ground``, the planners' benchmark and
the bench scripts run the same stages up to the one they need (``run(until=...)``).
"""

from __future__ import annotations

import contextlib
import dataclasses
import errno
import os
import sys
import time
import traceback
from dataclasses import dataclass
from typing import Any, Iterator

import numpy as np

from fgs_core.app import recorder
from fgs_core.app.atomic import OutputError, output_error
from fgs_core.app.detection import detection_record, run_detection, unnamed_labels
from fgs_core.app.failures import describe_failure, reason_counts
from fgs_core.app.names_file import apply_edits, apply_names, read_names_file
from fgs_core.errors import ConfigError, DetectionError, FgsError, GroundingError
from fgs_core.geometry.alignment import align_cameras, align_to_robot
from fgs_core.geometry.extrinsics import level_cameras_on_table
from fgs_core.geometry.table_extent import table_extent
from fgs_core.interfaces import (
    ChecksEnv,
    Closeable,
    DescribesRoom,
    EnvBound,
    MayNotExecute,
    NeedsDetections,
    NeedsScorer,
    NounSource,
    RobotAppearance,
    RobotSurface,
)
from fgs_core.registry import PluginSystem, get_plugin_system
from fgs_core.relations import check_configured_params, primary_relation, with_configured_params
from fgs_core.safe_text import clean_text
from fgs_core.types import EpisodeResult, Forecast, Observation, Plan

STAGES = ("observe", "detection", "representation", "grounding", "sampling", "scoring", "selection", "planning", "execution")


@dataclass
class Components:
    """The instantiated components of one pipeline configuration."""

    env: Any
    detector: Any
    labeller: Any
    features: Any
    representation: Any
    grounder: Any
    sampler: Any
    scorer: Any
    selector: Any
    planner: Any

    def close(self) -> None:
        for c in vars(self).values():
            if isinstance(c, Closeable):
                with contextlib.suppress(Exception):
                    c.close()


def _plain(node: Any) -> Any:
    from omegaconf import DictConfig, ListConfig, OmegaConf

    if isinstance(node, (DictConfig, ListConfig)):
        return OmegaConf.to_container(node, resolve=True)
    return node


def instantiate_component(cfg: Any, kind: str, **extra: Any) -> Any:
    """Instantiate the ``kind`` component of ``cfg``; None when the group is set to null."""
    from hydra.errors import InstantiationException
    from hydra.utils import instantiate

    node = cfg.get(kind)
    if node is None:
        return None
    target = node.get("_target_") if hasattr(node, "get") else None
    try:
        return instantiate(node, _convert_="all", **extra)
    except InstantiationException as exc:
        cause = exc.__cause__
        if isinstance(cause, FgsError):
            raise cause from None
        if isinstance(cause, ImportError):
            raise ConfigError(f"{kind}={target}: {cause}") from cause
        raise ConfigError(f"could not build the {kind} component ({target}): {cause or exc}") from exc


# The components each stage uses (the grounder also names the nouns the detection stage may
# detect; the planner also places the arm's surface for ``refine_cameras.robot``).
STAGE_COMPONENTS = {
    "observe": ("env",),
    "detection": ("labeller", "detector", "grounder", "features"),
    "representation": ("features", "representation"),
    "grounding": ("grounder",),
    "sampling": ("sampler",),
    "scoring": ("scorer",),
    "selection": ("selector",),
    "planning": ("planner",),
    "execution": (),
}


def components_until(cfg: Any, until: str) -> set[str]:
    """The component kinds the stages up to ``until`` use under ``cfg``."""
    kinds = {k for stage in STAGES[: STAGES.index(until) + 1] for k in STAGE_COMPONENTS[stage]}
    refine = cfg.get("refine_cameras")
    if refine is True or (hasattr(refine, "get") and refine.get("enabled", False) and refine.get("robot", True)):
        kinds.add("planner")
    return kinds


def build_components(cfg: Any, kinds: "set[str] | None" = None) -> Components:
    """Instantiate the components of the config (heavy imports happen when they first run):
    every kind, or only ``kinds`` (the others are None)."""
    check_configured_params(_plain(cfg.get("relations")))  # before anything is built
    task = _plain(cfg.get("task"))
    robot = _plain(cfg.get("robot"))
    wanted = set(Components.__dataclass_fields__) if kinds is None else set(kinds)

    def build(kind: str, **extra: Any) -> Any:
        return instantiate_component(cfg, kind, **extra) if kind in wanted else None

    labeller = build("labeller")
    components = Components(
        env=build("env", task=task, robot=robot),
        labeller=labeller,
        # every detector is built with the configured labeller (or None) to name what it finds
        detector=build("detector", labeller=labeller) if cfg.get("detector") is not None else None,
        features=build("features"),
        representation=build("representation"),
        grounder=build("grounder"),
        sampler=build("sampler"),
        scorer=build("scorer"),
        selector=build("selector"),
        planner=build("planner", robot=robot),
    )
    # A component that only works with some envs (the oracle needs the simulator) says so now,
    # before the first episode, through an optional `check_env(env)` that raises ConfigError.
    for component in vars(components).values():
        if component is components.env or component is None:
            continue
        try:
            if isinstance(component, ChecksEnv):
                component.check_env(components.env)
            if isinstance(component, EnvBound):
                component.bind_env(components.env)
            if isinstance(component, NeedsScorer) and components.scorer is not None:
                component.bind_scorer(components.scorer)
        except Exception:
            components.close()
            raise
    return components


class _StageTimer:
    """Times each stage and calls the stage hooks around it; with no plugin system, the
    built-in recorder (``fgs_core.app.recorder``) directly, when there is a run directory."""

    def __init__(self, system: PluginSystem | None, context: dict) -> None:
        self.system = system
        self.context = context
        self.timings: dict[str, float] = {s: 0.0 for s in STAGES}

    @contextlib.contextmanager
    def stage(self, name: str) -> Iterator[dict]:
        box: dict[str, Any] = {}
        if self.system is not None:
            self.system.hook.fgs_before_stage(stage=name, context=self.context)
        t0 = time.perf_counter()
        try:
            yield box
        finally:
            dt = time.perf_counter() - t0
            self.timings[name] = self.timings.get(name, 0.0) + dt
        if self.system is not None:
            self.system.hook.fgs_after_stage(stage=name, result=box.get("result"), context=self.context, elapsed_s=dt)
        elif self.context.get("run_dir"):  # no plugin system: the built-in recorder still writes the episode's files
            recorder.fgs_after_stage(stage=name, result=box.get("result"), context=self.context, elapsed_s=dt)


def _component_name(cfg: Any, kind: str) -> str:
    """The option chosen for ``kind`` in this Hydra run; outside one (a composed config run as
    ``Episode(cfg)``), the registered name whose class the node targets, else the class name."""
    try:
        from hydra.core.hydra_config import HydraConfig

        return str(HydraConfig.get().runtime.choices.get(kind, ""))
    except Exception:
        node = cfg.get(kind)
        if node is None:
            return ""
        target = str(node.get("_target_", ""))
        registry = get_plugin_system().registry
        named = [n for n in registry.names(kind) if registry.get(kind, n).target == target]
        return named[0] if len(named) == 1 else target.rsplit(".", 1)[-1]


class Episode:
    """One trial of one configuration: the stages in order, written here and nowhere else.

    ``Episode(cfg).run()`` builds the components of ``cfg`` (and closes them afterwards), runs
    every stage for ``seed`` (default ``cfg.seed``) and returns the ``EpisodeResult``; with a
    ``run_dir`` it writes ``episode.json`` and the stage files there. Given ``components``, it
    uses them and leaves them open (a benchmark builds them once for many seeds).
    ``run(until=STAGE)`` stops after that stage: ``fgs ground`` runs to ``"grounding"``, the
    planners' benchmark to ``"scoring"``; only the components those stages use are built, and
    a partial run writes no ``episode.json`` and calls no episode hooks (``fgs_run_episode``,
    ``fgs_episode_finished``). ``instruction`` replaces the configured one.

    What the stages made stays on the episode: ``observation``, ``scene``, ``task``,
    ``candidates``, ``scores``, ``forecast``, ``plan``, ``outcome``; ``grounding_error`` is the
    ``GroundingError`` of a failed grounding. Never raises for a failure inside a plugin: the
    record carries ``failure_reason`` and the traceback."""

    def __init__(self, cfg: Any, components: Components | None = None, *, seed: int | None = None, run_dir: str | None = None,
                 system: PluginSystem | None = None, plugins: list[dict] | None = None, instruction: str | None = None) -> None:
        self.cfg = cfg
        self.components = components
        self.seed = int(cfg.get("seed", 0) if seed is None else seed)
        self.run_dir = run_dir
        self.system = system
        self.plugins = list(plugins or [])
        self.instruction = instruction
        self.observation: Observation | None = None
        self.scene: Any = None
        self.task: Any = None
        self.candidates: list = []
        self.scores: list = []
        self.forecast: Forecast | None = None
        self.plan: Plan | None = None
        self.outcome: Any = None
        self.grounding_error: GroundingError | None = None
        self.task_plan: Any = None  # a plan of several goals (fgs_core.taskplan.TaskPlan), run by fgs_core.app.sequence
        self._until = STAGES[-1]
        self.executed: int | None = None  # the candidate that was planned (and executed)
        self.rng: np.random.Generator | None = None  # the sampling rounds' generator, default_rng(seed)
        self.context: dict[str, Any] = {}  # what the stage hooks see
        self.result = EpisodeResult(task="", seed=self.seed, instruction="")

    def run(self, until: str = STAGES[-1]) -> EpisodeResult:
        if until not in STAGES:
            raise ValueError(f"until={until!r}: not a stage; stages: {', '.join(STAGES)}")
        cfg, whole = self.cfg, until == STAGES[-1]
        owned = self.components is None
        if owned:
            self.components = build_components(cfg, None if whole else components_until(cfg, until))
        try:
            if self.run_dir:
                os.makedirs(self.run_dir, exist_ok=True)
            task_name = str(cfg.get("task", {}).get("name", "")) if cfg.get("task") is not None else ""
            self.result = result = EpisodeResult(task=task_name, seed=self.seed, instruction="", variant=str(cfg.get("variant", "")),
                                                 plugins=self.plugins)
            if self.system is not None:
                recorder.install(self.system)

            def _run() -> EpisodeResult:
                self._stages(until)
                return result

            t0 = time.perf_counter()
            if self.system is not None and whole:
                self.system.hook.fgs_run_episode(config=cfg, seed=self.seed, run=_run)
            else:
                _run()
            result.timings_s["total"] = time.perf_counter() - t0
            if whole and self.run_dir:
                write_episode(result, self.run_dir)
                if self.system is not None:
                    self.system.hook.fgs_episode_finished(result=result, run_dir=self.run_dir)
            return result
        finally:
            if owned:
                self.components.close()

    def _stages(self, until: str) -> None:
        """The stages in ``STAGES`` order up to ``until``, each its method below; a stage that
        ends the episode (a failure, or a recording that cannot execute) returns False."""
        cfg, c, result = self.cfg, self.components, self.result
        self._until = until
        self.context = {"config": cfg, "seed": self.seed, "run_dir": self.run_dir, "env": c.env, "files": result.files}
        self.timer = _StageTimer(self.system, self.context)
        result.timings_s = self.timer.timings
        try:
            for stage in STAGES[: STAGES.index(until) + 1]:
                if not getattr(self, f"_{stage}")():
                    return
        except OutputError:  # a full disk is no result of the trial: the run stops, a resume runs it again
            raise
        except FgsError as exc:  # bad input or config met inside a stage: its message says what to do
            result.failure_reason = "error"
            result.error = str(exc)
        except Exception as exc:  # a plugin raised: record it, never lose the trial
            if isinstance(exc, OSError) and exc.errno in (errno.ENOSPC, errno.EDQUOT, errno.EFBIG):  # a plugin's write hit a full disk
                raise output_error(exc.filename or self.run_dir, exc) from None
            result.failure_reason = "error"
            result.error = f"{type(exc).__name__}: {exc}"
            result.traceback = traceback.format_exc()

    def _observe(self) -> bool:
        c, result = self.components, self.result
        with self.timer.stage("observe") as st:
            obs = c.env.reset(int(self.seed))
            result.task = observed_task(obs, result.task)
            obs, result.camera_corrections = _correct_cameras(self.cfg, c, obs)
            st["result"] = obs
        self.observation = obs
        instruction = self.instruction if self.instruction is not None else self.cfg.get("instruction") or c.env.instruction(int(self.seed))
        result.instruction = str(instruction)
        try:  # the one normaliser of instructions (fgs_core.safe_text), before detection reads its nouns
            result.instruction = clean_text(instruction, "instruction", GroundingError)
        except GroundingError as exc:
            result.failure_reason, result.error = "grounding", str(exc)
            return False
        return True

    def _detection(self) -> bool:
        result = self.result
        with self.timer.stage("detection") as st:
            try:
                obs, result.detection = _detect(self.cfg, self.components, self.observation, result.instruction)
                self.context["detection"] = result.detection
            except (DetectionError, ConfigError) as exc:  # no detector for maskless frames, weights missing
                result.failure_reason = "detection"
                result.error = str(exc)
                return False
            st["result"] = obs
        self.context["observation"] = self.observation = obs
        return True

    def _representation(self) -> bool:
        c, obs = self.components, self.observation
        with self.timer.stage("representation") as st:
            feats = [c.features.extract(f) for f in obs.frames] if c.features is not None else None
            scene = c.representation.build(obs, feats)
            st["result"] = scene
            self.context["scene"] = self.scene = scene
        self.result.scene = {**scene.to_json(), "table": table_extent(scene).to_json()}  # the outline table placements rest on
        return True

    def _grounding(self) -> bool:
        result, scene = self.result, self.scene
        with self.timer.stage("grounding") as st:
            try:
                plan = _ground_plan(self.components.grounder, result.instruction, scene)
                if plan is None:
                    task = self.components.grounder.ground(result.instruction, scene)
                else:
                    task = plan.goals[0] if plan.single else None
            except GroundingError as exc:
                self.grounding_error = exc
                result.failure_reason = "grounding"
                result.error = str(exc)
                warned = [str(w) for w in (dict(self.observation.metadata or {}).get("warnings") or ())]
                if warned and not scene.objects:  # the likely cause was said when the observation was read
                    result.error += "; the observation's loader warned: " + " | ".join(warned)
                return False
            if task is None:  # several goals: forecast and executed as a sequence (fgs_core/app/sequence.py)
                plan = dataclasses.replace(plan, goals=tuple(with_configured_params(g, _plain(self.cfg.get("relations"))) for g in plan.goals))
                st["result"] = plan
            else:
                task = with_configured_params(task, _plain(self.cfg.get("relations")))
                st["result"] = task
        if task is None:
            from fgs_core.app.sequence import StageTools, run_sequence

            self.context["plan"] = self.task_plan = plan
            result.task_spec = self.task = plan.goals[0]
            if self._until != "grounding":  # `fgs ground` stops at the plan
                tools = StageTools(_component_name, _more_until_feasible, _plan_down_the_ranking, _why_no_candidate)
                run_sequence(self.cfg, self.components, plan, scene, self.observation, result, self.timer, self.context, int(self.seed), tools)
            return False
        result.task_spec = self.context["task"] = self.task = task
        return True

    def _sampling(self) -> bool:
        with self.timer.stage("sampling") as st:
            self.rng = np.random.default_rng(int(self.seed))
            self.candidates = self.components.sampler.sample(self.scene, self.task, int(self.cfg.get("num_candidates", 64)), self.rng)
            st["result"] = self.candidates
        return True

    def _scoring(self) -> bool:
        c, scene, task = self.components, self.scene, self.task
        with self.timer.stage("scoring") as st:
            scores = c.scorer.score(scene, task, self.candidates) if self.candidates else []
            self.candidates, self.scores, self.result.sampling = _more_until_feasible(self.cfg, c, scene, task, self.candidates, scores,
                                                                                      self.rng, self.timer)
            self.forecast = Forecast.rank(self.candidates, self.scores)
            st["result"] = self.scores
        return True

    def _selection(self) -> bool:
        c, result = self.components, self.result
        with self.timer.stage("selection") as st:
            index = c.selector.select(self.forecast, self.context) if self.forecast.candidates else None
            forecast = self.forecast.with_selection(index, _component_name(self.cfg, "selector"))
            st["result"] = forecast
            self.context["forecast"] = forecast
        result.forecast = self.forecast = forecast
        if index is None:
            result.failure_reason = "no_feasible_candidate"
            result.error, result.sampling = _why_no_candidate(c, self.scene, self.task, forecast, result.sampling,
                                                              _component_name(self.cfg, "sampler"))
            return False
        return True

    def _planning(self) -> bool:
        c, result, forecast = self.components, self.result, self.forecast
        with self.timer.stage("planning") as st:
            plan, self.executed = _plan_down_the_ranking(self.cfg, c, self.scene, self.task, forecast, self.observation, result)
            if self.executed is not None and self.executed != forecast.selected:  # planned for a lower-ranked one
                forecast = dataclasses.replace(forecast, selected=self.executed)
                self.context["forecast"] = forecast
            st["result"] = plan
        result.plan = self.plan = plan
        result.forecast = self.forecast = forecast
        if plan is None or not plan.ok:
            result.failure_reason = "planning"
            return False
        if isinstance(c.env, MayNotExecute) and not c.env.can_execute:
            # A recording (env=recorded) plans but cannot move anything: no execution stage.
            result.outcome = self.outcome = c.env.evaluate(forecast.candidates[self.executed])
            result.failure_reason = result.outcome.failure_reason
            return False
        return True

    def _execution(self) -> bool:
        c, result = self.components, self.result
        with self.timer.stage("execution") as st:
            c.env.execute(self.plan)
            outcome = c.env.evaluate(self.forecast.candidates[self.executed])
            st["result"] = outcome
        result.outcome = self.outcome = outcome
        unmeasured = outcome.details.get("measured") is False  # e.g. a real arm: no ground truth to judge by
        result.failure_reason = None if outcome.success or unmeasured else (outcome.failure_reason or "outside_target")
        return True


def run_episode(
    cfg: Any,
    components: Components,
    seed: int,
    run_dir: str,
    system: PluginSystem | None = None,
    plugins: list[dict] | None = None,
) -> EpisodeResult:
    """Run one whole episode of trial ``seed`` and write its files into ``run_dir``
    (``Episode(cfg, components, ...).run()``); returns its EpisodeResult."""
    return Episode(cfg, components, seed=seed, run_dir=run_dir, system=system, plugins=plugins).run()


def write_episode(result: EpisodeResult, run_dir: str) -> str:
    """Write ``episode.json`` whole (``fgs_core.app.atomic``); returns its path. A full disk or a
    folder that cannot be written is an ``OutputError`` (one line; no part of a record is left)."""
    from fgs_core.app.atomic import write_json

    return write_json(os.path.join(run_dir, "episode.json"), result.to_json(), advice="hydra.run.dir=... / hydra.sweep.dir=...", indent=1)


def _refine_cameras(refine: Any, c: Components, obs: Observation) -> tuple[Observation, list[dict]]:
    """``refine_cameras``: each camera against the arm it sees (``robot``, where the planner
    knows the arm and the observation has its joint state), then the cameras the arm did not
    place against the others (``views``). One record per camera and method."""
    limits = {k: float(refine[k]) for k in ("max_shift_m", "max_yaw_deg") if refine.get(k) is not None}
    records: list[dict] = []
    placed: list[str] = []
    if refine.get("robot", True):
        why = None
        if obs.robot is None:
            why = "the observation has no joint state of the arm"
        elif not isinstance(c.planner, RobotSurface):
            why = f"planner {type(c.planner).__name__} has no model of the arm's surface (robot_surface)"
        if why is None:
            geometry = refine.get("robot_geometry") or (c.env.robot_geometry if isinstance(c.env, RobotAppearance) else "visual")
            try:
                points, normals = c.planner.robot_surface(obs.robot, float(refine.get("robot_spacing_m", 0.005)), str(geometry))
            except ConfigError as exc:  # a joint state of another arm: the views may still agree
                why = str(exc)
        if why is None:
            obs, recs = align_to_robot(obs, points, normals, **limits)
            placed = [r["camera"] for r in recs if r["applied"]]
        else:
            recs = [{"camera": f.camera.name, "method": "robot", "applied": False, "reason": why} for f in obs.frames]
        records += recs
    if refine.get("views", True) and len(placed) < len(obs.frames):
        obs, recs = align_cameras(obs, fixed=placed, **limits)
        records += recs
    return obs, records


def _correct_cameras(cfg: Any, c: Components, obs: Observation) -> tuple[Observation, list[dict] | None]:
    """``level_cameras`` then ``refine_cameras`` (each off unless enabled): the observation with
    the corrected camera poses and the corrections' records (None when neither ran)."""
    corrections = None
    level = cfg.get("level_cameras")
    if isinstance(level, bool):  # level_cameras=true on the command line
        level = {"enabled": level}
    if level is not None and level.get("enabled", False):
        limits = {k: float(level[k]) for k in ("max_tilt_deg", "max_shift_m") if level.get(k) is not None}
        obs, corrections = level_cameras_on_table(obs, **limits)
    refine = cfg.get("refine_cameras")
    if isinstance(refine, bool):  # refine_cameras=true on the command line
        refine = {"enabled": refine}
    if refine is not None and refine.get("enabled", False):
        obs, aligned = _refine_cameras(refine, c, obs)
        corrections = list(corrections or []) + aligned
    return obs, corrections


def _ground_plan(grounder, instruction: str, scene):
    """The grounder's ``TaskPlan`` when it reads several goals (``fgs_core.taskplan.PlansGoals``),
    else None (then ``ground`` runs, as always); a plan of one goal is that goal's ``TaskSpec``."""
    from fgs_core.taskplan import PlansGoals

    return grounder.ground_plan(instruction, scene) if isinstance(grounder, PlansGoals) else None


def _more_until_feasible(cfg: Any, c: Components, scene, task, candidates: list, scores: list, rng, timer: _StageTimer):
    """``max_candidates``: while none of the candidates is feasible, draw as many again from the
    sampler (the same rng, so the same seed gives the same rounds) and score them, until some
    are or ``max_candidates`` are drawn in all. Returns the candidates, their scores and the
    record of the rounds (None when ``max_candidates`` is unset: one round, as before)."""
    most = cfg.get("max_candidates")
    if most is None:
        return candidates, scores, None
    candidates, scores = list(candidates), list(scores)
    rounds = [{"drawn": len(candidates), "feasible": sum(1 for s in scores if s.feasible)}]
    while candidates and not any(s.feasible for s in scores) and len(candidates) < int(most):
        t0 = time.perf_counter()
        more = c.sampler.sample(scene, task, min(len(candidates), int(most) - len(candidates)), rng)
        timer.timings["sampling"] = timer.timings.get("sampling", 0.0) + time.perf_counter() - t0
        if not more:
            break
        new = c.scorer.score(scene, task, more)
        candidates += more
        scores += new
        rounds.append({"drawn": len(more), "feasible": sum(1 for s in new if s.feasible)})
    return candidates, scores, {"max_candidates": int(most), "rounds": rounds}


def _why_no_candidate(c: Components, scene, task, forecast: Forecast, sampling: dict | None, sampler: str = "") -> tuple[str, dict]:
    """The error and ``sampling`` record of a ``no_feasible_candidate`` episode: the infeasible
    candidates' reasons counted (``fgs_core.app.failures.reason_counts``) and, from a sampler that
    can measure it (``DescribesRoom``), the room in its target region."""
    record = dict(sampling or {})
    counts = record["reasons"] = reason_counts(forecast.scores)
    room = None
    if isinstance(c.sampler, DescribesRoom):
        try:
            room = record["room"] = c.sampler.describe_room(scene, task)
        except Exception as exc:  # the diagnosis must not hide the failure it explains
            record["room_error"] = f"{type(exc).__name__}: {exc}"
    rel = primary_relation(task)
    most = record.get("max_candidates")
    sizes = record["footprints_cm"] = _footprints_cm(scene, task)
    return describe_failure(counts, room, None if rel is None else rel.kind, sampler, most, sizes), record


def _footprints_cm(scene, task) -> dict:
    """{"object": (id, x, y extents in cm)} of the moved object's footprint and, for a relation
    with a support (``inside``, ``on``), {"support": ...} of the reference's surface; what cannot
    be measured is left out, and why under "error" (the diagnosis must not hide the failure it
    explains)."""
    from fgs_core.geometry.placement import object_geometry, reference_surface
    from fgs_core.relations import relation_kind

    def extent(who: str, polygon) -> tuple:
        return (who, *(round(float(v) * 100, 1) for v in np.ptp(np.asarray(polygon, float), axis=0)))

    out: dict = {}
    try:
        out["object"] = extent(task.object_id, object_geometry(scene.object(task.object_id), scene.table_height).polygon)
        rel = primary_relation(task)
        support = relation_kind(rel.kind).support if rel is not None and rel.reference else None
        if support:
            out["support"] = extent(rel.reference, reference_surface(scene.object(rel.reference), support).polygon)
    except Exception as exc:  # noqa: BLE001
        out["error"] = f"{type(exc).__name__}: {exc}"
    return out


def observed_task(obs, configured: str) -> str:
    """What the episode is of: the task the observation says it shows (``metadata["task"]``:
    the simulator's task, a capture's recorded one), else the capture folder's name, else the
    configured task (``task.name``; for a recorded capture, the config's default sim task would
    be a wrong name)."""
    meta = dict(obs.metadata or {})
    if meta.get("task"):
        return str(meta["task"])
    source = meta.get("source")
    if source and source != "sim":
        return os.path.basename(os.path.normpath(str(source))) or configured
    return configured


def _detect(cfg: Any, c: Components, obs, instruction: str):
    """The detection stage (``fgs_core.app.detection``): masks for the frames without them."""
    opts = cfg.get("detection") or {}
    nouns = c.grounder.nouns(instruction) if isinstance(c.grounder, NounSource) else []
    available: list[str] = []
    if c.detector is None:
        available = get_plugin_system().registry.names("detector")
    obs, record = run_detection(
        obs,
        c.detector,
        instruction,
        nouns=nouns,
        labels=list(opts.get("labels") or []),
        replace_existing=bool(opts.get("replace_existing", False)),
        needs_detections=isinstance(c.features, NeedsDetections) and bool(c.features.needs_detections),
        detector_name=_component_name(cfg, "detector"),
        available=available,
    )
    if opts.get("names"):  # names a person gave in `fgs view RUN_DIR --name` (fgs_core/app/names_file.py)
        path = str(opts["names"])
        match_m = float(opts.get("name_match_m", 0.04))
        doc = read_names_file(path)
        obs, edits = apply_edits(obs, doc.added, doc.merged, match_m)  # added, split and merged instances first
        obs, applied = apply_names(obs, doc.names, match_m)
        record = dict(record or {"detector": None})
        frames = [f["frame"] for f in record.get("frames") or []] or list(range(len(obs.frames)))
        record.update({k: v for k, v in detection_record(obs, frames, "", ()).items() if k in ("frames", "instances")})
        record["unnamed"] = unnamed_labels(obs, frames)  # what the names file named is no longer unnamed
        record["names"] = {"file": os.path.abspath(path), **applied, **({k: v for k, v in edits.items() if v})}
        for u in applied["unmatched"]:
            near = "no instance" if u["nearest_m"] is None else f"the nearest instance is {100 * u['nearest_m']:.1f} cm away"
            print(f"[detection] the name {u['name']!r} of {path} matched no instance within "
                  f"{100 * applied['match_m']:.1f} cm ({near}); raise detection.name_match_m if the scene moved", file=sys.stderr)
        for a in edits["added"]:
            if a["instance_id"] is None:
                print(f"[detection] the added instance {a['id']} ({a['name'] or 'unnamed'}) of {path} met no view's depth pixels; "
                      "the scene moved, or the cameras did", file=sys.stderr)
        for m in edits["merged"]:
            if m.get("unmatched"):
                print(f"[detection] the merge of {', '.join(m['ids'])} in {path} found no instance within {100 * match_m:.1f} cm of "
                      f"each part (nearest: {m['nearest_m']} m); raise detection.name_match_m if the scene moved", file=sys.stderr)
    return obs, record


def _plan_down_the_ranking(cfg, c: Components, scene, task, forecast: Forecast, obs, result: EpisodeResult) -> tuple[Plan | None, int | None]:
    """Plan the selected candidate, then the next-ranked feasible ones, up to
    ``max_plan_attempts``; every attempt is recorded in ``result.plan_attempts``."""
    order = [forecast.selected] + [i for i in forecast.feasible_ranking if i != forecast.selected]
    limit = max(1, int(cfg.get("max_plan_attempts", 5)))
    last: Plan | None = None
    for index in order[:limit]:
        t0 = time.perf_counter()
        plan = c.planner.plan(scene, task, forecast.candidates[index], obs.robot)
        plan = dataclasses.replace(plan, candidate_index=index)
        result.plan_attempts.append(
            {"candidate": index, "status": plan.status, "seconds": time.perf_counter() - t0, "diagnostics": dict(plan.diagnostics)}
        )
        last = plan
        if plan.ok:
            return plan, index
    return last, None


__all__ = ["Components", "Episode", "STAGES", "build_components", "components_until", "instantiate_component", "run_episode",
           "write_episode"]
