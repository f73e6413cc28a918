"""Fixtures for the simulated world's tests: task and robot dicts from conf/, shared envs."""

from __future__ import annotations

import copy
import os

import pytest
import yaml

pytest.importorskip("pybullet")

CONF = os.path.join(os.path.dirname(__file__), "..", "..", "..", "conf")


def load_yaml(*parts: str) -> dict:
    with open(os.path.join(CONF, *parts), encoding="utf-8") as f:
        return yaml.safe_load(f)


@pytest.fixture(scope="session")
def robot_dict() -> dict:
    from fgs_core.testing.presets import preset

    return preset("robot", "ur5e")


@pytest.fixture(scope="session")
def panda_dict() -> dict:
    """The Panda preset of conf/robot (a fixture, so tests never import this module by name)."""
    from fgs_core.testing.presets import preset

    return preset("robot", "panda")


@pytest.fixture(scope="session")
def task_dicts() -> dict:
    return {n: load_yaml("task", f"{n}.yaml") for n in ("apple_to_bowl", "cutter_to_box", "sponge_to_tray")}


@pytest.fixture
def apple_task(task_dicts) -> dict:
    return copy.deepcopy(task_dicts["apple_to_bowl"])


@pytest.fixture(scope="module")
def apple_env(task_dicts, robot_dict):
    from fgs_sim.env import SimEnv

    env = SimEnv(task=copy.deepcopy(task_dicts["apple_to_bowl"]), robot=robot_dict)
    yield env
    env.close()


@pytest.fixture(scope="module")
def ik(apple_env):
    from sim_scripted import ScriptedIK

    solver = ScriptedIK(apple_env)
    yield solver
    solver.close()
