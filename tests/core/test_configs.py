"""Every experiment and every option of every group composes (no heavy import needed)."""

import os

import pytest
from hydra import compose, initialize_config_module

import fgs_conf
from fgs_core.interfaces import KINDS
from fgs_core.registry import get_plugin_system, register_configs

CONF = os.path.dirname(fgs_conf.__file__)
EXPERIMENTS = sorted(f[:-5] for f in os.listdir(os.path.join(CONF, "experiment")) if f.endswith(".yaml"))
TASKS = sorted(f[:-5] for f in os.listdir(os.path.join(CONF, "task")) if f.endswith(".yaml"))


@pytest.fixture(scope="module", autouse=True)
def _store():
    register_configs(get_plugin_system())


def _compose(*overrides):
    with initialize_config_module(config_module="fgs_conf", version_base="1.3"):
        return compose("config", overrides=list(overrides))


@pytest.mark.parametrize("experiment", EXPERIMENTS)
def test_experiment_composes_and_names_its_variant(experiment):
    cfg = _compose(f"experiment={experiment}")
    assert cfg.variant == experiment
    assert cfg.seed == 0


def test_the_paper_columns_exist():
    assert {"no_depth", "auto", "oracle", "rekep"} <= set(EXPERIMENTS)
    assert {"cutter_to_box", "apple_to_bowl", "sponge_to_tray"} <= set(TASKS)


@pytest.mark.parametrize("kind", KINDS)
def test_every_option_of_every_group_composes(kind):
    names = get_plugin_system().registry.names(kind)
    assert names
    for name in names:
        cfg = _compose(f"{kind}={name}")
        assert isinstance(cfg[kind]["_target_"], str)


@pytest.mark.parametrize("task", TASKS)
def test_tasks_compose_with_a_name(task):
    cfg = _compose(f"task={task}")
    assert cfg.task.name == task


def test_sim_nomask_withholds_masks_and_names_with_the_stand_in():
    cfg = _compose("env=sim_nomask")
    assert cfg.env.provide_masks is False
    assert cfg.labeller._target_ == "fgs_sim.labeller.SimLabeller"
    assert cfg.detector._target_ == "fgs_detectors.geometric.GeometricDetector"
    # the default keeps the simulator's masks and names nothing on its own
    cfg = _compose()
    assert cfg.env.provide_masks is True and cfg.get("labeller") is None
    assert _compose("env=sim_nomask", "~labeller").get("labeller") is None


@pytest.mark.parametrize("override, key", [("seed=abc", "seed"), ("num_candidates=many", "num_candidates"),
                                           ("save_images=perhaps", "save_images"), ("detection.name_match_m=near", "name_match_m")])
def test_the_root_schema_refuses_a_value_of_the_wrong_type_naming_the_key(override, key):
    from hydra.errors import ConfigCompositionException

    with pytest.raises(ConfigCompositionException) as e:
        _compose(override)
    assert key in str(e.value) or key in str(e.value.__cause__)


def test_the_root_schema_types_the_pipelines_settings():
    cfg = _compose("seed=3", "num_candidates=16", "level_cameras=true")
    assert cfg.seed == 3 and cfg.num_candidates == 16 and cfg.level_cameras is True


def test_the_viewers_settings_come_from_its_plugin():
    cfg = _compose("viewer.live=true", "viewer.port=9000")
    assert cfg.viewer.live is True and cfg.viewer.port == 9000 and cfg.viewer.keep_open_s == 0.0
    with open(os.path.join(CONF, "config.yaml")) as f:
        assert "\nviewer:" not in f.read()  # no plugin's settings in the root file


def test_a_settings_group_the_root_config_does_not_select_is_refused():
    from dataclasses import dataclass

    from fgs_core.errors import ConfigError
    from fgs_core.registry import ComponentRegistry

    @dataclass
    class Mine:
        x: int = 1

    with pytest.raises(ConfigError, match="not one of the root config's settings groups"):
        ComponentRegistry().add_settings("my_plugin", "default", Mine)
    with pytest.raises(ConfigError, match="not one of the root config's settings groups"):
        ComponentRegistry().add_settings("planner", "default", Mine)  # a component kind
