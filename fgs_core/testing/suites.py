"""The conformance suites, one per component kind (see ``fgs_core.testing``)."""

from __future__ import annotations

import numpy as np
import pytest

from fgs_core import interfaces
from fgs_core.config import RobotConfig
from fgs_core.errors import GroundingError
from fgs_core.testing import scenes
from fgs_core.testing.frames import make_observation, true_instances
from fgs_core.types import UNNAMED_PREFIX, Candidate, FeatureMap, Forecast, Observation, Outcome, Plan, RGBDFrame, RobotState, Scene, Score, TaskSpec


def _is_rigid(T: np.ndarray, tol: float = 1e-6) -> bool:
    T = np.asarray(T, dtype=float)
    R = T[:3, :3]
    return T.shape == (4, 4) and np.allclose(T[3], [0, 0, 0, 1]) and np.allclose(R @ R.T, np.eye(3), atol=tol) and abs(np.linalg.det(R) - 1) < tol


class _SceneFixtures:
    @pytest.fixture
    def scene(self) -> Scene:
        return scenes.make_tabletop_scene()

    @pytest.fixture
    def task(self, scene) -> TaskSpec:
        return scenes.apple_in_bowl_task(scene)


class SamplerSuite(_SceneFixtures):
    """A sampler returns ``n`` rigid yaw-plus-translation candidates of the task's object,
    determined by the rng alone."""

    n = 16

    def test_implements_protocol(self, component):
        assert isinstance(component, interfaces.Sampler)

    def test_returns_n_candidates_of_the_task_object(self, component, scene, task):
        cands = component.sample(scene, task, self.n, np.random.default_rng(0))
        assert len(cands) == self.n
        assert all(isinstance(c, Candidate) and c.object_id == task.object_id for c in cands)

    def test_transforms_are_rigid_and_keep_the_vertical(self, component, scene, task):
        for c in component.sample(scene, task, self.n, np.random.default_rng(1)):
            assert _is_rigid(c.T), c.T
            assert abs(c.T[2, 2] - 1.0) < 1e-6, "rotations must be about the vertical axis"

    def test_same_seed_same_candidates(self, component, scene, task):
        a = component.sample(scene, task, self.n, np.random.default_rng(7))
        b = component.sample(scene, task, self.n, np.random.default_rng(7))
        assert all(np.allclose(x.T, y.T) for x, y in zip(a, b))

    def test_different_seed_different_candidates(self, component, scene, task):
        a = component.sample(scene, task, self.n, np.random.default_rng(1))
        b = component.sample(scene, task, self.n, np.random.default_rng(2))
        if getattr(component, "deterministic", False):
            pytest.skip("a deterministic sampler (grid) ignores the seed")
        assert not all(np.allclose(x.T, y.T) for x, y in zip(a, b))


class ScorerSuite(_SceneFixtures):
    """A scorer returns one finite-or-inf ``Score`` per candidate, in the candidates' order."""

    def _candidates(self, scene, task, n=12):
        rng = np.random.default_rng(3)
        ref = scene.object(task.reference_id) if task.reference_id else None
        obj = scene.object(task.object_id)
        target = ref.centroid if ref is not None else obj.centroid
        out = []
        for k in range(n):
            T = np.eye(4)
            yaw = rng.uniform(-np.pi, np.pi)
            T[:2, :2] = [[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]]
            c = obj.centroid
            dest = target + np.r_[rng.uniform(-0.15, 0.15, 2), 0.0]
            T[:3, 3] = dest - T[:3, :3] @ c
            T[2, 3] = 0.01
            out.append(Candidate(object_id=task.object_id, T=T, provenance={"k": k}))
        return out

    def test_implements_protocol(self, component):
        assert isinstance(component, interfaces.Scorer)

    def test_one_score_per_candidate_in_order(self, component, scene, task):
        cands = self._candidates(scene, task)
        fwd = component.score(scene, task, cands)
        rev = component.score(scene, task, cands[::-1])
        assert len(fwd) == len(cands) and all(isinstance(s, Score) for s in fwd)
        assert [s.total for s in fwd] == pytest.approx([s.total for s in rev[::-1]])

    def test_terms_are_named_and_stable(self, component, scene, task):
        scores = component.score(scene, task, self._candidates(scene, task))
        names = {tuple(sorted(s.terms)) for s in scores}
        assert len(names) == 1 and len(next(iter(names))) >= 1

    def test_no_nan_scores(self, component, scene, task):
        for s in component.score(scene, task, self._candidates(scene, task)):
            assert not np.isnan(s.total)
            assert s.feasible or s.reason, "an infeasible score must say why"

    def test_empty_batch(self, component, scene, task):
        assert component.score(scene, task, []) == []


class GrounderSuite(_SceneFixtures):
    """A grounder returns a TaskSpec over the scene's ids, and raises GroundingError for an
    object the scene does not have."""

    instruction = "put the apple in the bowl"
    expected_object = "apple_0"
    expected_reference = "bowl_0"
    missing_instruction = "put the banana in the bowl"

    def test_implements_protocol(self, component):
        assert isinstance(component, interfaces.Grounder)

    def test_grounds_the_instruction(self, component, scene):
        spec = component.ground(self.instruction, scene)
        assert isinstance(spec, TaskSpec)
        assert spec.object_id == self.expected_object
        assert self.expected_reference in spec.reference_ids
        ids = {o.id for o in scene.objects}
        assert spec.relations and all(r.subject in ids and (r.reference is None or r.reference in ids) for r in spec.relations)

    def test_missing_object_raises_grounding_error(self, component, scene):
        with pytest.raises(GroundingError):
            component.ground(self.missing_instruction, scene)

    def test_empty_instruction_raises_grounding_error(self, component, scene):
        with pytest.raises(GroundingError):
            component.ground("   ", scene)


class PlannerSuite(_SceneFixtures):
    """A planner returns a ``Plan`` whose status is a known string: ``ok`` with timed segments
    for a reachable candidate, a failure status (not an exception) for an unreachable one."""

    @pytest.fixture
    def robot(self) -> RobotConfig:
        return RobotConfig()

    @pytest.fixture
    def robot_state(self, robot) -> RobotState:
        return RobotState(joint_names=tuple(robot.arm_joints), positions=np.asarray(robot.home, dtype=float))

    @pytest.fixture
    def reachable_candidate(self, scene, task) -> Candidate:
        from fgs_core.testing.scenes import over_reference

        return over_reference(scene, task)

    @pytest.fixture
    def unreachable_candidate(self, task) -> Candidate:
        T = np.eye(4)
        T[:3, 3] = [4.0, 0.0, 0.0]
        return Candidate(object_id=task.object_id, T=T)

    def test_implements_protocol(self, component):
        assert isinstance(component, interfaces.Planner)

    def test_reachable_candidate_plans(self, component, scene, task, reachable_candidate, robot_state):
        plan = component.plan(scene, task, reachable_candidate, robot_state)
        assert isinstance(plan, Plan) and plan.status == "ok", plan.diagnostics
        assert plan.segments
        for seg in plan.segments:
            t = np.asarray(seg.trajectory.times)
            assert np.all(np.diff(t) > 0)
            assert seg.trajectory.positions.shape == (len(t), len(seg.trajectory.joint_names))
        assert plan.grasp_pose is not None and plan.place_pose is not None

    def test_unreachable_candidate_is_a_status(self, component, scene, task, unreachable_candidate, robot_state):
        plan = component.plan(scene, task, unreachable_candidate, robot_state)
        assert isinstance(plan, Plan) and plan.status != "ok"


class RepresentationSuite:
    """A representation builds a Scene whose objects index its primitives, and whose
    ``transform`` returns a new scene moving only that object. Needs an ``observation``
    fixture (and optionally ``features``)."""

    @pytest.fixture
    def features(self):
        return None

    @pytest.fixture
    def built(self, component, observation, features) -> Scene:
        return component.build(observation, features)

    def test_implements_protocol(self, component):
        assert isinstance(component, interfaces.Representation)

    def test_builds_objects(self, built):
        assert isinstance(built, Scene) and len(built.objects) >= 1
        for o in built.objects:
            assert len(o.points) == len(o.colors) == len(o.indices) > 0
            assert o.points.shape[1] == 3

    def test_transform_moves_only_that_object(self, built):
        obj = built.objects[0]
        before = {o.id: np.array(o.points, copy=True) for o in built.objects}
        T = np.eye(4)
        T[:3, 3] = [0.05, -0.02, 0.01]
        moved = built.transform(obj.id, T)
        assert np.allclose(moved.object(obj.id).points, obj.points + T[:3, 3], atol=1e-5)
        for o in built.objects:  # the original is untouched
            assert np.array_equal(o.points, before[o.id])
        for o in moved.objects:
            if o.id != obj.id:
                assert np.allclose(o.points, before[o.id])

    def test_support_surfaces_are_well_formed_and_move_with_their_object(self, built):
        for o in built.objects:
            assert o.support_evidence in ("geometry", "unknown"), (o.id, o.support_evidence)
            for s in o.supports:
                assert s.kind in ("container", "flat") and s.polygon.ndim == 2 and s.polygon.shape[1] == 2
                assert np.isfinite(s.height) and s.wall_height >= 0.0
        obj = next((o for o in built.objects if o.supports), built.objects[0])
        T = np.eye(4)
        T[:3, 3] = [0.05, -0.02, 0.01]
        moved = built.transform(obj.id, T).object(obj.id)
        assert moved.support_evidence == obj.support_evidence and len(moved.supports) == len(obj.supports)
        for a, b in zip(obj.supports, moved.supports):  # (a representation may re-order the polygon's vertices)
            assert np.allclose(b.polygon.min(axis=0), a.polygon.min(axis=0) + T[:2, 3], atol=1e-6)
            assert np.allclose(b.polygon.max(axis=0), a.polygon.max(axis=0) + T[:2, 3], atol=1e-6)
            assert b.kind == a.kind and abs(b.height - a.height - T[2, 3]) < 1e-6

    def test_render_shapes(self, built, observation):
        cam = observation.frames[0].camera
        r = built.render(cam)
        assert r.rgb.shape == (cam.height, cam.width, 3) and r.rgb.dtype == np.uint8
        assert r.depth.shape == (cam.height, cam.width)
        assert r.instance.shape == (cam.height, cam.width)

    def test_export(self, built, tmp_path):
        path = tmp_path / "scene.ply"
        built.export(str(path))
        assert path.stat().st_size > 0


class FeaturesSuite:
    """A feature extractor gives (H,W,D) features and a vocabulary embedded in the same space.
    Needs a ``frame`` fixture."""

    def test_implements_protocol(self, component):
        assert isinstance(component, interfaces.FeatureExtractor)

    def test_feature_map_shapes(self, component, frame: RGBDFrame):
        fm = component.extract(frame)
        assert isinstance(fm, FeatureMap)
        h, w = frame.rgb.shape[:2]
        assert fm.features.shape[:2] == (h, w)
        assert fm.text_embeddings.shape == (len(fm.vocabulary), fm.features.shape[2])
        assert np.all(np.isfinite(fm.features))

    def test_does_not_modify_the_frame(self, component, frame: RGBDFrame):
        rgb, depth = frame.rgb.copy(), frame.depth.copy()
        component.extract(frame)
        assert np.array_equal(frame.rgb, rgb) and np.array_equal(frame.depth, depth, equal_nan=True)


class DetectorSuite:
    """A detector fills frames that came without masks: one (H,W) boolean mask per detection,
    labels from the vocabulary or ``object_<k>``, confidences in [0, 1], the rest of the
    observation unchanged. Needs an ``observation`` fixture (frames without detections, the
    default a synthetic tabletop of ``fgs_core.testing.frames``) and a ``vocabulary``."""

    @pytest.fixture
    def observation(self) -> Observation:
        return make_observation(with_detections=False)[0]

    @pytest.fixture
    def vocabulary(self) -> list[str]:
        return ["apple", "bowl", "sponge"]

    def test_implements_protocol(self, component):
        assert isinstance(component, interfaces.Detector)

    def test_fills_every_frame_with_valid_detections(self, component, observation, vocabulary):
        out = component.detect(observation, vocabulary)
        assert isinstance(out, Observation) and len(out.frames) == len(observation.frames)
        assert any(f.detections for f in out.frames), "found nothing in a scene of three objects"
        for f_in, f_out in zip(observation.frames, out.frames):
            assert f_out.camera == f_in.camera and f_out.rgb is f_in.rgb
            for d in f_out.detections:
                m = np.asarray(d.mask)
                assert m.shape == f_in.depth.shape and m.dtype == bool and m.any()
                assert 0.0 <= float(d.confidence) <= 1.0
                assert d.label in vocabulary or d.label.startswith(UNNAMED_PREFIX), d.label

    def test_does_not_modify_the_observation(self, component, observation, vocabulary):
        before = [(f.rgb.copy(), f.depth.copy(), tuple(f.detections)) for f in observation.frames]
        component.detect(observation, vocabulary)
        for f, (rgb, depth, dets) in zip(observation.frames, before):
            assert np.array_equal(f.rgb, rgb) and np.array_equal(f.depth, depth, equal_nan=True)
            assert tuple(f.detections) == dets

    def test_associated_instances_are_one_per_frame(self, component, observation, vocabulary):
        out = component.detect(observation, vocabulary)
        for f in out.frames:
            ids = [d.instance_id for d in f.detections if d.instance_id >= 0]
            assert len(ids) == len(set(ids)), "an instance id appears twice in one frame"


class LabellerSuite:
    """A labeller gives one {label: score} per instance, labels from the vocabulary, scores in
    [0, 1]. Needs ``observation``, ``instances`` and ``vocabulary`` fixtures; the defaults are
    the geometric segmentation of a synthetic tabletop."""

    @pytest.fixture
    def observation(self) -> Observation:
        return make_observation(with_detections=False)[0]

    @pytest.fixture
    def instances(self, observation):
        return true_instances(observation)

    @pytest.fixture
    def vocabulary(self) -> list[str]:
        return ["apple", "bowl", "sponge"]

    def test_implements_protocol(self, component):
        assert isinstance(component, interfaces.Labeller)

    def test_one_mapping_per_instance(self, component, observation, instances, vocabulary):
        names = component.label(observation, instances, vocabulary)
        assert len(names) == len(instances)
        for scores in names:
            assert all(lab in vocabulary for lab in scores), scores
            assert all(0.0 <= float(v) <= 1.0 for v in scores.values()), scores


class SelectorSuite:
    """A selector picks a feasible candidate index (or None when none is feasible)."""

    @pytest.fixture
    def context(self):
        return {}

    def _forecast(self, feasible=(True, True, False, True)):
        cands = [Candidate(object_id="a", T=np.eye(4), provenance={"k": i}) for i in range(len(feasible))]
        scores = [Score(total=float(t), feasible=f, reason="" if f else "collision") for t, f in zip([3.0, 1.0, 0.5, 2.0], feasible)]
        return Forecast.rank(cands, scores)

    def test_implements_protocol(self, component):
        assert isinstance(component, interfaces.Selector)

    def test_selects_a_feasible_candidate(self, component, context):
        fc = self._forecast()
        idx = component.select(fc, context)
        assert idx is not None and fc.scores[idx].feasible

    def test_none_when_nothing_is_feasible(self, component, context):
        fc = self._forecast(feasible=(False, False, False, False))
        assert component.select(fc, context) is None


class EnvSuite:
    """An env resets deterministically by seed, gives calibrated frames, refuses a failed plan."""

    seed = 0

    def test_implements_protocol(self, component):
        assert isinstance(component, interfaces.Env)

    def test_reset_is_deterministic(self, component):
        a = component.reset(self.seed)
        b = component.reset(self.seed)
        assert isinstance(a, Observation) and len(a.frames) >= 1
        for fa, fb in zip(a.frames, b.frames):
            assert np.array_equal(fa.rgb, fb.rgb)
            assert np.array_equal(fa.depth, fb.depth, equal_nan=True)

    def test_frames_are_calibrated(self, component):
        obs = component.reset(self.seed)
        for f in obs.frames:
            R = f.camera.T_world_cam[:3, :3]
            assert np.allclose(R @ R.T, np.eye(3), atol=1e-6)
            assert f.rgb.shape == (f.camera.height, f.camera.width, 3)
            assert f.depth.shape == (f.camera.height, f.camera.width)

    def test_instruction_is_text(self, component):
        assert isinstance(component.instruction(self.seed), str) and component.instruction(self.seed).strip()

    def test_refuses_a_failed_plan(self, component):
        component.reset(self.seed)
        with pytest.raises(Exception):  # noqa: B017 - the contract is that it refuses; the error type is the env's own
            component.execute(Plan(status="no_ik"))

    def test_evaluate_returns_an_outcome(self, component):
        component.reset(self.seed)
        out = component.evaluate(None)
        assert isinstance(out, Outcome)


__all__ = [
    "SamplerSuite",
    "ScorerSuite",
    "GrounderSuite",
    "PlannerSuite",
    "RepresentationSuite",
    "FeaturesSuite",
    "SelectorSuite",
    "EnvSuite",
]
