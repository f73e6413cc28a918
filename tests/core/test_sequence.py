"""fgs_core.taskplan and fgs_core.app.sequence: plan checks, ordering, measuring a moved object."""

from __future__ import annotations

import numpy as np
import pytest

from fgs_core.app.sequence import buffer_task, measure_moved, order_goals
from fgs_core.errors import GroundingError
from fgs_core.taskplan import TaskPlan, check_plan, dependencies
from fgs_core.testing.scenes import WORKSPACE, _obj, box_points, look_at_camera
from fgs_core.types import Detection, Observation, Relation, RGBDFrame, Scene, SupportSurface, TaskSpec


def _on(obj, ref, kind="on"):
    return TaskSpec(instruction=f"put {obj} {kind} {ref}", object_id=obj, reference_ids=(ref,),
                    relations=(Relation(kind=kind, subject=obj, reference=ref),))


def _square(x, y, h):
    return np.array([[x - h, y - h], [x + h, y - h], [x + h, y + h], [x - h, y + h]])


def _scene(objects):
    rng = np.random.default_rng(0)
    out, off = [], 0
    for oid, center, size, sup in objects:
        pts = box_points(center, size, rng=rng)
        supports = [SupportSurface(polygon=_square(center[0], center[1], size[0] / 2), height=center[2] + size[2] / 2, kind="flat")] if sup else []
        out.append(_obj(oid, oid.split("_")[0], pts, [0.5, 0.5, 0.5], off, supports=supports))
        off += len(pts)
    return Scene(objects=out, background=None, workspace=WORKSPACE, table_height=0.0)


def test_contradictory_goals_and_cycles_are_refused():
    with pytest.raises(GroundingError, match="contradictory goals for apple"):
        check_plan(TaskPlan("x", (_on("apple", "bowl", "inside"), _on("apple", "tray"))))
    with pytest.raises(GroundingError, match=r"cycle \(a -> b -> a"):
        check_plan(TaskPlan("x", (_on("a", "b"), _on("b", "a"))))
    kept = check_plan(TaskPlan("x", (_on("a", "b"), _on("a", "b"), _on("c", "d"))))
    assert [g.object_id for g in kept.goals] == ["a", "c"] and "asked twice" in kept.notes[0]


def test_stack_is_built_bottom_up_whatever_the_stated_order():
    scene = _scene([("red_0", [0.4, 0.1, 0.025], [0.05] * 3, True), ("green_0", [0.4, -0.1, 0.025], [0.05] * 3, True),
                    ("blue_0", [0.55, 0.0, 0.025], [0.05] * 3, True)])
    goals = [_on("green_0", "red_0"), _on("red_0", "blue_0")]  # the top goal stated first
    assert dependencies(goals) == [(1, 0)]
    steps = order_goals(goals, [0, 1], scene)
    assert [s.goal for s in steps] == [1, 0] and "red_0 first" in steps[1].why


def test_a_blocker_moves_first_and_a_swap_gets_a_buffer():
    # the can stands on coaster B; the soap's goal is coaster B: the can's own goal comes first
    scene = _scene([("coasterA_0", [0.45, 0.15, 0.005], [0.11, 0.11, 0.01], True), ("coasterB_0", [0.45, -0.15, 0.005], [0.11, 0.11, 0.01], True),
                    ("can_0", [0.45, -0.15, 0.045], [0.05, 0.05, 0.07], False), ("soap_0", [0.3, 0.0, 0.015], [0.07, 0.05, 0.03], False)])
    steps = order_goals([_on("soap_0", "coasterB_0"), _on("can_0", "coasterA_0")], [0, 1], scene)
    assert [s.goal for s in steps] == [1, 0] and "stands where soap_0 must go" in steps[1].why
    # now the soap stands on coaster A as well: each blocks the other, one goes to a buffer spot
    scene = _scene([("coasterA_0", [0.45, 0.15, 0.005], [0.11, 0.11, 0.01], True), ("coasterB_0", [0.45, -0.15, 0.005], [0.11, 0.11, 0.01], True),
                    ("can_0", [0.45, -0.15, 0.045], [0.05, 0.05, 0.07], False), ("soap_0", [0.45, 0.15, 0.025], [0.07, 0.05, 0.03], False)])
    steps = order_goals([_on("soap_0", "coasterB_0"), _on("can_0", "coasterA_0")], [0, 1], scene)
    assert [s.goal for s in steps] == [None, 1, 0]
    buf = steps[0].task
    assert buf.object_id == "soap_0" and {r.kind for r in buf.relations} == {"away_from"}
    assert {"coasterA_0", "coasterB_0", "can_0"} <= set(buf.reference_ids) and "soap_0" not in buf.reference_ids


def test_a_blocker_without_a_goal_of_its_own_is_moved_to_a_buffer():
    scene = _scene([("coaster_0", [0.45, 0.0, 0.005], [0.11, 0.11, 0.01], True), ("cup_0", [0.45, 0.0, 0.045], [0.05, 0.05, 0.07], False),
                    ("soap_0", [0.3, 0.2, 0.015], [0.07, 0.05, 0.03], False), ("mug_0", [0.3, -0.2, 0.04], [0.05, 0.05, 0.08], False)])
    steps = order_goals([_on("soap_0", "coaster_0"), _on("mug_0", "soap_0")], [0, 1], scene)
    assert [(s.goal, s.task.object_id) for s in steps] == [(None, "cup_0"), (0, "soap_0"), (1, "mug_0")]


def test_buffer_task_avoids_each_reference_once():
    t = buffer_task("a", ["b", "c", "b", "a"], 0.05, "why")
    assert t.reference_ids == ("b", "c") and all(r.params["min_gap"] == 0.05 for r in t.relations)


def _frame_of(points: np.ndarray, label: str, cam) -> RGBDFrame:
    """A depth frame that sees ``points`` (z-buffered to pixels), their pixels a detection."""
    uv, z = cam.project(points)
    u, v = np.round(uv[:, 0]).astype(int), np.round(uv[:, 1]).astype(int)
    depth = np.zeros((cam.height, cam.width), np.float32)
    ok = (u >= 0) & (u < cam.width) & (v >= 0) & (v < cam.height) & (z > 0)
    for uu, vv, zz in zip(u[ok], v[ok], z[ok]):
        if depth[vv, uu] == 0 or zz < depth[vv, uu]:
            depth[vv, uu] = zz
    return RGBDFrame(rgb=np.zeros((cam.height, cam.width, 3), np.uint8), depth=depth, camera=cam,
                     detections=(Detection(mask=depth > 0, label=label),))


def test_measure_moved_finds_the_residual_of_a_shifted_object():
    scene = _scene([("soap_0", [0.45, 0.0, 0.015], [0.07, 0.05, 0.03], False)])
    true_shift = np.array([0.025, -0.012, 0.0])
    dense = box_points([0.45 + true_shift[0], true_shift[1], 0.015], [0.07, 0.05, 0.03], n=20000, rng=np.random.default_rng(5))
    cams = [look_at_camera("a", [0.1, 0.3, 0.5], [0.45, 0.0, 0.0], width=320, height=240),
            look_at_camera("b", [0.8, -0.3, 0.5], [0.45, 0.0, 0.0], width=320, height=240)]
    obs = Observation(frames=tuple(_frame_of(dense, "soap", c) for c in cams), robot=None, workspace=WORKSPACE)
    m = measure_moved(scene, "soap_0", obs)
    assert m["ok"] and m["points"] > 100
    assert np.linalg.norm(np.asarray(m["residual"]) - true_shift) < 0.004
    # not seen (another label): no residual, and it says so
    assert measure_moved(scene, "soap_0", Observation(frames=(_frame_of(dense, "can", cams[0]),), robot=None, workspace=WORKSPACE))["ok"] is False


def test_measure_moved_finds_a_block_that_fell_off_its_support():
    # the scene has the 5 cm block on another (centre 7.5 cm up); it was nudged off and lies on the table
    scene = _scene([("block_0", [0.45, 0.0, 0.075], [0.05, 0.05, 0.05], False)])
    true_shift = np.array([0.06, 0.008, -0.05])
    dense = box_points([0.45 + true_shift[0], true_shift[1], 0.025], [0.05, 0.05, 0.05], n=20000, rng=np.random.default_rng(5))
    cams = [look_at_camera("a", [0.1, 0.3, 0.5], [0.45, 0.0, 0.0], width=320, height=240),
            look_at_camera("b", [0.8, -0.3, 0.5], [0.45, 0.0, 0.0], width=320, height=240)]
    obs = Observation(frames=tuple(_frame_of(dense, "block", c) for c in cams), robot=None, workspace=WORKSPACE)
    m = measure_moved(scene, "block_0", obs)
    assert m["ok"] and np.linalg.norm(np.asarray(m["residual"]) - true_shift) < 0.005, m["residual"]


# ------------------------------------------------------------------ the stages, with stand-in components


class _MovableScene(Scene):
    def transform(self, object_id, T):
        T = np.asarray(T, float)
        objs = []
        for o in self.objects:
            if o.id == object_id:
                pts = np.asarray(o.points) @ T[:3, :3].T + T[:3, 3]
                sup = tuple(SupportSurface(polygon=np.asarray(s.polygon) + T[:2, 3], height=s.height + T[2, 3], kind=s.kind) for s in o.supports)
                o = type(o)(id=o.id, label=o.label, points=pts, colors=o.colors, indices=o.indices, supports=sup)
            objs.append(o)
        return _MovableScene(objs, None, self.workspace, self.table_height)


class _Components:
    def __init__(self, fail_planning_for=()):
        from fgs_core.types import Candidate, Plan, Score

        self.fail = set(fail_planning_for)
        self.seen_positions: list[dict] = []
        outer = self

        class Sampler:
            def sample(self, scene, task, n, rng):
                ref = scene.object(task.reference_ids[0]) if task.reference_ids else None
                obj = scene.object(task.object_id)
                outer.seen_positions.append({o.id: o.centroid.round(3).tolist() for o in scene.objects})
                T = np.eye(4)
                if ref is not None and task.relations[0].kind == "on":
                    T[:3, 3] = [*(ref.centroid[:2] - obj.centroid[:2]), ref.points[:, 2].max() - obj.points[:, 2].min()]
                else:
                    T[:3, 3] = [0.0, 0.25, 0.0]
                return [Candidate(task.object_id, T)]

        class Scorer:
            def score(self, scene, task, cands):
                return [Score(0.0) for _ in cands]

        class Selector:
            def select(self, forecast, context):
                return forecast.ranking[0]

        class Planner:
            def plan(self, scene, task, cand, robot):
                return Plan("collision" if task.object_id in outer.fail else "ok")

        class Env:
            def __init__(self):
                self.executed = 0

            def execute(self, plan):
                self.executed += 1
                return Observation(frames=(), robot=None, workspace=WORKSPACE)

            def evaluate_goals(self):
                from fgs_core.types import Outcome

                return Outcome(success=self.executed == 2, details={"goals_met": self.executed, "goals": []})

        self.sampler, self.scorer, self.selector, self.planner, self.env = Sampler(), Scorer(), Selector(), Planner(), Env()
        self.features = self.representation = None


class _Timer:
    def __init__(self):
        self.timings = {}

    def stage(self, name):
        import contextlib

        @contextlib.contextmanager
        def cm():
            yield {}
            self.timings[name] = self.timings.get(name, 0.0) + 0.0
        return cm()


def _tools():
    from fgs_core.app import pipeline as P
    from fgs_core.app.sequence import StageTools

    return StageTools(P._component_name, P._more_until_feasible, P._plan_down_the_ranking, P._why_no_candidate)


def _stack_scene():
    base = _scene([("red_0", [0.4, 0.1, 0.025], [0.05] * 3, True), ("green_0", [0.4, -0.1, 0.025], [0.05] * 3, True),
                   ("blue_0", [0.55, 0.0, 0.025], [0.05] * 3, True)])
    return _MovableScene(base.objects, None, base.workspace, 0.0)


def test_each_step_is_forecast_in_the_scene_the_steps_before_leave():
    from fgs_core.app.sequence import run_sequence
    from fgs_core.types import EpisodeResult

    comps = _Components()
    plan = TaskPlan("stack", (_on("green_0", "red_0"), _on("red_0", "blue_0")))
    result = EpisodeResult(task="t", seed=0, instruction="stack")
    run_sequence({"sequence": {"lookahead": 1}}, comps, plan, _stack_scene(), Observation(frames=(), robot=None, workspace=WORKSPACE),
                 result, _Timer(), {}, 0, _tools())
    seq = result.sequence
    assert [s["goal"] for s in seq["steps"]] == [1, 0] and seq["steps_run"] == 2
    # the second step (green onto red) saw red where the first step put it: on the blue block
    red_then = comps.seen_positions[1]["red_0"]
    assert abs(red_then[0] - 0.55) < 0.01 and abs(red_then[1]) < 0.01 and red_then[2] > 0.06
    assert result.outcome.success and result.failure_reason is None


def test_a_step_whose_planning_fails_stops_the_sequence_and_says_what_was_met():
    from fgs_core.app.sequence import run_sequence
    from fgs_core.types import EpisodeResult

    comps = _Components(fail_planning_for={"green_0"})
    plan = TaskPlan("stack", (_on("green_0", "red_0"), _on("red_0", "blue_0")))
    result = EpisodeResult(task="t", seed=0, instruction="stack")
    run_sequence({"sequence": {"lookahead": 1}}, comps, plan, _stack_scene(), Observation(frames=(), robot=None, workspace=WORKSPACE),
                 result, _Timer(), {}, 0, _tools())
    assert result.failure_reason == "planning" and result.sequence["stopped"] == {"step": 1, "reason": "planning"}
    assert comps.env.executed == 1 and result.sequence["goals_met"] == 1


def test_the_place_a_step_left_is_measured_again():
    """A coaster seen with a soap on it is a ring with the soap's edge on it (no flat top);
    after the soap has left, the new observation shows its top, and its support is measured
    again from it (the next step puts the can there)."""
    from fgs_core.app.sequence import _measure_left_supports
    from fgs_core.geometry.polygons import points_in_polygon

    rng = np.random.default_rng(1)
    coaster = box_points([0.5, 0.0, 0.005], [0.11, 0.11, 0.01], n=3000, rng=rng)
    soap_before = box_points([0.5, 0.0, 0.025], [0.07, 0.05, 0.03], n=800, rng=rng)
    under = points_in_polygon(coaster[:, :2], _square(0.5, 0.0, 0.03))
    strays = soap_before[soap_before[:, 2] > 0.035][:60]  # the soap's top, given to the coaster at its mask's edge
    ring = np.vstack([coaster[~under], strays])
    scene = _MovableScene([_obj("coaster_0", "coaster", ring, [0.8, 0.2, 0.2], 0),
                           _obj("soap_0", "soap", soap_before + [0.0, 0.3, 0.0], [0.9, 0.9, 0.9], len(ring))], None, WORKSPACE, 0.0)
    cams = [look_at_camera("a", [0.2, 0.3, 0.6], [0.5, 0.0, 0.0], width=320, height=240),
            look_at_camera("b", [0.8, -0.3, 0.6], [0.5, 0.0, 0.0], width=320, height=240)]
    dense = box_points([0.5, 0.0, 0.005], [0.11, 0.11, 0.01], n=20000, rng=rng)
    obs = Observation(frames=tuple(_frame_of(dense, "coaster", c) for c in cams), robot=None, workspace=WORKSPACE)
    updated, record = _measure_left_supports(scene, "soap_0", soap_before, obs)
    (entry,) = record
    assert entry["object"] == "coaster_0" and entry["before"] == [] and entry["after"] == ["flat"] and entry["applied"]
    (top,) = updated.object("coaster_0").supports
    assert abs(top.height - 0.01) < 0.003
    assert points_in_polygon(np.array([[0.5, 0.0], [0.53, 0.03]]), top.polygon).all()  # where the soap stood
    assert scene.object("coaster_0").supports == ()  # the scene before is unchanged
    # a step that left nothing (the soap stood on the table) measures nothing again
    assert _measure_left_supports(scene, "soap_0", soap_before + [0.0, 0.3, 0.0], obs) == (scene, [])


@pytest.mark.parametrize("person", [False, True])
def test_the_look_ahead_does_not_overrule_a_persons_pick(person):
    """With ``sequence.lookahead`` > 1 the step's candidate is the one that leaves the next step
    the most room, unless a person chose it (``AsksAPerson``): then the pick stands."""
    from fgs_core.app.sequence import Step, _select_sequence
    from fgs_core.types import Candidate, Forecast, Score

    scene = _stack_scene()

    def moved(x):
        T = np.eye(4)
        T[0, 3] = x
        return Candidate("green_0", T)

    cands = [moved(0.0), moved(0.05), moved(0.10)]
    forecast = Forecast.rank(cands, [Score(0.1), Score(0.2), Score(0.3)])

    class Sampler:
        def sample(self, scene, task, n, rng):
            return [moved(0.0)] * 3

    class Scorer:  # the next step has room only where the last candidate put the green block
        def score(self, scene, task, cands):
            far = scene.object("green_0").centroid[0] > 0.47
            return [Score(0.0, feasible=bool(far)) for _ in cands]

    class Selector:
        asks_a_person = person

        def select(self, forecast, context):
            return 0

    comps = type("C", (), {"selector": Selector(), "sampler": Sampler(), "scorer": Scorer()})()
    rest = [Step(goal=1, task=_on("red_0", "blue_0"), why="")]
    index, records = _select_sequence(comps, {}, scene, forecast, rest, 0, 0, 3, {})
    assert index == (0 if person else 2)
    assert (records == []) is person
