"""Tasks as data: validation errors name the task, file and field; distractors switch; a new
task is a YAML file."""

from __future__ import annotations

import copy
import os

import numpy as np
import pytest

from fgs_core.errors import ConfigError
from fgs_sim.task import load_task_file, parse_task, sample_layout

CONF = os.path.join(os.path.dirname(__file__), "..", "..", "..", "conf")


@pytest.mark.parametrize("name", ["apple_to_bowl", "cutter_to_box", "sponge_to_tray"])
def test_shipped_tasks_validate(name):
    t = load_task_file(os.path.join(CONF, "task", f"{name}.yaml"))
    assert t.name == name
    roles = [o.role for o in t.objects]
    assert roles.count("manipulated") == 1 and 1 <= roles.count("distractor") <= 2
    assert t.target_object in [o.name for o in t.objects]
    assert len(t.instructions) >= 2 and t.relation in ("inside", "on")


def _err(task: dict) -> str:
    with pytest.raises(ConfigError) as e:
        parse_task(task)
    return str(e.value)


def test_unknown_and_missing_fields_are_named(apple_task):
    t = copy.deepcopy(apple_task)
    t["distractor"] = False
    msg = _err(t)
    assert "apple_to_bowl" in msg and "'distractor'" in msg and "did you mean 'distractors'" in msg
    assert "apple_to_bowl.yaml" in msg
    t = copy.deepcopy(apple_task)
    del t["objects"]["apple"]["shape"]
    assert "objects.apple.shape" in _err(t) and "missing" in _err(t)
    t = copy.deepcopy(apple_task)
    t["objects"]["bowl"]["shape"]["kind"] = "vase"
    msg = _err(t)
    assert "objects.bowl.shape.kind" in msg and "bowl, open_box" in msg
    t = copy.deepcopy(apple_task)
    t["objects"]["apple"]["mass"] = -1
    assert "objects.apple.mass" in _err(t)
    t = copy.deepcopy(apple_task)
    t["target"]["reference"] = "plate"
    assert "target.reference" in _err(t) and "apple, bowl" in _err(t)
    t = copy.deepcopy(apple_task)
    t["instructions"] = ["put the {thing} in the {target}"]
    assert "instructions[0]" in _err(t)
    t = copy.deepcopy(apple_task)
    t["objects"]["apple"]["placement"]["x"] = [0.1, 0.9]
    assert "objects.apple.placement.x" in _err(t) and "workspace" in _err(t)


def test_impossible_keep_out_is_reported(apple_task):
    t = copy.deepcopy(apple_task)
    for o in t["objects"].values():
        o["placement"] = {"x": [0.45, 0.5], "y": [0.0, 0.05]}
    t["max_placement_tries"] = 30
    task = parse_task(t)
    fp = {o.name: np.array([[0.05, 0], [0, 0.05], [-0.05, 0], [0, -0.05]]) for o in task.objects}
    with pytest.raises(ConfigError) as e:
        sample_layout(task, fp, np.random.default_rng(0))
    msg = str(e.value)
    assert "cannot place" in msg and "after 30 tries" in msg and "objects." in msg and "keep_out" in msg


def test_distractors_switch(apple_task):
    names = lambda t: sorted(o.name for o in parse_task(t).objects)  # noqa: E731
    assert names(apple_task) == ["apple", "bowl", "cup", "lemon"]
    t = copy.deepcopy(apple_task)
    t["distractors"] = False
    assert names(t) == ["apple", "bowl"]
    t["distractors"] = ["lemon"]
    assert names(t) == ["apple", "bowl", "lemon"]
    t["distractors"] = ["banana"]
    assert "distractors[0]" in _err(t) and "lemon, cup" in _err(t)


def test_hydra_style_override_switches_distractors(apple_task):
    from omegaconf import OmegaConf

    cfg = OmegaConf.merge(OmegaConf.create(apple_task), OmegaConf.from_dotlist(["distractors=false"]))
    assert [o.name for o in parse_task(cfg).objects] == ["apple", "bowl"]


def test_layout_keeps_objects_apart(apple_task):
    from fgs_core.geometry.placement import footprint_clearance
    from fgs_sim.shapes import build_shape, footprint
    from fgs_sim.task import placed_footprint

    task = parse_task(apple_task)
    fps = {o.name: footprint(build_shape(o.shape, o.color)) for o in task.objects}
    for seed in range(30):
        lay = sample_layout(task, fps, np.random.default_rng([seed, 0]))
        polys = {n: placed_footprint(fps[n], *lay[n]) for n in lay}
        ns = list(polys)
        for i in range(len(ns)):
            for j in range(i + 1, len(ns)):
                assert float(footprint_clearance(polys[ns[i]], polys[ns[j]])[0]) >= task.keep_out - 1e-9


def test_a_new_task_is_a_yaml_file(tmp_path):
    (tmp_path / "ball_to_box.yaml").write_text(
        """
name: ball_to_box
objects:
  ball: {role: manipulated, shape: {kind: sphere, radius: 0.03}, color: [0.1, 0.8, 0.1], mass: 0.05,
         placement: {x: [0.35, 0.45], y: [-0.2, 0.2]}}
  crate: {role: reference, shape: {kind: open_box, size: [0.2, 0.2, 0.06]}, mass: 0.4,
          placement: {x: [0.55, 0.6], y: [-0.1, 0.1]}}
instructions: ["put the {object} in the {target}"]
target: {object: ball, relation: inside, reference: crate}
"""
    )
    t = load_task_file(str(tmp_path / "ball_to_box.yaml"))
    assert t.name == "ball_to_box" and t.labels == {"ball": "ball", "crate": "crate"}
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: bad\nobjects: {}\ninstructions: [x]\ntarget: {object: a, relation: inside, reference: b}\n")
    with pytest.raises(ConfigError, match=r"bad\.yaml.*field 'objects'"):
        load_task_file(str(bad))


@pytest.mark.sim
def test_bad_robot_urdf_and_options_are_reported(apple_task, robot_dict, tmp_path):
    from fgs_sim.env import SimEnv

    broken = tmp_path / "broken.urdf"
    broken.write_text("<robot name='x'><link name='a'></robot>")
    with pytest.raises(ConfigError, match="robot.urdf"):
        SimEnv(task=apple_task, robot={**robot_dict, "urdf": str(broken)})
    with pytest.raises(ConfigError, match="robot.urdf"):
        SimEnv(task=apple_task, robot={**robot_dict, "urdf": str(tmp_path / "missing.urdf")})
    with pytest.raises(ConfigError, match="tool_frame"):
        SimEnv(task=apple_task, robot={**robot_dict, "tool_frame": "gripper"})
    with pytest.raises(ConfigError, match="num_camera"):
        SimEnv(task=apple_task, robot=robot_dict, num_camera=4)
    with pytest.raises(ConfigError, match="detection_noise_model"):
        SimEnv(task=apple_task, robot=robot_dict, detection_noise_model={"miss": 0.1})


def test_config_has_no_heavy_imports():
    import subprocess
    import sys

    code = "import sys, fgs_sim.config, fgs_sim.plugin; heavy=[m for m in ('pybullet','trimesh','torch','open3d') if m in sys.modules]; print(heavy)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == "[]"


def test_the_goal_relation_is_one_the_registry_can_judge(apple_task):
    t = copy.deepcopy(apple_task)
    t["target"]["relation"] = "aligned_with"  # registered, but without a success test
    msg = _err(t)
    assert "target.relation" in msg and "inside, on, near, next_to" in msg and "registered without one: aligned_with" in msg
    t["target"]["relation"] = "next_to"
    assert parse_task(t).relation == "next_to"
    t = copy.deepcopy(apple_task)
    t["target"]["relation"] = "levitating"
    assert "unknown relation 'levitating'" in _err(t)
    t = copy.deepcopy(apple_task)
    t["target"]["params"] = {"margn": 0.01}
    with pytest.warns(UserWarning, match="unknown parameter 'margn'"):
        parse_task(t)
    t["target"]["params"] = {"margin": "wide"}
    assert "target.params" in _err(t) and "must be a number" in _err(t)
    t["target"]["params"] = {"margin": 0.02}
    assert parse_task(t).relation_params["margin"] == 0.02


CUBE_OBJ = "".join(f"v {x} {y} {z}\n" for x in (-0.02, 0.02) for y in (-0.02, 0.02) for z in (0.0, 0.04)) + (
    "f 1 2 4 3\nf 5 7 8 6\nf 1 5 6 2\nf 3 4 8 7\nf 1 3 7 5\nf 2 6 8 4\n")


def test_two_objects_answering_to_one_name_are_warned_about(apple_task):
    t = copy.deepcopy(apple_task)
    t["objects"]["lemon"]["synonyms"] = ["fruit"]  # the apple's synonym too
    with pytest.warns(UserWarning, match=r"objects 'apple' and 'lemon' both answer to 'fruit'"):
        parse_task(t)


@pytest.mark.slow
def test_a_task_file_anywhere_with_a_relative_mesh_runs_from_another_folder(apple_task, tmp_path):
    import json
    import subprocess
    import sys

    import yaml

    folder = tmp_path / "my_tasks"
    (folder / "meshes").mkdir(parents=True)
    (folder / "meshes" / "block.obj").write_text(CUBE_OBJ)
    t = copy.deepcopy(apple_task)
    t["name"] = "apple_with_a_mesh_block"
    t["objects"]["lemon"]["shape"] = {"kind": "mesh", "file": "meshes/block.obj"}
    (folder / "any_file_name.yaml").write_text(yaml.safe_dump(t))
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    out = subprocess.run([sys.executable, "-m", "fgs_core.app.cli", "run", f"task={folder / 'any_file_name.yaml'}",
                          "representation=pointcloud", "save_scene=false", "save_images=false", f"hydra.run.dir={tmp_path / 'run'}"],
                         capture_output=True, text=True, timeout=600, cwd=elsewhere)
    assert out.returncode == 0, out.stderr[-3000:]
    ep = json.loads((tmp_path / "run" / "episode.json").read_text())
    assert ep["task"] == "apple_with_a_mesh_block" and "lemon" in ep["outcome_details"]["final_poses"]
    missing = subprocess.run([sys.executable, "-m", "fgs_core.app.cli", "run", f"task={folder / 'nope.yaml'}"], capture_output=True, text=True, timeout=120)
    assert missing.returncode == 2 and "no such task file" in missing.stderr.strip().splitlines()[-1]


def test_the_upright_and_exclusive_success_fields_are_checked(apple_task):
    t = copy.deepcopy(apple_task)
    t["success"] = {"max_tilt_deg": 10, "exclusive": True}
    task = parse_task(t)
    assert task.success["max_tilt_deg"] == 10 and task.success["exclusive"] is True
    assert parse_task(apple_task).success["max_tilt_deg"] is None and parse_task(apple_task).success["exclusive"] is False
    t["success"] = {"exclusive": "yes"}
    assert "success.exclusive" in _err(t) and "true or false" in _err(t)


@pytest.mark.parametrize("name,params,needle", [
    ("apple_next_to_bowl", {"min_gap": 0.05, "max_gap": 0.02}, "min_gap 0.05 m is above max_gap 0.02"),
    ("apple_next_to_bowl", {"max_gap": -0.01}, "max_gap must be >= 0"),
    ("apple_left_of_bowl", {"min_gap": 0.75, "max_gap": 0.9}, "leaves the workspace"),
    ("cutter_away_from_box", {"min_gap": 2.0}, "leaves the workspace"),
])
def test_band_goals_that_cannot_be_met_are_refused_when_the_task_loads(name, params, needle):
    import yaml

    with open(os.path.join(CONF, "task", f"{name}.yaml")) as f:
        t = yaml.safe_load(f)
    t["target"]["params"] = {**(t["target"].get("params") or {}), **params}
    with pytest.raises(ConfigError, match=needle):
        parse_task(t)
    t["target"]["params"] = {}
    parse_task(t)  # the shipped goal loads
