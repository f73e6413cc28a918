"""representation=pointcloud on real observations of the PyBullet world (env=sim): every task
object is found once, with its label, and its fused points overlap the object's true surface
(from the simulator's own segmentation and noise-free depth)."""

from __future__ import annotations

import importlib.resources

import numpy as np
import pytest

from fgs_core.testing.presets import preset
from fgs_pointcloud.evaluation import surface_iou, true_surfaces

pytestmark = pytest.mark.sim

pytest.importorskip("pybullet")
yaml = pytest.importorskip("yaml")


def _conf(*parts) -> dict:
    root = importlib.resources.files("fgs_conf")
    return yaml.safe_load(root.joinpath(*parts).read_text())


def _true_surfaces(env) -> dict[str, np.ndarray]:
    """Each object's visible surface in all observation cameras, noise-free (simulator truth)."""
    if not all(hasattr(env, a) for a in ("_render", "_objects", "_cameras")):
        pytest.skip("this version of env=sim does not expose its renderer for ground truth")
    return true_surfaces(env)


@pytest.fixture(scope="module", params=["apple_to_bowl", "cutter_to_box", "sponge_to_tray"])
def sim_case(request):
    from fgs_sim.env import SimEnv

    env = SimEnv(task=_conf("task", f"{request.param}.yaml"), robot=preset("robot", "ur5e"))
    obs = env.reset(0)
    truth = _true_surfaces(env)
    labels = {name: o.label for name, o in env._objects.items()}
    reference = env.task.target_reference if hasattr(env.task, "target_reference") else None
    yield request.param, obs, truth, labels, reference
    env.close()


def test_sim_objects_match_the_true_objects(sim_case):
    from fgs_pointcloud.builder import PointCloudRepresentation

    task, obs, truth, labels, _ = sim_case
    rep = PointCloudRepresentation(text_encoder="hash")
    scene = rep.build(obs)
    assert sorted(o.label for o in scene.objects) == sorted(labels[n] for n in truth), [o.id for o in scene.objects]
    for name, pts in truth.items():
        (obj,) = [o for o in scene.objects if o.label == labels[name]]
        iou, P, R = surface_iou(np.asarray(obj.points), pts)
        assert iou >= 0.9, f"{task}: {obj.id} IoU {iou:.2f} (precision {P:.2f}, recall {R:.2f})"


def test_sim_reference_objects_offer_their_surfaces(sim_case):
    from fgs_pointcloud.builder import PointCloudRepresentation

    task, obs, truth, labels, _ = sim_case
    scene = PointCloudRepresentation(text_encoder="hash").build(obs)
    ref_label = {"apple_to_bowl": "bowl", "cutter_to_box": "box", "sponge_to_tray": "tray"}[task]
    (ref,) = [o for o in scene.objects if o.label == ref_label]
    (surface,) = ref.supports
    assert surface.kind == "container" and surface.wall_height > 0.012
    assert abs(surface.height - scene.table_height) < 0.02
    # the interior polygon lies within the reference's footprint
    from fgs_pointcloud.geometry import convex_hull_2d, points_in_polygon

    hull = convex_hull_2d(np.asarray(ref.points)[:, :2])
    assert points_in_polygon(surface.polygon, hull).mean() > 0.9


@pytest.mark.parametrize(
    "task,obj,ref,lift",
    [("apple_to_bowl", "apple", "bowl", 0.05), ("cutter_to_box", "cutter", "box", 0.03), ("sponge_to_tray", "sponge", "tray", 0.03)],
)
def test_sim_object_resting_in_its_container_is_separated(task, obj, ref, lift):
    """The scene after a successful place: the object lies in (on) the reference and touches
    it; both must still come out as separate objects with their own points."""
    from fgs_pointcloud.builder import PointCloudRepresentation
    from fgs_sim.env import SimEnv

    env = SimEnv(task=_conf("task", f"{task}.yaml"), robot=preset("robot", "ur5e"))
    try:
        env.reset(1)
        p = env._p
        ref_pos = env.ground_truth()[ref]["position"]
        body = env._objects[obj].body
        _, q = p.getBasePositionAndOrientation(body)
        # the test arranges the world directly: drop the object into the container and let it settle
        p.resetBasePositionAndOrientation(body, [ref_pos[0], ref_pos[1], ref_pos[2] + lift], q)
        for _ in range(480):
            p.stepSimulation()
        obs = env._observe()
        truth = _true_surfaces(env)
        labels = {name: o.label for name, o in env._objects.items()}
    finally:
        env.close()
    scene = PointCloudRepresentation(text_encoder="hash").build(obs)
    assert sorted(o.label for o in scene.objects) == sorted(labels[n] for n in truth)
    for name in (obj, ref):
        (o,) = [x for x in scene.objects if x.label == labels[name]]
        iou, P, R = surface_iou(np.asarray(o.points), truth[name])
        assert iou >= 0.85, f"{task}: {o.id} IoU {iou:.2f} (precision {P:.2f}, recall {R:.2f})"
