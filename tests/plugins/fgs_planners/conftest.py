"""Shared fixtures of the planner tests: planners are built once per module (URDF loading takes
about half a second) and the synthetic tabletop scene of ``fgs_core.testing.scenes``."""

from __future__ import annotations

import numpy as np
import pytest

from fgs_core.config import RobotConfig
from fgs_core.testing import scenes
from fgs_core.types import Candidate, RobotState


@pytest.fixture(scope="session")
def ur5e() -> RobotConfig:
    return RobotConfig()


@pytest.fixture(scope="session")
def placo_planner(ur5e):
    from fgs_planners.placo_planner import PlacoPlanner

    return PlacoPlanner(robot=vars(ur5e).copy())


@pytest.fixture
def tabletop():
    scene = scenes.make_tabletop_scene()
    return scene, scenes.apple_in_bowl_task(scene)


@pytest.fixture
def into_bowl(tabletop) -> Candidate:
    """The apple moved over the bowl's centre, 12 mm up (the suites' reachable candidate)."""
    scene, task = tabletop
    return scenes.over_reference(scene, task)


@pytest.fixture
def home(ur5e) -> RobotState:
    return RobotState(joint_names=tuple(ur5e.arm_joints), positions=np.asarray(ur5e.home, dtype=float))


@pytest.fixture(scope="session")
def placo_ompl_planner(ur5e):
    from fgs_planners.ompl_planner import PlacoOmplPlanner

    return PlacoOmplPlanner(robot=vars(ur5e).copy())


@pytest.fixture(scope="session")
def ompl_planner(ur5e):
    from fgs_planners.ompl_planner import OmplPlanner

    return OmplPlanner(robot=vars(ur5e).copy())


@pytest.fixture(scope="session")
def panda() -> RobotConfig:
    from fgs_core.testing.presets import preset

    return RobotConfig(**preset("robot", "panda"))
