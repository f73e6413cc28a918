"""selector=oracle: ground-truth checks in the simulator; refuses any other env."""

import numpy as np
import pytest

from fgs_core.errors import ConfigError
from fgs_core.types import Candidate, Forecast, Score
from fgs_selectors.oracle import OracleSelector


def _forecast(transforms, totals, feasible=None):
    feasible = feasible or [True] * len(transforms)
    cands = [Candidate("apple", T, {"k": i}) for i, T in enumerate(transforms)]
    return Forecast.rank(cands, [Score(t, feasible=f, reason="" if f else "collision") for t, f in zip(totals, feasible)])


def test_refuses_an_env_without_ground_truth():
    fc = _forecast([np.eye(4)], [0.0])
    with pytest.raises(ConfigError, match="needs the simulator"):
        OracleSelector().select(fc, {"env": object()})
    with pytest.raises(ConfigError, match="no env"):
        OracleSelector().select(fc, {})
    with pytest.raises(ConfigError, match="needs the simulator"):
        OracleSelector.check_env(object())


def test_bad_config():
    with pytest.raises(ConfigError):
        OracleSelector(fallback="random")


@pytest.fixture(scope="module")
def sim_env():
    pytest.importorskip("pybullet")
    from pathlib import Path

    from omegaconf import OmegaConf

    from fgs_core.testing.presets import preset
    from fgs_sim.env import SimEnv

    conf = Path(__file__).resolve().parents[3] / "conf"
    task = OmegaConf.to_container(OmegaConf.load(conf / "task" / "apple_to_bowl.yaml"), resolve=True)
    robot = preset("robot", "ur5e")
    env = SimEnv(task=task, robot=robot)
    env.reset(0)
    yield env
    env.close()


@pytest.mark.sim
def test_picks_the_first_ranked_candidate_that_succeeds_by_ground_truth(sim_env):
    apple, bowl = sim_env.object_pose("apple"), sim_env.object_pose("bowl")
    into_bowl = np.eye(4)
    into_bowl[:3, 3] = [bowl[0, 3] - apple[0, 3], bowl[1, 3] - apple[1, 3], 0.03]
    beside = np.eye(4)
    beside[:3, 3] = [0.0, 0.0, 0.0]  # leave it where it is: not in the bowl
    fc = _forecast([beside, into_bowl], [0.1, 0.5])  # the wrong one ranked first
    sel = OracleSelector()
    before = sim_env.ground_truth()
    assert sel.select(fc, {"env": sim_env}) == 1
    assert [i for i, _ in sel.last_checks] == [0, 1]
    assert not sel.last_checks[0][1]["success"] and sel.last_checks[1][1]["success"]
    after = sim_env.ground_truth()  # the episode's world is untouched
    assert np.allclose(before["apple"]["position"], after["apple"]["position"])


@pytest.mark.sim
def test_falls_back_to_the_best_when_nothing_succeeds(sim_env):
    stay = np.eye(4)
    fc = _forecast([stay, stay], [0.2, 0.1])
    assert OracleSelector().select(fc, {"env": sim_env}) == 1
    assert OracleSelector(fallback="none").select(fc, {"env": sim_env}) is None
