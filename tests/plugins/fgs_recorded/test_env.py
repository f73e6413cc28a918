"""``env=recorded``: the Env contract, the loader hook and Hydra composition."""

from __future__ import annotations

import os
import sys
import types

import numpy as np
import pytest

sys.path.insert(0, os.path.dirname(__file__))
from synth import JOINTS, make_observation  # noqa: E402

from fgs_core.errors import ConfigError, ObservationError  # noqa: E402
from fgs_core.hookspecs import hookimpl  # noqa: E402
from fgs_core.registry import build_plugin_system  # noqa: E402
from fgs_core.testing import EnvSuite  # noqa: E402
from fgs_core.types import Bounds, Observation, Outcome, Plan  # noqa: E402
from fgs_recorded.capture import write_capture  # noqa: E402
from fgs_recorded.env import ExecutionRefused, RecordedEnv  # noqa: E402
from fgs_recorded.loaders import load_observation  # noqa: E402

ROBOT = {"arm_joints": list(JOINTS), "home": [0.0, -1.0, 1.0, -1.0, -1.0, 0.0]}


@pytest.fixture(scope="module")
def capture_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("rec") / "cap"
    write_capture(make_observation(), str(d), instruction="put the ball on the box")
    return str(d)


@pytest.fixture(scope="module")
def system():
    return build_plugin_system(extra_modules=["fgs_recorded.plugin"], autoload=False)


class TestRecordedEnv(EnvSuite):
    @pytest.fixture
    def component(self, capture_dir):
        return RecordedEnv(observation=capture_dir, robot=ROBOT)


def test_execute_refuses_even_an_ok_plan(capture_dir):
    env = RecordedEnv(observation=capture_dir, robot=ROBOT)
    env.reset(0)
    assert env.can_execute is False
    with pytest.raises(ExecutionRefused, match="a recorded observation cannot execute a plan; use env=ur_rtde .* or env=sim"):
        env.execute(Plan(status="ok"))
    out = env.evaluate(None)
    assert isinstance(out, Outcome) and out.success is False and out.failure_reason is None
    assert out.details["executed"] is False


def test_instruction_from_capture_or_config(capture_dir, tmp_path):
    assert RecordedEnv(observation=capture_dir).instruction(0) == "put the ball on the box"
    assert RecordedEnv(observation=capture_dir, instruction="move the box").instruction(5) == "move the box"
    bare = tmp_path / "bare"
    write_capture(make_observation(), str(bare))
    with pytest.raises(ConfigError, match="stores no instruction: pass instruction="):
        RecordedEnv(observation=str(bare)).instruction(0)


def test_robot_home_when_the_capture_has_no_joint_state(tmp_path):
    import dataclasses

    obs = dataclasses.replace(make_observation(), robot=None)
    write_capture(obs, str(tmp_path / "c"))
    got = RecordedEnv(observation=str(tmp_path / "c"), robot=ROBOT).reset(0)
    assert got.robot.joint_names == tuple(ROBOT["arm_joints"])
    assert np.allclose(got.robot.positions, ROBOT["home"])
    assert "robot.home" in got.metadata["robot_state"]


def test_needs_a_path():
    with pytest.raises(ConfigError, match="observation=PATH"):
        RecordedEnv(observation=None)


def test_loader_hook_recognises_both_formats(system, capture_dir, tmp_path):
    from fgs_recorded.nerfstudio import write_nerfstudio

    obs = system.hook.fgs_load_observation(path=capture_dir, config={})
    assert isinstance(obs, Observation) and obs.metadata["format"] == "fgs-capture"
    write_nerfstudio(make_observation(), str(tmp_path / "ns"))
    obs = system.hook.fgs_load_observation(path=str(tmp_path / "ns"), config={})
    assert obs.metadata["format"] == "nerfstudio"
    assert system.hook.fgs_load_observation(path=str(tmp_path), config={}) is None  # not ours


def test_unknown_format_lists_the_known_ones(system, tmp_path):
    (tmp_path / "scan.xyz").write_text("1 2 3\n")
    with pytest.raises(ObservationError, match="no observation loader recognises .*capture.json.*transforms.json"):
        load_observation(str(tmp_path / "scan.xyz"), system=system)
    with pytest.raises(ObservationError, match="does not exist"):
        load_observation(str(tmp_path / "nothing"), system=system)


def test_a_third_party_loader_plugs_in_the_same_way(tmp_path):
    """A plugin's loader for its own format wins for its files; ours still load the rest."""
    seen = []
    plugin = types.ModuleType("xyz_loader")

    @hookimpl
    def fgs_load_observation(path, config):
        if not str(path).endswith(".xyz"):
            return None
        seen.append(path)
        return Observation(frames=(), robot=None, workspace=Bounds(np.zeros(3), np.ones(3)), metadata={"format": "xyz"})

    plugin.fgs_load_observation = fgs_load_observation
    system = build_plugin_system(extra_modules=["fgs_recorded.plugin"], autoload=False)
    system.pm.register(plugin, name="xyz_loader")
    (tmp_path / "a.xyz").write_text("")
    assert load_observation(str(tmp_path / "a.xyz"), system=system).metadata["format"] == "xyz"
    assert seen


def test_hydra_composes_env_recorded(capture_dir):
    from hydra import compose, initialize_config_module
    from hydra.core.global_hydra import GlobalHydra

    from fgs_core.app.pipeline import instantiate_component
    from fgs_core.registry import register_configs

    register_configs(build_plugin_system(extra_modules=["fgs_recorded.plugin"]))
    GlobalHydra.instance().clear()
    with initialize_config_module(config_module="fgs_conf", version_base="1.3"):
        cfg = compose("config", overrides=["env=recorded", f"+observation={capture_dir}"])
        env = instantiate_component(cfg, "env", task={}, robot=ROBOT)
        assert isinstance(env, RecordedEnv) and env.path == capture_dir
        cfg = compose("config", overrides=["env=recorded", f"env.observation={capture_dir}", "env.depth_scale=0.001"])
        env = instantiate_component(cfg, "env", task={}, robot=ROBOT)
        assert env.path == capture_dir and env.options["depth_scale"] == 0.001
        cfg = compose("config", overrides=["env=recorded"])
        with pytest.raises(ConfigError, match="observation=PATH"):
            instantiate_component(cfg, "env", task={}, robot=ROBOT)
    GlobalHydra.instance().clear()


def test_a_wrong_depth_scale_is_refused_naming_depth_scale(capture_dir, tmp_path):
    """Depth 10,000 times too small (the table 0.08 mm away) is refused before any scene is
    built, in one line naming ``depth_scale`` (it used to end in an empty scene whose error
    quoted the loader's warning)."""
    import subprocess

    out = subprocess.run([sys.executable, "-m", "fgs_core.app.cli", "run", "env=recorded", f"observation={capture_dir}",
                          "env.depth_scale=1e-7", "representation=pointcloud", f"hydra.run.dir={tmp_path}"],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 2 and "Traceback" not in out.stderr
    last = out.stderr.strip().splitlines()[-1]
    assert "unit looks wrong" in last and "set depth_scale" in last
