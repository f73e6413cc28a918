"""A plan of several goals (``fgs_core.taskplan.TaskPlan``) forecast and executed as a sequence.

The pipeline runs observe, detection, representation and grounding once; when the grounder
gives a plan of more than one goal, ``run_sequence`` continues with the same stages per step
(sampling, scoring, selection, planning, execution, then ``update``), each step in the scene
the steps before it leave:

1. **Order** (``order_goals``). A goal whose reference is an object another goal moves waits
   for it (a stack is built bottom up, a bowl reaches the tray before the apple goes in it).
   An object that stands on another goal's target surface (a support polygon of its
   reference) moves first. Where two goals block each other (a swap) one object first goes to
   a free buffer spot: a step of its own whose goal is ``away_from`` every reference of the
   plan, so the same samplers and scorers find the spot. Ties keep the sentence's order.
2. **Forecast.** Step k samples and scores its goal in the scene as forecast after steps
   1..k-1: the moved objects' primitives stay where the earlier steps put them, so the
   scorers' collision checks and energies see them there. With ``sequence.lookahead`` > 1 the
   selection picks the whole sequence: of a step's best feasible candidates, the one whose
   forecast leaves the following steps the lowest best score.
3. **Execute and re-observe.** After each step the world is observed again (an env with
   ``ReobservesSteps`` lets the object settle first), the moved object's observed points are
   matched to its forecast points (translation-only ICP on the points back-projected from the
   frames' masks of its label) and the scene is updated instead of rebuilt: the object's
   primitives are moved by the executed transform (forecast T, then the measured residual),
   and the supports of what it stood on are measured again from the new frames.
   An object more than ``sequence.replan_threshold_m`` from its forecast (an apple that rolled)
   makes the remaining steps be ordered again in the updated scene, the goal itself tried again
   (``sequence.max_retries``). A step whose planning fails stops the sequence with the world as
   it is; the record says which goals were met.

Everything is recorded in ``episode.json``'s ``sequence`` (the plan, the order, each step's
candidates, plan, measured and true forecast error, update time, replans).
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import Any, Protocol, Sequence, runtime_checkable

import numpy as np

from fgs_core.config import SequenceSettings
from fgs_core.taskplan import TaskPlan, dependencies, placement_target
from fgs_core.types import Candidate, Forecast, Observation, Outcome, Relation, Scene, TaskSpec, to_jsonable

__all__ = ["ReobservesSteps", "RefitsScene", "JudgesGoals", "sequence_options", "order_goals", "run_sequence", "measure_moved", "Step"]


@runtime_checkable
class ReobservesSteps(Protocol):
    """An env that, after a step's plan ran, lets the world settle and observes it again
    (``observe_after_step``), can say where each object truly is (``true_positions``:
    label -> world position, for the true forecast error; ``{}`` where it has no ground truth)
    and whether the step stopped the arm (``step_failure``)."""

    def observe_after_step(self) -> Observation: ...

    def true_positions(self) -> dict[str, list[float]]: ...

    def step_failure(self) -> str | None:
        """A failure reason (``fgs_core.types.FAILURE_REASONS``) when the step just run left the
        world unable to go on (the arm stopped on a collision), else None."""
        ...


@runtime_checkable
class RefitsScene(Protocol):
    """A representation that fits an updated scene further to the re-observed views
    (``sequence.refit_iterations``): ``refit(scene, obs, iterations)`` returns a new scene with
    the same objects (ids, indices), ``scene`` unchanged."""

    def refit(self, scene: Scene, obs: Observation, iterations: int) -> Scene: ...


@runtime_checkable
class JudgesGoals(Protocol):
    """An env that judges every goal of a multi-goal task at the end (``evaluate_goals``): an
    ``Outcome`` whose ``success`` is every goal holding, ``details["goals"]`` one record each."""

    def evaluate_goals(self) -> Outcome: ...


def sequence_options(node: Any) -> SequenceSettings:
    """The ``sequence`` settings of a config (``fgs_core.config.SequenceSettings``, declared there)."""
    from fgs_core.config import component_options

    if isinstance(node, SequenceSettings):
        return node
    return component_options(SequenceSettings, node, "sequence")


@dataclasses.dataclass
class Step:
    """One step of the order: goal ``goal`` of the plan (None for a buffer move) with its task."""

    goal: int | None
    task: TaskSpec
    why: str = ""


# ------------------------------------------------------------------------------- ordering


def _surface_polygon(obj, kind: str) -> np.ndarray | None:
    """Where ``kind`` puts an object on ``obj``: its support polygon of that kind, else the x,y
    hull of its points (an object standing on a coaster hides the top that would say "flat")."""
    from fgs_core.geometry.polygons import convex_hull_2d

    want = "container" if kind == "inside" else "flat"
    sups = list(getattr(obj, "supports", ()) or ())
    for s in sups:
        if s.kind == want:
            return np.asarray(s.polygon, float)
    pts = np.asarray(obj.points, float)
    if len(pts) < 3:
        return None
    return np.asarray(convex_hull_2d(pts[:, :2]), float)


def _inside_polygon(p: np.ndarray, poly: np.ndarray) -> bool:
    from fgs_core.geometry.polygons import points_in_polygon

    return bool(points_in_polygon(np.asarray(p[:2], float).reshape(1, 2), poly)[0])


def _blocks(scene: Scene, obj_id: str, goal: TaskSpec) -> bool:
    """``obj_id`` stands on the surface ``goal`` puts its object on (it must move first). Only
    ``on``: a container takes several objects, and whether one more fits is the samplers' room."""
    kind, ref = placement_target(goal)
    if ref is None or obj_id in (ref, goal.object_id) or kind != "on":
        return False
    poly = _surface_polygon(scene.object(ref), kind)
    if poly is None:
        return False
    o = scene.object(obj_id)
    c = np.asarray(o.points, float)
    # standing on it: over its surface, its bottom near the reference's top or above (not the tray it stands
    # on); percentiles, as segmentation gives a reference a few points of what stands on it and back
    top = float(np.percentile(np.asarray(scene.object(ref).points, float)[:, 2], 75))
    return _inside_polygon(c.mean(axis=0), poly) and float(np.percentile(c[:, 2], 10)) >= top - 0.015


def buffer_task(obj_id: str, avoid: Sequence[str], gap: float, why: str) -> TaskSpec:
    """A buffer move: ``obj_id`` to a free spot ``gap`` clear of every object in ``avoid``."""
    refs = tuple(dict.fromkeys(a for a in avoid if a != obj_id))
    rels = tuple(Relation(kind="away_from", subject=obj_id, reference=r, params={"min_gap": gap}) for r in refs)
    return TaskSpec(instruction=f"(buffer) move {obj_id} out of the way", object_id=obj_id, reference_ids=refs, relations=rels,
                    notes=(why,))


def order_goals(plan_goals: Sequence[TaskSpec], pending: Sequence[int], scene: Scene, gap: float = 0.06) -> list[Step]:
    """The order of the ``pending`` goals (indices of ``plan_goals``) in ``scene`` (module doc)."""
    goals = list(plan_goals)
    pending = list(pending)
    edges: dict[tuple[int, int], str] = {}
    for i, j in dependencies(goals):
        if i in pending and j in pending:
            edges[(i, j)] = f"{goals[j].object_id} goes on/in {goals[i].object_id}: {goals[i].object_id} first"
    steps: list[Step] = []
    ids = {o.id for o in scene.objects}
    refs_all = [r for g in goals for r in g.reference_ids]
    moved_pending = {goals[i].object_id: i for i in pending}
    # blockers without a pending goal of their own: a buffer move first (an object whose goal is
    # met already stays, unless it stands where a pending goal must go on)
    buffered_ids: set[str] = set()
    for j in pending:
        for o in scene.objects:
            if o.id in moved_pending or o.id not in ids or o.id in buffered_ids:
                continue
            done = [g for g in goals if g.object_id == o.id]
            if done and placement_target(done[0])[1] == placement_target(goals[j])[1]:
                continue  # it went where this goal goes too: no blocker
            if _blocks(scene, o.id, goals[j]):
                buffered_ids.add(o.id)
                why = f"{o.id} stands where {goals[j].object_id} must go ({placement_target(goals[j])[1]}): moved to a free spot first"
                steps.append(Step(None, buffer_task(o.id, refs_all + [goals[k].object_id for k in pending], gap, why), why))
    for j in pending:
        for i in pending:
            if i != j and _blocks(scene, goals[i].object_id, goals[j]) and (i, j) not in edges:
                edges[(i, j)] = f"{goals[i].object_id} stands where {goals[j].object_id} must go: it moves first"
    buffered: set[int] = set()
    order: list[int] = []
    left = list(pending)
    while left:
        ready = [j for j in left if not any((i, j) in edges for i in left if i != j)]
        if ready:
            j = ready[0]  # the sentence's order among the ready ones
            order.append(j)
            left.remove(j)
            continue
        # a cycle of blockers (a swap): the first goal's object goes to a buffer spot
        j = left[0]
        blocked = [i for i in left if (j, i) in edges]
        why = f"{goals[j].object_id} and {', '.join(goals[i].object_id for i in blocked)} block each other's goals: " \
              f"{goals[j].object_id} to a free spot first"
        steps.append(Step(None, buffer_task(goals[j].object_id, refs_all + [goals[k].object_id for k in pending], gap, why), why))
        buffered.add(j)
        for i in blocked:
            edges.pop((j, i), None)
    why_of = {j: "; ".join(w for (a, b), w in edges.items() if b == j) for j in order}
    return steps + [Step(j, goals[j], why_of.get(j, "")) for j in order]


# ------------------------------------------------------------------------------- measuring


def _observed_points(obs: Observation, label: str, near: np.ndarray, radius: float) -> np.ndarray:
    """World points of the detections labelled ``label``: in each frame the one nearest ``near``
    (within ``radius``), then only the frames that agree with the others' median x,y to 3 cm (a
    mask given the wrong label in one view is another object's)."""
    from fgs_core.geometry.points import backproject

    per_frame = []
    for f in obs.frames:
        best = None
        for d in f.detections:
            if d.label != label:
                continue
            pts, _ = backproject(f.depth, f.camera, d.mask)
            if len(pts) < 10:
                continue
            dist = float(np.linalg.norm(np.median(pts[:, :2], axis=0) - near[:2]))
            if dist < radius and (best is None or dist < best[0]):
                best = (dist, pts)
        if best is not None:
            per_frame.append(best[1])
    if not per_frame:
        return np.zeros((0, 3))
    mids = np.array([np.median(p[:, :2], axis=0) for p in per_frame])
    centre = np.median(mids, axis=0)
    keep = [p for p, m in zip(per_frame, mids) if float(np.linalg.norm(m - centre)) < 0.03]
    return np.concatenate(keep) if keep else np.zeros((0, 3))


def measure_moved(scene: Scene, obj_id: str, obs: Observation, search_m: float = 0.25, iterations: int = 8) -> dict:
    """Where ``obj_id`` is in ``obs`` against where ``scene`` has it: the translation that
    brings the scene's points onto the observed ones (nearest points, median, ``iterations``
    times). ``residual`` (3,) metres, ``points`` observed, ``ok`` False when it was not seen."""
    from scipy.spatial import cKDTree

    o = scene.object(obj_id)
    model = np.asarray(o.points, float)
    c = model.mean(axis=0)
    seen = _observed_points(obs, o.label, c, search_m + float(np.ptp(model[:, :2], axis=0).max()))
    if len(seen) < 20:
        return {"ok": False, "residual": [0.0, 0.0, 0.0], "points": int(len(seen))}
    if len(seen) > 4000:
        seen = seen[np.random.default_rng(0).choice(len(seen), 4000, replace=False)]
    tree = cKDTree(model)
    shift = np.zeros(3)
    # start from the centroids' offset in x,y (the visible surface is biased up, not sideways)
    # and the tops' offset in z (the cameras look down: the top is what every view sees, where
    # the sides seen differ; an object that fell off another one has dropped by its height)
    shift[:2] = seen.mean(axis=0)[:2] - c[:2]
    shift[2] = float(np.percentile(seen[:, 2], 95) - np.percentile(model[:, 2], 95))
    for _ in range(iterations):
        d, k = tree.query(seen - shift)
        keep = d < max(0.02, float(np.percentile(d, 80)))
        if keep.sum() < 10:
            break
        step = np.median(seen[keep] - shift - model[k[keep]], axis=0)
        shift += step
        if float(np.linalg.norm(step)) < 1e-4:
            break
    return {"ok": True, "residual": shift.tolist(), "points": int(len(seen))}


def _T_translate(v: Sequence[float]) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = np.asarray(v, float)
    return T


# ------------------------------------------------------------------------------- the stages


def _select_sequence(c, cfg, scene: Scene, forecast: Forecast, rest: list[Step], seed: int, k: int, lookahead: int, context: dict) -> tuple[int | None, list[dict]]:
    """The selected candidate of this step: the selector's (always, when it asks a person:
    ``AsksAPerson``), or with ``lookahead`` > 1 the one of the best ``lookahead`` feasible
    candidates (2 cm apart) whose forecast leaves the next step the most feasible candidates,
    then the lowest sum of this step's total and the next's best."""
    from fgs_core.interfaces import AsksAPerson

    index = c.selector.select(forecast, context) if forecast.candidates else None
    if lookahead <= 1 or index is None or not rest or (isinstance(c.selector, AsksAPerson) and c.selector.asks_a_person):
        return index, []  # a person's pick of the step stands
    nxt = rest[0].task
    options = [index]  # the selector's choice, then the best feasible ones 2 cm apart from each other
    for i in forecast.feasible_ranking:
        if len(options) >= lookahead:
            break
        t = np.asarray(forecast.candidates[i].T)[:3, 3]
        if all(float(np.linalg.norm(t[:2] - np.asarray(forecast.candidates[j].T)[:2, 3])) >= 0.02 for j in options):
            options.append(i)
    records = []
    best = None
    for i in options:
        cand = forecast.candidates[i]
        after = scene.transform(cand.object_id, cand.T)
        rng = np.random.default_rng([int(seed), k, 1000 + i])
        more = c.sampler.sample(after, nxt, int(cfg.get("num_candidates", 64)), rng)
        scores = c.scorer.score(after, nxt, more) if more else []
        feas = [s.total for s in scores if s.feasible]
        nxt_best = min(feas) if feas else math.inf
        total = float(forecast.scores[i].total) + nxt_best
        records.append({"candidate": i, "score": float(forecast.scores[i].total), "next_best": nxt_best, "next_feasible": len(feas),
                        "sequence_score": total})
        key = (-len(feas), total)  # the most room left to the next step, then the lowest sum
        if math.isfinite(total) and (best is None or key < best[0]):
            best = (key, i)
    return (best[1] if best is not None else index), records


class _Attempts:
    def __init__(self) -> None:
        self.plan_attempts: list[dict] = []


@dataclasses.dataclass(frozen=True)
class StageTools:
    """The episode runner's own helpers a step uses as a single-goal episode does
    (``fgs_core.app.pipeline`` passes them: no import back, no cycle)."""

    component_name: Any
    more_until_feasible: Any
    plan_down_the_ranking: Any
    why_no_candidate: Any


def run_sequence(cfg, c, plan: TaskPlan, scene: Scene, obs: Observation, result, timer, context: dict, seed: int, tools: StageTools) -> None:
    """Forecast and execute ``plan`` step by step (module doc); fills ``result`` (its
    ``sequence`` record, ``outcome``, ``failure_reason``) and never raises for an expected failure."""
    from fgs_core.interfaces import MayNotExecute

    _component_name, _more_until_feasible = tools.component_name, tools.more_until_feasible
    _plan_down_the_ranking, _why_no_candidate = tools.plan_down_the_ranking, tools.why_no_candidate

    opt = sequence_options(cfg.get("sequence"))
    goals = list(plan.goals)
    record: dict[str, Any] = {"plan": to_jsonable(plan.to_json()), "order": [], "steps": [], "replanned": 0, "goals_met": None,
                              "options": dataclasses.asdict(opt)}
    result.sequence = record
    result.task_spec = goals[0]
    pending = list(range(len(goals)))
    tries = {j: 0 for j in pending}
    with timer.stage("ordering"):
        steps = order_goals(goals, pending, scene, opt.buffer_gap_m)
    record["order"].append([{"goal": s.goal, "object": s.task.object_id, "why": s.why} for s in steps])
    k = 0
    failure: str | None = None
    executes = not (isinstance(c.env, MayNotExecute) and not c.env.can_execute)
    while steps and k < opt.max_steps:
        step = steps.pop(0)
        task = step.task
        rec: dict[str, Any] = {"step": k, "goal": step.goal, "task_spec": task.to_json(), "why": step.why}
        record["steps"].append(rec)
        context["task"], context["scene"], context["step"] = task, scene, k
        with timer.stage("sampling") as st:
            rng = np.random.default_rng([int(seed), k])
            candidates = c.sampler.sample(scene, task, int(cfg.get("num_candidates", 64)), rng)
            st["result"] = candidates
        with timer.stage("scoring") as st:
            scores = c.scorer.score(scene, task, candidates) if candidates else []
            candidates, scores, rec["sampling"] = _more_until_feasible(cfg, c, scene, task, candidates, scores, rng, timer)
            forecast = Forecast.rank(candidates, scores)
            st["result"] = scores
        with timer.stage("selection") as st:
            index, rec["lookahead"] = _select_sequence(c, cfg, scene, forecast, steps, seed, k, opt.lookahead, context)
            forecast = forecast.with_selection(index, _component_name(cfg, "selector"))
            st["result"] = forecast
            context["forecast"] = forecast
        if index is None:
            failure = "no_feasible_candidate"
            rec["error"], rec["sampling"] = _why_no_candidate(c, scene, task, forecast, rec["sampling"], _component_name(cfg, "sampler"))
            rec["forecast"] = _forecast_record(forecast)
            break
        with timer.stage("planning") as st:
            attempts = _Attempts()
            planned, executed = _plan_down_the_ranking(cfg, c, scene, task, forecast, obs, attempts)
            if executed is not None:
                forecast = dataclasses.replace(forecast, selected=executed)
                context["forecast"] = forecast
            st["result"] = planned
        rec["forecast"] = _forecast_record(forecast)
        rec["plan_attempts"] = to_jsonable(attempts.plan_attempts)
        rec["plan"] = planned.to_json() if planned is not None else {"status": "not_planned"}
        result.forecast, result.plan = forecast, planned
        result.plan_attempts += attempts.plan_attempts
        _step_image(cfg, c, context, scene, forecast, k, result)
        if planned is None or not planned.ok:
            failure = "planning"
            break
        cand: Candidate = forecast.candidates[executed]
        truth_before = c.env.true_positions() if isinstance(c.env, ReobservesSteps) else {}
        forecast_scene = scene.transform(cand.object_id, cand.T)
        if not executes:
            scene = forecast_scene
            k += 1
            continue
        with timer.stage("execution") as st:
            after = c.env.execute(planned)
            if isinstance(c.env, ReobservesSteps):
                after = c.env.observe_after_step()
            st["result"] = after
        obs = after
        with timer.stage("update") as st:
            t0 = time.perf_counter()
            left = np.asarray(scene.object(cand.object_id).points, float)  # where the object stood before the step
            scene, upd = _update_scene(forecast_scene, cand.object_id, after, opt)
            scene, upd["supports_measured"] = _measure_left_supports(scene, cand.object_id, left, after)
            if opt.refit_iterations > 0 and isinstance(c.representation, RefitsScene):
                scene = c.representation.refit(scene, after, int(opt.refit_iterations))
                upd["refit"] = dict(scene.model.info.get("refit") or {}) if hasattr(scene, "model") else {"iterations": int(opt.refit_iterations)}
            upd["seconds"] = time.perf_counter() - t0
            st["result"] = scene
        rec["update"] = upd
        stopped = c.env.step_failure() if isinstance(c.env, ReobservesSteps) else None
        if stopped is not None:
            rec["step_failure"] = failure = stopped
            break
        label = forecast_scene.object(cand.object_id).label
        truth_after = c.env.true_positions() if isinstance(c.env, ReobservesSteps) else {}
        if label in truth_before and label in truth_after:
            p0 = np.asarray(truth_before[label], float)
            pred = cand.T[:3, :3] @ p0 + cand.T[:3, 3]
            rec["true_forecast_error_cm"] = float(np.linalg.norm(pred - np.asarray(truth_after[label])) * 100.0)
        if opt.compare_rebuild:
            rec["rebuild"] = _rebuild_record(c, after, scene, cand.object_id)
        rec["forecast_error_cm"] = upd.get("forecast_error_cm")
        moved_far = [m for m in upd["objects"] if m["distance_m"] > opt.replan_threshold_m]
        if step.goal is not None:
            pending.remove(step.goal)
        if moved_far:
            record["replanned"] += 1
            rec["replanned"] = [m["object"] for m in moved_far]
            for m in moved_far:  # the goal of an object that ended away from its forecast is tried again
                j = next((g for g, t in enumerate(goals) if t.object_id == m["object"]), None)
                if j is not None and j not in pending and tries[j] < opt.max_retries:
                    tries[j] += 1
                    pending.append(j)
            with timer.stage("ordering"):
                steps = order_goals(goals, pending, scene, opt.buffer_gap_m)
            record["order"].append([{"goal": s.goal, "object": s.task.object_id, "why": s.why} for s in steps])
        k += 1
    context.pop("step", None)
    record["steps_run"] = k
    if isinstance(c.env, JudgesGoals) and executes:
        outcome = c.env.evaluate_goals()
        errs = [st["true_forecast_error_cm"] for st in record["steps"] if st.get("true_forecast_error_cm") is not None]
        if errs and outcome.forecast_error_cm is None:  # the steps' mean, as a single goal reports its one
            outcome = dataclasses.replace(outcome, forecast_error_cm=float(np.mean(errs)))
        result.outcome = outcome
        record["goals_met"] = outcome.details.get("goals_met")
        record["goals"] = outcome.details.get("goals")
        unmeasured = outcome.details.get("measured") is False
        result.failure_reason = None if outcome.success or unmeasured else (failure or outcome.failure_reason or "outside_target")
    else:
        result.failure_reason = failure
    if failure is not None:
        record["stopped"] = {"step": k, "reason": failure}


def _step_image(cfg, c, context: dict, scene: Scene, forecast: Forecast, k: int, result) -> None:
    """``forecast_step<k>.png``: the step's ranked forecasts in the scene it was forecast in (with ``save_images``)."""
    import contextlib
    import os

    from fgs_core.interfaces import EvalCamera

    if not bool(cfg.get("save_images", True)) or context.get("run_dir") is None:
        return
    from fgs_core.app.forecast_image import render_forecast_grid

    obs = context.get("observation")
    camera = (c.env.eval_camera if isinstance(c.env, EvalCamera) else None) or (obs.frames[0].camera if obs is not None else None)
    name = f"forecast_step{k}.png"
    with contextlib.suppress(NotImplementedError):
        render_forecast_grid(scene, forecast, os.path.join(context["run_dir"], name), camera=camera)
        result.files[f"forecast_step{k}"] = name


def _forecast_record(forecast: Forecast) -> dict:
    fc = forecast.to_json()
    sel = fc["selected"]
    top = [fc["candidates"][i] for i in fc["ranking"][:5]]
    return {"selected": sel, "selector": fc["selector"], "num_candidates": len(fc["candidates"]),
            "feasible": len(forecast.feasible_ranking), "top": top,
            "selected_candidate": fc["candidates"][sel] if sel is not None else None}


def _update_scene(forecast_scene: Scene, moved_id: str, obs: Observation, opt: SequenceSettings) -> tuple[Scene, dict]:
    """The scene after the step: the forecast scene with each object that the new observation
    shows away from where the scene has it moved by the measured residual (the moved object
    always checked, the others where their detections are seen)."""
    from fgs_core.geometry.polygons import convex_hull_2d, points_in_polygon

    scene = forecast_scene
    objects = []
    moved_xy = forecast_scene.object(moved_id).centroid[:2].reshape(1, 2)
    for o in forecast_scene.objects:
        if o.id != moved_id:
            hull = np.asarray(convex_hull_2d(np.asarray(o.points, float)[:, :2]), float)
            grown = hull + 0.02 * (hull - hull.mean(axis=0)) / np.maximum(np.linalg.norm(hull - hull.mean(axis=0), axis=1, keepdims=True), 1e-9)
            if len(hull) >= 3 and bool(points_in_polygon(moved_xy, grown)[0]):
                # the moved object now stands on or in it and hides much of it: its match is biased, and
                # what the step put on it did not carry it away; it keeps its place
                objects.append({"object": o.id, "seen": None, "points": 0, "residual_m": [0.0, 0.0, 0.0], "distance_m": 0.0,
                                "skipped": "under the moved object"})
                continue
        m = measure_moved(forecast_scene, o.id, obs)
        dist = float(np.linalg.norm(m["residual"])) if m["ok"] else 0.0
        entry = {"object": o.id, "seen": m["ok"], "points": m["points"], "residual_m": m["residual"], "distance_m": dist}
        if o.id == moved_id:
            entry["moved"] = True
        elif dist <= 2 * opt.replan_threshold_m or float(np.linalg.norm(m["residual"][:2])) <= 2 * opt.replan_threshold_m:
            # an object the step did not move is judged moved only when it left its place in x,y by twice the
            # threshold: what the moved object now hides of it biases its match by a centimetre or two
            entry["distance_m"] = 0.0
            entry["unmoved_residual_m"] = dist
            dist = 0.0
        if m["ok"] and (o.id == moved_id or dist > opt.replan_threshold_m):
            scene = scene.transform(o.id, _T_translate(m["residual"]))
            entry["applied"] = True
        objects.append(entry)
    mine = next(e for e in objects if e["object"] == moved_id)
    return scene, {"objects": objects, "forecast_error_cm": 100.0 * mine["distance_m"] if mine["seen"] else None}


def _measure_left_supports(scene: Scene, moved_id: str, left: np.ndarray, obs: Observation) -> tuple[Scene, list[dict]]:
    """The supports of the objects the moved object stood on or in, measured again: their
    points outside its old footprint (``left``, its points before the step) and, inside it,
    what the new observation shows of them (``_observed_points``). Under the object they were
    never seen, so a coaster with a soap on it read as a ring (a container, or neither) and
    the next step found no room on it. A support is replaced only where the new points say
    something (``evidence == "geometry"``)."""
    from fgs_core.geometry.polygons import convex_hull_2d, points_in_polygon
    from fgs_core.geometry.supports import estimate_supports

    if len(left) < 3:
        return scene, []
    foot = np.asarray(convex_hull_2d(left[:, :2]), float)
    if len(foot) < 3:
        return scene, []
    centre = foot.mean(axis=0)
    grown = foot + 0.005 * (foot - centre) / np.maximum(np.linalg.norm(foot - centre, axis=1, keepdims=True), 1e-9)
    out = []
    for o in scene.objects:
        pts = np.asarray(o.points, float)
        if o.id == moved_id or len(pts) < 3:
            continue
        hull = np.asarray(convex_hull_2d(pts[:, :2]), float)
        if len(hull) < 3 or not bool(points_in_polygon(centre.reshape(1, 2), hull)[0]):
            continue  # the object did not stand on or in this one
        seen = _observed_points(obs, o.label, pts.mean(axis=0), 0.05 + float(np.ptp(pts[:, :2], axis=0).max()))
        if len(seen):
            seen = seen[points_in_polygon(seen[:, :2], grown)]
        entry = {"object": o.id, "seen_in_footprint": int(len(seen)), "before": [s.kind for s in o.supports]}
        if len(seen) >= 20:
            kept = pts[~points_in_polygon(pts[:, :2], grown)]
            est = estimate_supports(np.vstack([kept, seen]), scene.table_height)
            entry["after"], entry["reason"] = [s.kind for s in est.supports], est.reason
            if est.evidence == "geometry":
                scene = scene.with_supports(o.id, est.supports, est.evidence)
                entry["applied"] = True
        out.append(entry)
    return scene, out


def _psnr(a: np.ndarray, b: np.ndarray, mask: np.ndarray) -> float | None:
    if not mask.any():
        return None
    d = (a[mask].astype(float) - b[mask].astype(float)) / 255.0
    mse = float(np.mean(d * d))
    return float("inf") if mse == 0 else float(10.0 * np.log10(1.0 / mse))


def _rebuild_record(c, obs: Observation, updated: Scene, moved_id: str) -> dict:
    """A full rebuild of the scene from ``obs`` beside the update (``sequence.compare_rebuild``):
    its time, where it puts the moved object against the updated scene, and the PSNR of each
    scene's rendering against the re-observed images, over the pixels both renderings cover."""
    t0 = time.perf_counter()
    feats = [c.features.extract(f) for f in obs.frames] if c.features is not None else None
    rebuilt = c.representation.build(obs, feats)
    dt = time.perf_counter() - t0
    label = updated.object(moved_id).label
    same = [o for o in rebuilt.objects if o.label == label]
    mine = updated.object(moved_id).centroid
    gap = min((float(np.linalg.norm(o.centroid - mine)) for o in same), default=None)
    views = []
    for f in obs.frames:
        try:
            ru, rr = updated.render(f.camera), rebuilt.render(f.camera)
        except NotImplementedError:
            break
        both = (ru.depth > 0) & (rr.depth > 0)
        views.append({"camera": f.camera.name, "psnr_updated_db": _psnr(ru.rgb, f.rgb, both), "psnr_rebuilt_db": _psnr(rr.rgb, f.rgb, both),
                      "pixels": int(both.sum())})
    return {"seconds": dt, "centroid_gap_cm": None if gap is None else 100.0 * gap, "views": views}
