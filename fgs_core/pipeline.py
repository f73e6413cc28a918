"""The one place that runs the stages in order.

observe -> detection (frames without masks only) -> representation (features + build) ->
grounding -> sampling -> scoring -> selection -> planning (walking down the ranking) ->
execution (execute + evaluate). Each stage is timed
and followed by the ``fgs_after_stage`` hook. Expected failures end the episode with a
``failure_reason``; an exception inside a plugin is recorded with its traceback.
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
import sys
import time
import traceback
from dataclasses import dataclass
from typing import Any, Iterator

import numpy as np

from fgs_core.interfaces import (
    ChecksEnv,
    Closeable,
    ConfigError,
    DetectionError,
    EnvBound,
    FgsError,
    GroundingError,
    MayNotExecute,
    NeedsDetections,
    NeedsScorer,
    NounSource,
)
from fgs_core.registry import PluginSystem
from fgs_core.relations import check_configured_params, with_configured_params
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
            raise cause
        if isinstance(cause, ImportError):
            raise ConfigError(f"{kind}={target}: {cause}") from cause
        raise ConfigError(f"could not build the {kind} component ({target}): {cause or exc}") from exc


def build_components(cfg: Any) -> Components:
    """Instantiate every component of the config (heavy imports happen here)."""
    check_configured_params(_plain(cfg.get("relations")))  # before anything is built
    task = _plain(cfg.get("task"))
    robot = _plain(cfg.get("robot"))
    labeller = instantiate_component(cfg, "labeller")
    components = Components(
        env=instantiate_component(cfg, "env", task=task, robot=robot),
        labeller=labeller,
        # every detector is built with the configured labeller (or None) to name what it finds
        detector=instantiate_component(cfg, "detector", labeller=labeller) if cfg.get("detector") is not None else None,
        features=instantiate_component(cfg, "features"),
        representation=instantiate_component(cfg, "representation"),
        grounder=instantiate_component(cfg, "grounder"),
        sampler=instantiate_component(cfg, "sampler"),
        scorer=instantiate_component(cfg, "scorer"),
        selector=instantiate_component(cfg, "selector"),
        planner=instantiate_component(cfg, "planner", robot=robot),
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
        else:  # no plugin system: the built-in recorder still writes the episode's files
            from fgs_core import recorder

            recorder.fgs_after_stage(stage=name, result=box.get("result"), context=self.context, elapsed_s=dt)


def _component_name(cfg: Any, kind: str) -> str:
    """The option chosen for ``kind`` in this Hydra run; outside one, its class name."""
    try:
        from hydra.core.hydra_config import HydraConfig

        return str(HydraConfig.get().runtime.choices.get(kind, ""))
    except Exception:
        node = cfg.get(kind)
        return str(node.get("_target_", "")).rsplit(".", 1)[-1] if node is not None else ""


def run_episode(
    cfg: Any,
    components: Components,
    seed: int,
    run_dir: str,
    system: PluginSystem | None = None,
    plugins: list[dict] | None = None,
) -> EpisodeResult:
    """Run one episode of trial ``seed`` and write its files into ``run_dir``.

    Returns the EpisodeResult (also written as ``run_dir/episode.json``). Never raises for a
    failure inside a plugin: the record carries ``failure_reason`` and the traceback.
    """
    os.makedirs(run_dir, exist_ok=True)
    task_name = str(cfg.get("task", {}).get("name", "")) if cfg.get("task") is not None else ""
    result = EpisodeResult(task=task_name, seed=int(seed), instruction="", variant=str(cfg.get("variant", "")), plugins=list(plugins or []))

    def _run() -> EpisodeResult:
        _run_stages(cfg, components, seed, run_dir, system, result)
        return result

    t0 = time.perf_counter()
    if system is not None:
        system.hook.fgs_run_episode(config=cfg, seed=int(seed), run=_run)
    else:
        _run()
    result.timings_s["total"] = time.perf_counter() - t0
    write_episode(result, run_dir)
    if system is not None:
        system.hook.fgs_episode_finished(result=result, run_dir=run_dir)
    return result


def write_episode(result: EpisodeResult, run_dir: str) -> str:
    """Write ``episode.json`` atomically; returns its path."""
    import json

    path = os.path.join(run_dir, "episode.json")
    tmp = path + ".tmp"
    try:
        with open(tmp, "w") as f:
            json.dump(result.to_json(), f, indent=1)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except OSError as exc:  # a full disk, a read-only folder: no half-written record is left behind
        with contextlib.suppress(OSError):
            os.remove(tmp)
        raise FgsError(f"cannot write {path}: {exc.strerror or exc}; free space on that disk or write elsewhere "
                       "(hydra.run.dir=... / hydra.sweep.dir=...)") from None
    return path


def _refine_cameras(refine: Any, c: Components, obs: Observation) -> tuple[Observation, list[dict]]:
    """``refine_cameras``: each camera against the arm it sees (``robot``, where the planner
    knows the arm and the observation has its joint state), then the cameras the arm did not
    place against the others (``views``). One record per camera and method."""
    from fgs_core.alignment import align_cameras, align_to_robot
    from fgs_core.interfaces import RobotAppearance, RobotSurface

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


def _run_stages(cfg: Any, c: Components, seed: int, run_dir: str, system: PluginSystem | None, result: EpisodeResult) -> None:
    context: dict[str, Any] = {"config": cfg, "seed": seed, "run_dir": run_dir, "env": c.env, "files": result.files}
    timer = _StageTimer(system, context)
    result.timings_s = timer.timings
    try:
        with timer.stage("observe") as st:
            obs = c.env.reset(int(seed))
            result.task = observed_task(obs, result.task)
            level = cfg.get("level_cameras")
            if isinstance(level, bool):  # level_cameras=true on the command line
                level = {"enabled": level}
            if level is not None and level.get("enabled", False):
                from fgs_core.extrinsics import level_cameras_on_table

                limits = {k: float(level[k]) for k in ("max_tilt_deg", "max_shift_m") if level.get(k) is not None}
                obs, result.camera_corrections = level_cameras_on_table(obs, **limits)
            refine = cfg.get("refine_cameras")
            if isinstance(refine, bool):  # refine_cameras=true on the command line
                refine = {"enabled": refine}
            if refine is not None and refine.get("enabled", False):
                obs, aligned = _refine_cameras(refine, c, obs)
                result.camera_corrections = list(result.camera_corrections or []) + aligned
            st["result"] = obs
        instruction = cfg.get("instruction") or c.env.instruction(int(seed))
        result.instruction = str(instruction)

        with timer.stage("detection") as st:
            try:
                obs, result.detection = _detect(cfg, c, obs, result.instruction)
                context["detection"] = result.detection
            except (DetectionError, ConfigError) as exc:  # no detector for maskless frames, weights missing
                result.failure_reason = "detection"
                result.error = str(exc)
                return
            st["result"] = obs
        context["observation"] = obs

        with timer.stage("representation") as st:
            feats = [c.features.extract(f) for f in obs.frames] if c.features is not None else None
            scene = c.representation.build(obs, feats)
            st["result"] = scene
            context["scene"] = scene
        result.scene = scene.to_json()

        with timer.stage("grounding") as st:
            try:
                plan = _ground_plan(c.grounder, result.instruction, scene)
                task = plan.goals[0] if plan is not None and plan.single else None
                if plan is None:
                    task = c.grounder.ground(result.instruction, scene)
            except GroundingError as exc:
                result.failure_reason = "grounding"
                result.error = str(exc)
                warned = [str(w) for w in (dict(obs.metadata or {}).get("warnings") or ())]
                if warned and not scene.objects:  # the likely cause was said when the observation was read
                    result.error += "; the observation's loader warned: " + " | ".join(warned)
                return
            if task is None:  # several goals: forecast and executed as a sequence (fgs_core/sequence.py)
                plan = dataclasses.replace(plan, goals=tuple(with_configured_params(g, _plain(cfg.get("relations"))) for g in plan.goals))
                st["result"] = plan
            else:
                task = with_configured_params(task, _plain(cfg.get("relations")))
                st["result"] = task
        if task is None:
            from fgs_core.sequence import run_sequence

            context["plan"] = plan
            run_sequence(cfg, c, plan, scene, obs, result, timer, context, int(seed))
            return
        result.task_spec = task
        context["task"] = task

        with timer.stage("sampling") as st:
            rng = np.random.default_rng(int(seed))
            candidates = c.sampler.sample(scene, task, int(cfg.get("num_candidates", 64)), rng)
            st["result"] = candidates

        with timer.stage("scoring") as st:
            scores = c.scorer.score(scene, task, candidates) if candidates else []
            candidates, scores, result.sampling = _more_until_feasible(cfg, c, scene, task, candidates, scores, rng, timer)
            forecast = Forecast.rank(candidates, scores)
            st["result"] = scores

        with timer.stage("selection") as st:
            index = c.selector.select(forecast, context) if forecast.candidates else None
            forecast = forecast.with_selection(index, _component_name(cfg, "selector"))
            st["result"] = forecast
            context["forecast"] = forecast
        result.forecast = forecast

        if index is None:
            result.failure_reason = "no_feasible_candidate"
            result.error, result.sampling = _why_no_candidate(c, scene, task, forecast, result.sampling, _component_name(cfg, "sampler"))
            return

        with timer.stage("planning") as st:
            plan, executed = _plan_down_the_ranking(cfg, c, scene, task, forecast, obs, result)
            if executed is not None and executed != forecast.selected:  # planned for a lower-ranked one
                forecast = dataclasses.replace(forecast, selected=executed)
                context["forecast"] = forecast
            st["result"] = plan
        result.plan = plan
        result.forecast = forecast
        if plan is None or not plan.ok:
            result.failure_reason = "planning"
            return
        if isinstance(c.env, MayNotExecute) and not c.env.can_execute:
            # A recording (env=recorded) plans but cannot move anything: no execution stage.
            result.outcome = c.env.evaluate(forecast.candidates[executed])
            result.failure_reason = result.outcome.failure_reason
            return

        with timer.stage("execution") as st:
            c.env.execute(plan)
            outcome = c.env.evaluate(forecast.candidates[executed])
            st["result"] = outcome
        result.outcome = outcome
        unmeasured = outcome.details.get("measured") is False  # e.g. a real arm: no ground truth to judge by
        result.failure_reason = None if outcome.success or unmeasured else (outcome.failure_reason or "outside_target")
    except FgsError as exc:  # bad input or config met inside a stage: its message says what to do
        result.failure_reason = "error"
        result.error = str(exc)
    except Exception as exc:  # a plugin raised: record it, never lose the trial
        result.failure_reason = "error"
        result.error = f"{type(exc).__name__}: {exc}"
        result.traceback = traceback.format_exc()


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
    candidates' reasons counted (``fgs_core.occupancy.reason_counts``) and, from a sampler that
    can measure it (``DescribesRoom``), the room in its target region."""
    from fgs_core.interfaces import DescribesRoom
    from fgs_core.occupancy import describe_failure, reason_counts
    from fgs_core.relations import primary_relation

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
    return describe_failure(counts, room, None if rel is None else rel.kind, sampler, most), record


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
    """The detection stage (``fgs_core.detection``): masks for the frames without them."""
    from fgs_core.detection import run_detection

    opts = cfg.get("detection") or {}
    nouns = c.grounder.nouns(instruction) if isinstance(c.grounder, NounSource) else []
    available: list[str] = []
    if c.detector is None:
        from fgs_core.registry import get_plugin_system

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
    if opts.get("names"):  # names a person gave in `fgs view RUN_DIR --name` (fgs_core/names_file.py)
        from fgs_core.detection import detection_record, unnamed_labels
        from fgs_core.names_file import apply_edits, apply_names, read_names_file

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


__all__ = ["Components", "STAGES", "build_components", "instantiate_component", "run_episode", "write_episode"]
