"""'put the banana on the box' with a closed box (issue 18): the whole pipeline in the simulator.

The scene (``tests/data/banana_on_closed_box.yaml``) stands a 16 x 6 x 21 cm closed cracker box,
labelled "box", on the table. The word makes it a container; its shape shows a flat top. The
grounder must take the shape's word for it ("on", with a note that the shape decided), and
the simulator must find the banana resting on the box's top, within its footprint. The
representation is the point cloud (a second); ``tests/plugins/fgs_gaussian`` checks the
Gaussians' support surfaces on the same scene.
"""

from __future__ import annotations

import json
import os

import numpy as np
import pytest

pytestmark = pytest.mark.sim

pytest.importorskip("pybullet")
yaml = pytest.importorskip("yaml")

TASK_FILE = os.path.join(os.path.dirname(__file__), "data", "banana_on_closed_box.yaml")
BOX_SIZE = np.array([0.16, 0.06, 0.21])
BANANA_HALF_HEIGHT = 0.016


_RUN = """
import sys
import yaml
from hydra import compose, initialize_config_module
from omegaconf import OmegaConf, open_dict
from fgs_core.app.pipeline import build_components, run_episode
from fgs_core.registry import get_plugin_system, register_configs

register_configs(get_plugin_system())
with initialize_config_module(config_module="fgs_conf", version_base="1.3"):
    cfg = compose(config_name="config", overrides=["representation=pointcloud", "save_images=false", "save_scene=false"])
with open(sys.argv[1], encoding="utf-8") as f:
    task = yaml.safe_load(f)
with open_dict(cfg):
    cfg.task = OmegaConf.create(task)
components = build_components(cfg)
try:
    run_episode(cfg, components, 0, sys.argv[2])
finally:
    components.close()
"""


@pytest.fixture(scope="module")
def episode(tmp_path_factory):
    # in a process of its own, like the fgs command: a test worker that has loaded every other
    # test's native libraries (OpenCV's among them) once crashed inside scipy here
    import subprocess
    import sys

    run_dir = str(tmp_path_factory.mktemp("closed_box"))
    out = subprocess.run([sys.executable, "-c", _RUN, TASK_FILE, run_dir], capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-4000:]
    with open(os.path.join(run_dir, "episode.json"), encoding="utf-8") as f:
        return json.load(f)


def _in_box_frame(ep, xyz):
    """``xyz`` (world) in the box's frame, from the simulator's final pose of the box."""
    from scipy.spatial.transform import Rotation

    pose = ep["outcome_details"]["final_poses"]["box"]
    w, x, y, z = pose["quat_wxyz"]
    return Rotation.from_quat([x, y, z, w]).inv().apply(np.asarray(xyz) - np.asarray(pose["position"]))


def test_the_grounder_puts_the_banana_on_the_box_because_its_shape_shows_a_top(episode):
    spec = episode["task_spec"]
    assert [(r["kind"], r["reference"]) for r in spec["relations"]] == [("on", "box_0")], spec
    assert "box (box_0): a flat top, from its shape" in spec["notes"], spec["notes"]
    (box,) = [o for o in episode["scene"]["objects"] if o["id"] == "box_0"]
    assert box["support_evidence"] == "geometry" and [s["kind"] for s in box["supports"]] == ["flat"]
    assert abs(box["supports"][0]["height"] - 0.21) < 0.005, box["supports"]


def test_the_forecast_and_the_plan_put_it_on_the_top(episode):
    assert episode["plan"]["status"] == "ok", episode["failure_reason"]
    predicted = episode["outcome_details"]["predicted_position"]  # the selected candidate's banana centre
    local = _in_box_frame(episode, predicted)
    assert np.all(np.abs(local[:2]) <= BOX_SIZE[:2] / 2), local
    assert 0.0 < local[2] - (BOX_SIZE[2] / 2 + BANANA_HALF_HEIGHT) < 0.015, local  # above the top, not inside
    place = np.asarray(episode["plan"]["place_pose"])[:3, 3]  # the tool's tip as it lets go
    assert place[2] > BOX_SIZE[2] + BANANA_HALF_HEIGHT, place


def test_the_simulator_finds_the_banana_resting_on_the_top(episode):
    assert episode["success"], (episode["failure_reason"], episode["outcome_details"].get("notes"))
    local = _in_box_frame(episode, episode["outcome_details"]["final_poses"]["banana"]["position"])
    assert np.all(np.abs(local[:2]) <= BOX_SIZE[:2] / 2), local
    assert abs(local[2] - (BOX_SIZE[2] / 2 + BANANA_HALF_HEIGHT)) < 0.006, local  # resting on the top face


def test_the_episode_records_the_table_it_measured(episode):
    table = episode["scene"]["table"]  # env=sim: the table runs on under the whole workspace the cameras see
    assert table["measured"] and table["area_m2"] > 0.2 and len(table["polygon"]) >= 3
