"""detector=geometric on synthetic frames without masks: the conformance suite, objects found
once each, touching objects kept apart, a 1280x720 view, missing depth, a fixture at the
workspace's edge, a centimetre of calibration error, and its clear errors."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from fgs_core.errors import ConfigError, DetectionError
from fgs_core.testing import DetectorSuite
from fgs_core.testing.frames import Shape, default_shapes, make_observation, true_instances
from fgs_core.testing.scenes import look_at_camera
from fgs_core.types import UNNAMED_PREFIX, Observation
from fgs_detectors.evaluation import match_shapes
from fgs_detectors.geometric import GeometricDetector


def _match(seg, truth, n_shapes):
    """Per shape, the instances whose mask pixels it covers for the most part."""
    return dict(enumerate(match_shapes(seg.instances, truth, n_shapes)[0]))


def _iou(inst, shape: Shape) -> float:
    inside = shape.contains(np.asarray(inst.points), tol=0.006)
    return float(inside.mean())


class TestGeometricConformance(DetectorSuite):
    @pytest.fixture
    def component(self):
        return GeometricDetector()


def test_finds_each_object_once_with_its_surface():
    obs, truth = make_observation(with_detections=False)
    seg = GeometricDetector().segment(obs)
    found = _match(seg, truth, 3)
    assert all(len(v) == 1 for v in found.values()), found
    assert len(seg.instances) == 3
    for i, s in enumerate(default_shapes()):
        assert _iou(seg.instances[found[i][0]], s) > 0.95
    # the table plane is found (z = 0, normal up)
    assert abs(float(seg.table_point[2])) < 0.003 and seg.table_normal[2] > 0.999


def test_unnamed_instances_are_numbered_and_share_an_id_across_views():
    obs, _ = make_observation(with_detections=False)
    out = GeometricDetector().detect(obs, ["apple"])
    labels = {d.label for f in out.frames for d in f.detections}
    assert labels == {f"{UNNAMED_PREFIX}{k}" for k in range(3)}
    by_id = {}
    for f in out.frames:
        for d in f.detections:
            by_id.setdefault(d.instance_id, set()).add(d.label)
    assert all(len(v) == 1 for v in by_id.values())


def test_touching_objects_of_different_colours_come_out_apart():
    shapes = [
        Shape("box", "sponge", (0.5, -0.045, 0.015), (0.09, 0.09, 0.03), (0.95, 0.85, 0.2)),
        Shape("box", "block", (0.5, 0.046, 0.025), (0.09, 0.09, 0.05), (0.2, 0.35, 0.85)),  # 1 mm gap
        Shape("sphere", "apple", (0.5, -0.13, 0.04), (0.04,), (0.85, 0.1, 0.1)),  # against the sponge
    ]
    obs, truth = make_observation(shapes, with_detections=False)
    seg = GeometricDetector().segment(obs)
    found = _match(seg, truth, 3)
    assert all(len(v) == 1 for v in found.values()), found


def test_a_two_colour_object_stays_one():
    # a sponge: a yellow body under a green scouring layer of the same footprint
    shapes = [
        Shape("box", "sponge", (0.5, 0.0, 0.011), (0.1, 0.07, 0.022), (0.98, 0.85, 0.2)),
        Shape("box", "sponge", (0.5, 0.0, 0.026), (0.1, 0.07, 0.008), (0.1, 0.55, 0.2)),
    ]
    obs, _ = make_observation(shapes, with_detections=False)
    seg = GeometricDetector().segment(obs)
    assert len(seg.instances) == 1


def test_one_hd_camera_with_missing_depth():
    cam = look_at_camera("hd", [0.5, -0.55, 0.55], [0.5, 0.0, 0.02], width=1280, height=720, fov_deg=60)
    obs, truth = make_observation(cameras=[cam], depth_noise=0.002, dropout=0.2, with_detections=False)
    seg = GeometricDetector().segment(obs)
    found = _match(seg, truth, 3)
    assert all(len(v) == 1 for v in found.values()), found
    m = seg.instances[found[0][0]].masks[0]
    assert m.shape == (720, 1280)
    # pixels without depth inside the apple's silhouette are filled
    assert (m & (truth[0] == 0)).sum() > 0.9 * (truth[0] == 0).sum()


def test_a_centimetre_of_calibration_error_in_one_view():
    obs, truth = make_observation(with_detections=False)
    T = obs.frames[1].camera.T_world_cam.copy()
    T[:3, 3] += [0.01, 0.0, 0.0]
    frames = list(obs.frames)
    frames[1] = dataclasses.replace(frames[1], camera=dataclasses.replace(frames[1].camera, T_world_cam=T))
    seg = GeometricDetector().segment(dataclasses.replace(obs, frames=tuple(frames)))
    found = _match(seg, truth, 3)
    assert all(len(v) == 1 for v in found.values()), found


def test_a_fixture_at_the_workspace_edge_is_not_an_object():
    # a tall post crossing the workspace's near side (x 0.15) and going on 15 cm past it (a
    # robot mount, a wall)
    shapes = default_shapes() + [Shape("box", "post", (0.1, 0.25, 0.15), (0.2, 0.1, 0.3), (0.5, 0.5, 0.5))]
    obs, truth = make_observation(shapes, with_detections=False)
    seg = GeometricDetector().segment(obs)
    found = _match(seg, truth, 4)
    assert found[3] == [] and all(len(found[i]) == 1 for i in range(3)), found


def test_an_object_across_the_workspace_edge_is_kept():
    # a mug-sized box standing across the near side (x 0.15), 4 cm of it outside: the workspace
    # ends there, the object does not go on past it as a fixture would
    shapes = default_shapes() + [Shape("box", "block", (0.16, -0.3, 0.04), (0.1, 0.08, 0.08), (0.9, 0.5, 0.1))]
    obs, truth = make_observation(shapes, with_detections=False)
    found = _match(GeometricDetector().segment(obs), truth, 4)
    assert all(len(found[i]) == 1 for i in range(4)), found
    # with a reach shorter than its overhang it is taken for a fixture, as before
    found = _match(GeometricDetector(fixture_reach=0.02).segment(obs), truth, 4)
    assert found[3] == [] and all(len(found[i]) == 1 for i in range(3)), found


def test_a_wrong_table_height_is_only_a_prior_and_no_points_is_a_clear_error():
    obs, truth = make_observation(with_detections=False)
    raised = dataclasses.replace(obs, table_height=0.3)  # 30 cm off: the table is found where it is
    seg = GeometricDetector().segment(raised)
    assert abs(seg.table_height) < 0.003
    found = _match(seg, truth, 3)
    assert all(len(v) == 1 for v in found.values()), found
    away = np.array([5.0, 5.0, 0.0])  # beside the table, still above it: no depth point falls inside
    far = dataclasses.replace(obs.workspace, lower=obs.workspace.lower + away, upper=obs.workspace.upper + away)
    with pytest.raises(DetectionError, match="depth points inside the workspace"):
        GeometricDetector().segment(dataclasses.replace(obs, workspace=far))


def test_bad_options_are_refused():
    with pytest.raises(ConfigError, match="voxel_size"):
        GeometricDetector(voxel_size=0)
    with pytest.raises(ConfigError, match="table_margin"):
        GeometricDetector(table_margin=0.02, max_table_margin=0.01)


class _FixedLabeller:
    """Names the instance nearest each given point; the rest stay unnamed."""

    def __init__(self, names):
        self.names = names

    def label(self, obs, instances, vocabulary):
        out = []
        for inst in instances:
            c = np.asarray(inst.points).mean(axis=0)
            best = min(self.names, key=lambda kv: np.linalg.norm(c[:2] - np.asarray(kv[1])))
            close = np.linalg.norm(c[:2] - np.asarray(best[1])) < 0.05
            out.append({best[0]: 0.9} if close else {})
        return out


def test_a_labeller_names_the_instances():
    obs, _ = make_observation(with_detections=False)
    det = GeometricDetector(labeller=_FixedLabeller([("apple", (0.42, -0.12))]))
    out = det.detect(obs, ["apple", "bowl"])
    labels = sorted({d.label for f in out.frames for d in f.detections})
    # the apple is instance 0 (smallest x); the others keep their instance's number
    assert labels == ["apple", f"{UNNAMED_PREFIX}1", f"{UNNAMED_PREFIX}2"]
    conf = {d.label: d.confidence for f in out.frames for d in f.detections}
    assert conf["apple"] == pytest.approx(0.9) and conf[f"{UNNAMED_PREFIX}1"] == pytest.approx(0.5)


def test_true_instances_helper_matches_the_shapes():
    obs, truth = make_observation(with_detections=False)
    inst = true_instances(obs, truth)
    assert len(inst) == 3 and all(isinstance(i.masks, tuple) for i in inst)
    assert isinstance(obs, Observation)


def _instance(i, xy_lo, xy_hi, n=200, seed=0):
    from fgs_core.types import ObjectInstance

    rng = np.random.default_rng(seed + i)
    pts = np.column_stack([rng.uniform(xy_lo[0], xy_hi[0], n), rng.uniform(xy_lo[1], xy_hi[1], n), rng.uniform(0.0, 0.05, n)])
    m = np.zeros((4, 4), bool)
    m[i % 4, i % 4] = True
    return ObjectInstance(id=i, masks=(m,), points=pts, colors=np.full((n, 3), 0.5))


def test_pieces_given_one_name_merge_when_one_lies_within_the_other():
    from fgs_detectors.geometric import merge_named_fragments

    box = _instance(0, (0.4, -0.1), (0.66, 0.1), n=600)
    wall = _instance(1, (0.41, -0.1), (0.43, 0.1), n=100)  # a front wall inside the box's footprint
    other = _instance(2, (0.7, -0.1), (0.8, 0.0))  # another box beside it
    out, labels = merge_named_fragments([box, wall, other], [("box", 0.8), ("box", 0.9), ("box", 0.7)])
    assert [i.id for i in out] == [0, 2] and labels == [("box", 0.9), ("box", 0.7)]
    assert len(out[0].points) == 700 and out[0].masks[0].sum() == 2
    # unnamed pieces stay apart whatever their shape
    out, _ = merge_named_fragments([box, wall], [("object_0", 0.5), ("object_0", 0.5)])
    assert len(out) == 2


def test_two_objects_of_one_colour_and_different_heights_side_by_side_come_apart():
    # a 9 cm and a 5.5 cm block of the same yellow, touching: colour cannot part them, the step
    # between their tops does (height_split); without it they are one instance
    yellow = (0.9, 0.8, 0.1)
    shapes = default_shapes() + [
        Shape("box", "tall", (0.32, 0.22, 0.045), (0.06, 0.06, 0.09), yellow),
        Shape("box", "short", (0.38, 0.22, 0.0275), (0.06, 0.06, 0.055), yellow),
    ]
    obs, truth = make_observation(shapes, with_detections=False)
    found = _match(GeometricDetector().segment(obs), truth, 5)
    assert all(len(found[i]) == 1 for i in range(5)), found
    merged = _match(GeometricDetector(height_split=False).segment(obs), truth, 5)
    assert not all(len(merged[i]) == 1 for i in range(5)), merged


def test_a_box_standing_on_a_wider_box_of_another_colour_stays_apart():
    # a 7 cm red box on a 4 cm wider blue one (a jar on a tin): within its footprint, but it starts at
    # the other's top and rises far above it, so it is no label or layer of it (stack_height).
    # The crease where they meet is taken as unseen (concave_min raised), as depth noise hides
    # it on sim_clutter; the height split is off, so the stack rule alone decides
    shapes = default_shapes() + [
        Shape("box", "tin", (0.34, 0.22, 0.02), (0.14, 0.14, 0.04), (0.15, 0.3, 0.8)),
        Shape("box", "jar", (0.34, 0.22, 0.075), (0.05, 0.05, 0.07), (0.8, 0.15, 0.15)),
    ]
    obs, truth = make_observation(shapes, with_detections=False)
    no_crease = {"concave_min": 10.0, "height_split": False}
    found = _match(GeometricDetector(**no_crease).segment(obs), truth, 5)
    assert all(len(found[i]) == 1 for i in range(5)), found
    joined = _match(GeometricDetector(stack_height=0, **no_crease).segment(obs), truth, 5)
    assert not all(len(joined[i]) == 1 for i in range(5)), joined
