"""env=sim_clutter: the cluttered real table (fgs_sim.clutter, ClutterConfig) and its ground truth."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
from conftest import load_yaml

pytestmark = pytest.mark.sim


def _preset(**over) -> dict:
    node = load_yaml("env", "sim_clutter.yaml")
    node.pop("defaults")
    node.update(image_width=320, image_height=240)  # quicker renders; the scene is the same
    node["clutter"] = {**(node.get("clutter") or {}), "special_prob": 1.0, **over}
    return node


@pytest.fixture(scope="module")
def clutter_env(task_dicts, robot_dict):
    from fgs_sim.env import SimEnv

    env = SimEnv(task=copy.deepcopy(task_dicts["apple_to_bowl"]), robot=robot_dict, **_preset())
    yield env
    env.close()


@pytest.fixture(scope="module")
def scenes(clutter_env):
    """(obs, per-camera segmentation, object bodies) of seeds 0-2 (kept: the env moves on)."""
    out = []
    for seed in range(3):
        obs = clutter_env.reset(seed)
        segs = [clutter_env._render(c)[2] for c in clutter_env._cameras]
        truth = clutter_env.true_instance_masks(obs)
        cams = list(clutter_env._cameras)
        p = clutter_env._p
        aabb = {n: tuple(np.asarray(v) for v in p.getAABB(o.body)) for n, o in clutter_env._objects.items()}
        closest = {}
        for rec in obs.metadata["pairs"]:
            a, b = rec["pair"]
            pts = p.getClosestPoints(clutter_env._objects[a].body, clutter_env._objects[b].body, 0.05)
            contacts = p.getContactPoints(clutter_env._objects[a].body, clutter_env._objects[b].body)
            closest[(a, b)] = (min(c[8] for c in pts) if pts else None, len(contacts))
        specs = {s.name: s for s in clutter_env._clutter_specs}
        bodies = {n: o.body for n, o in clutter_env._objects.items()}
        out.append(dict(obs=obs, segs=segs, truth=truth, cams=cams, aabb=aabb, closest=closest, specs=specs, bodies=bodies,
                        floor=clutter_env.floor, table=clutter_env.table, table_aabb=p.getAABB(clutter_env.table)))
    return out


def test_clutter_is_off_by_default(apple_env):
    from fgs_sim.config import SimEnvConfig
    from fgs_sim.sensing import ring_camera_poses

    cfg = SimEnvConfig()
    assert cfg.clutter.enabled is False
    obs = apple_env.reset(0)
    assert not {"pairs", "clutter", "table", "cameras_drawn"} & set(obs.metadata)
    assert list(apple_env._objects) == [o.name for o in apple_env.task.objects]
    np.testing.assert_array_equal(obs.workspace.lower, apple_env.task.workspace_lower)
    np.testing.assert_array_equal(obs.workspace.upper, apple_env.task.workspace_upper)
    ring = ring_camera_poses(cfg.camera_target, cfg.camera_distance_m, cfg.camera_height_m, cfg.camera_azimuths_deg)
    for cam, T in zip(apple_env.cameras, ring):
        np.testing.assert_array_equal(cam.T_world_cam, T)


def test_scene_holds_6_to_14_objects_and_truth_masks_cover_clutter(scenes, clutter_env):
    for sc in scenes:
        md = sc["obs"].metadata
        names = list(md["labels"])
        assert 6 <= len(names) <= 14
        assert md["clutter"] and set(md["clutter"]) <= set(names)
        truth_names = set(sc["truth"][0])
        assert set(md["clutter"]) <= truth_names
        # every clutter object is seen by some camera and has a label that is not the task's
        task_labels = {o.label for o in clutter_env.task.all_objects}
        for n in md["clutter"]:
            assert md["labels"][n] and md["labels"][n] not in task_labels
            assert any(frame[n][1].sum() > 0 for frame in sc["truth"]), f"{n} is in no view"


def test_designed_pairs_rest_as_metadata_claims(scenes):
    kinds = set()
    held = total = 0
    for sc in scenes:
        for rec in sc["obs"].metadata["pairs"]:
            a, b = rec["pair"]
            gap, contacts = sc["closest"][(a, b)]
            kinds.add(rec["kind"])
            if rec["designed"]:
                total += 1
                held += rec["holds"]
            if not rec["holds"]:
                continue
            if rec["kind"] == "stacked":  # the top rests on the bottom: in contact, above its top
                assert contacts > 0 and gap is not None and gap < 0.003, rec
                assert sc["aabb"][b][0][2] >= sc["aabb"][a][1][2] - 0.01, rec
                assert sc["aabb"][b][0][2] > 0.01, f"{b} is not above the table: {rec}"
            elif rec["kind"] == "inside":
                lo, hi = sc["aabb"][a]
                c = (sc["aabb"][b][0] + sc["aabb"][b][1]) / 2
                assert np.all(c[:2] > lo[:2]) and np.all(c[:2] < hi[:2]) and sc["aabb"][b][0][2] < hi[2], rec
            else:  # touching, same_colour: a small gap after settling
                assert gap is not None and gap <= 0.005, rec
            if rec["kind"] == "same_colour":
                sa, sb = sc["specs"][a], sc["specs"][b]
                assert sa.color == sb.color and sa.texture is None and sb.texture is None
    assert {"stacked", "touching", "same_colour"} <= kinds
    assert held >= 0.8 * total, f"only {held} of {total} designed pairs held after settling"


def test_textured_surfaces_vary_in_colour(scenes):
    stds = []
    for sc in scenes:
        for name, spec in sc["specs"].items():
            if spec.texture is None:
                continue
            for cam_i, seg in enumerate(sc["segs"]):
                m = seg == sc["bodies"][name]
                if m.sum() >= 150:
                    rgb = sc["obs"].frames[cam_i].rgb[m].astype(float)
                    stds.append(float(rgb.std(axis=0).max()))
    assert len(stds) >= 3
    assert np.median(stds) > 20.0, stds  # printed labels: colours vary over the surface


def test_table_is_finite_and_floor_is_in_view(scenes):
    from fgs_sim.config import ClutterConfig

    cc = ClutterConfig()
    for sc in scenes:
        lo, hi = sc["table_aabb"]
        assert lo[0] == pytest.approx(cc.table_x[0], abs=1e-3) and hi[0] == pytest.approx(cc.table_x[1], abs=1e-3)
        assert lo[1] == pytest.approx(cc.table_y[0], abs=1e-3) and hi[1] == pytest.approx(cc.table_y[1], abs=1e-3)
        assert hi[2] == pytest.approx(0.0, abs=1e-6)
        floor = [float((s == sc["floor"]).mean()) for s in sc["segs"]]
        table = [float((s == sc["table"]).mean()) for s in sc["segs"]]
        assert max(floor) > 0.1, floor  # the floor is seen beside the table
        assert max(table) < 0.7, table  # the table never fills a view: its edges are in view
        ws = sc["obs"].workspace
        assert ws.upper[0] > cc.table_x[1] and ws.lower[1] < cc.table_y[0] and ws.upper[1] > cc.table_y[1]
        assert sc["obs"].table_height == 0.0


def test_cameras_look_down_25_to_50_degrees_with_roll_within_10(scenes):
    rolls = []
    for sc in scenes:
        recs = sc["obs"].metadata["cameras_drawn"]
        for cam, rec in zip(sc["cams"], recs):
            R = cam.T_world_cam[:3, :3]
            f, x = R[:, 2], R[:, 0]
            elevation = math.degrees(math.asin(-f[2]))
            assert 25.0 - 1e-6 <= elevation <= 50.0 + 1e-6
            r0 = np.cross(f, [0.0, 0.0, 1.0])
            r0 /= np.linalg.norm(r0)
            d0 = np.cross(f, r0)
            roll = math.degrees(math.atan2(x @ d0, x @ r0))
            assert abs(roll) <= 10.0 + 1e-6
            assert roll == pytest.approx(rec["roll_deg"], abs=1e-2)
            rolls.append(roll)
    assert np.std(rolls) > 1.0  # drawn per trial and camera


def test_dark_and_clear_objects_lose_their_depth(scenes):
    lost = {"dark": [], "transparent": [], None: []}
    for sc in scenes:
        for cam_i, seg in enumerate(sc["segs"]):
            depth = sc["obs"].frames[cam_i].depth
            for name, body in sc["bodies"].items():
                m = seg == body
                if m.sum() < 100:
                    continue
                spec = sc["specs"].get(name)
                lost[spec.material if spec else None].append(float((depth[m] <= 0).mean()))
    assert lost["dark"] and lost["transparent"]
    plain = float(np.median(lost[None]))  # edges, projector shadows and holes, as on every surface
    assert plain < 0.45
    assert np.median(lost["dark"]) > plain + 0.25 and np.median(lost["transparent"]) > plain + 0.3, (lost, plain)


def test_goal_keeps_its_room_among_clutter(task_dicts, robot_dict):
    from fgs_sim.env import SimEnv
    from fgs_sim.goal_room import goal_has_room

    env = SimEnv(task=load_yaml("task", "apple_next_to_bowl.yaml"), robot=robot_dict, **_preset(num_objects=[14, 14]))
    try:
        obs = env.reset(0)
        p = env._p
        layout = {}
        for n, o in env._objects.items():
            pos, q = p.getBasePositionAndOrientation(o.body)
            layout[n] = (pos[0], pos[1], p.getEulerFromQuaternion(q)[2])
        assert len(layout) > len(env.task.objects)
        assert goal_has_room(env.task, layout, {n: o.footprint for n, o in env._objects.items()},
                             {n: o.geom.hull for n, o in env._objects.items()})
        # nothing of the clutter stands in or on the task's own container
        assert all(env.task.reference not in r["pair"] or r["kind"] not in ("inside", "stacked") for r in obs.metadata["pairs"])
    finally:
        env.close()


def test_bad_clutter_field_is_refused(task_dicts, robot_dict):
    from fgs_core.errors import ConfigError
    from fgs_sim.env import SimEnv

    with pytest.raises(ConfigError, match="env.clutter: unknown field"):
        SimEnv(task=copy.deepcopy(task_dicts["apple_to_bowl"]), robot=robot_dict, clutter={"enabled": True, "nub_objects": 3})
