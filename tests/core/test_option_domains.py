"""Every numeric option declares its domain once, where it is declared (``fgs_core.options``),
and composing the config refuses a value outside it in one line naming the option and the
allowed range, before anything is built.

The walk tries NaN, infinity, a negative and a zero on every numeric option of the root
config, its settings blocks, the robot, every registered component's config (nested configs
included) and every plugin settings group."""

from __future__ import annotations

import copy
import dataclasses
import functools
import math
import os

import pytest
from hydra import compose, initialize_config_module

from fgs_core.app.commands import validated
from fgs_core.config import (
    DetectionSettings,
    LevelCamerasSettings,
    RefineCamerasSettings,
    RobotConfig,
    RootConfig,
    component_options,
)
from fgs_core.errors import ConfigError, FgsError
from fgs_core.options import Domain, check_instance, check_values, domain_of, nested_fields, numeric_fields
from fgs_core.registry import get_plugin_system, register_configs

PROBES = [("nan", math.nan), ("inf", math.inf), ("negative", -1.0), ("zero", 0.0)]
SYSTEM = get_plugin_system()
COMPONENTS = SYSTEM.registry.all()
SETTINGS = [(g, n, c) for g, n, c, _ in SYSTEM.registry.settings()]
CORE = [RootConfig, RobotConfig, DetectionSettings, LevelCamerasSettings, RefineCamerasSettings]


def _all_classes():
    seen: list[type] = []

    def add(c):
        if c not in seen:
            seen.append(c)
            for _, sub in nested_fields(c):
                add(sub)

    for c in CORE + [i.config_class for i in COMPONENTS] + [c for _, _, c in SETTINGS]:
        add(c)
    return seen


@pytest.fixture(scope="module", autouse=True)
def _store():
    register_configs(SYSTEM)


def _compose(*overrides):
    with initialize_config_module(config_module="fgs_conf", version_base="1.3"):
        return compose("config", overrides=list(overrides))


@pytest.mark.parametrize("cls", _all_classes(), ids=lambda c: c.__name__)
def test_every_numeric_option_declares_its_domain_and_its_default_is_inside_it(cls):
    undeclared = [f.name for f, _, _ in numeric_fields(cls) if domain_of(f) is None]
    assert not undeclared, f"{cls.__module__}.{cls.__name__}: numeric options without a domain: {undeclared}"
    check_instance(cls())  # the defaults are inside their own domains


def _walk(cls, prefix=""):
    """(dotted name, field, shape, number type) of every numeric field of cls and its nested configs."""
    for f, shape, number in numeric_fields(cls):
        yield prefix + f.name, f, shape, number
    for f, sub in nested_fields(cls):
        yield from _walk(sub, f"{prefix}{f.name}.")


def _value(f, shape, number, probe):
    """The option's value carrying ``probe``: itself, every element of its default list, or one dict entry."""
    v = probe if number is float or not math.isfinite(probe) else int(probe)
    if shape == "scalar":
        return v
    if shape == "seq":
        default = f.default if f.default is not dataclasses.MISSING else f.default_factory()
        return [v] * max(1, len(default or ()))
    return {"probe_key": v}


def _nest(dotted, value):
    head, _, rest = dotted.partition(".")
    return {head: _nest(rest, value) if rest else value}


def _expect_refused(domain, number, probe):
    if number is int and not math.isfinite(probe):
        return True
    return not domain.allows(probe)


def _check_one(where, cls, dotted, f, shape, number, label, probe):
    domain = domain_of(f) or Domain()
    options = _nest(dotted, _value(f, shape, number, probe))
    if _expect_refused(domain, number, probe):
        with pytest.raises(ConfigError) as e:
            check_values(cls, options)
        msg = str(e.value)
        assert "\n" not in msg and msg.startswith(dotted), msg
        assert domain.describe() in msg or "finite" in msg, msg
    else:
        check_values(cls, options)  # accepted


def _through_component_options(where, cls):
    """The first numeric option set to NaN, as a component's constructor gets it: refused in one line."""
    for dotted, f, shape, number in _walk(cls):
        options = _nest(dotted, _value(f, shape, number, math.nan))
        for other in dataclasses.fields(cls):  # an interpolation of a top-level key (env=recorded's observation)
            if isinstance(other.default, str) and other.default.startswith("${"):
                options.setdefault(other.name, "somewhere")
        with pytest.raises(ConfigError) as e:
            component_options(cls, options, where)
        msg = str(e.value)
        assert "\n" not in msg and msg.startswith(f"{where}: ") and dotted.rpartition(".")[2] in msg, msg
        return


@pytest.mark.parametrize("info", COMPONENTS, ids=lambda i: f"{i.kind}/{i.name}")
def test_every_component_option_refuses_what_its_domain_forbids_and_accepts_the_rest(info):
    for dotted, f, shape, number in _walk(info.config_class):
        for label, probe in PROBES:
            _check_one(f"{info.kind}={info.name}", info.config_class, dotted, f, shape, number, label, probe)
    _through_component_options(f"{info.kind}={info.name}", info.config_class)


@pytest.mark.parametrize("group, name, cls", SETTINGS, ids=lambda x: getattr(x, "__name__", str(x)))
def test_every_settings_option_refuses_what_its_domain_forbids(group, name, cls):
    for dotted, f, shape, number in _walk(cls):
        for label, probe in PROBES:
            _check_one(f"{group}={name}", cls, dotted, f, shape, number, label, probe)


def _root_overrides():
    out = []
    for cls, prefix in ((RootConfig, ""), (LevelCamerasSettings, "level_cameras."), (RefineCamerasSettings, "refine_cameras."),
                        (RobotConfig, "robot.")):
        for dotted, f, shape, number in _walk(cls, prefix):
            out.append((dotted, f, shape, number))
    return out


@functools.lru_cache(maxsize=None)
def _composed(*groups):
    return _compose(*groups, "instruction=put the apple in the bowl")


def _with(overrides):
    """The composed config of ``overrides``: the group choices composed by Hydra (cached), the
    values then set as Hydra would set them (parsed by its override parser, typed by the schema)."""
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from omegaconf import OmegaConf

    groups = tuple(o for o in overrides if "." not in o.split("=")[0] and not o.startswith("+"))
    cfg = copy.deepcopy(_composed(*groups))
    parser = OverridesParser.create()
    for o in overrides:
        if o in groups:
            continue
        ov = parser.parse_override(o.lstrip("+"))
        OmegaConf.update(cfg, ov.key_or_group, ov.value(), merge=True, force_add=o.startswith("+"))
    return cfg


@pytest.mark.parametrize("dotted, f, shape, number", _root_overrides(), ids=lambda x: x if isinstance(x, str) else "")
def test_every_root_option_is_checked_when_the_config_is_composed(dotted, f, shape, number):
    domain = domain_of(f)
    for _label, probe in PROBES:
        if number is int and not math.isfinite(probe):
            continue  # the schema's type refuses a non-integer when the config is composed
        v = _value(f, shape, number, probe)
        text = "[" + ",".join(str(x) for x in v) + "]" if isinstance(v, list) else str(v)
        cfg = _with([f"{dotted}={text}"])
        if _expect_refused(domain, number, probe):
            with pytest.raises(FgsError) as e:
                validated(cfg)
            msg = str(e.value)
            assert "\n" not in msg and msg.startswith(dotted) and domain.describe() in msg, msg
        else:
            validated(cfg)


def test_the_root_schema_refuses_a_non_integer_count_when_composed():
    from hydra.errors import ConfigCompositionException

    with pytest.raises(ConfigCompositionException):
        _compose("num_candidates=nan")


@pytest.mark.parametrize("overrides", [[], ["env=sim_nomask"], ["env=sim_clutter"], ["env=sim_hard"], ["env=sim_miscalibrated"],
                                       ["robot=panda"], ["level_cameras=true", "refine_cameras=true"]]
                         + [[f"experiment={e[:-5]}"] for e in sorted(os.listdir(os.path.join(os.path.dirname(__file__), "..", "..", "conf", "experiment")))],
                         ids=lambda o: " ".join(o) or "default")
def test_every_preset_passes_its_own_domains(overrides):
    validated(_compose(*overrides, "observation=somewhere"))


# The issue's examples, through the composed config as `fgs run` checks it: each is refused in one
# line naming the option and its range (before: accepted with exit 0, or a message that did not
# name the option: "float division by zero", "the scene has no objects", IndexError, ZeroDivisionError).
@pytest.mark.parametrize("overrides, message", [
    (["planner.collision_margin=-0.01"], "planner.collision_margin=-0.01: must be at least 0"),
    (["scorer.lam=nan"], "scorer.lam=nan: must be at least 0"),
    (["+scorer.weights.fcl=inf"], "scorer.weights.fcl=inf: must be at least 0"),
    (["scorer=constraints", "+scorer.weights.inside=nan"], "scorer.weights.inside=nan: must be at least 0"),
    (["env.suction_max_force_n=-5"], "env.suction_max_force_n=-5.0: must be at least 0"),
    (["env.collision_force_threshold_n=-1"], "env.collision_force_threshold_n=-1.0: must be at least 0"),
    (["env.settle_time_s=-1"], "env.settle_time_s=-1.0: must be at least 0"),
    (["env.reset_settle_s=-0.5"], "env.reset_settle_s=-0.5: must be at least 0"),
    (["env.calibration_noise_m=nan"], "env.calibration_noise_m=nan: must be at least 0"),
    (["env.calibration_noise_deg=inf"], "env.calibration_noise_deg=inf: must be at least 0"),
    (["representation=pointcloud", "representation.min_object_voxels=-3"], "representation.min_object_voxels=-3: must be greater than 0"),
    (["env=sim_nomask", "detector.min_mask_px=-1"], "detector.min_mask_px=-1: must be at least 0"),
    (["planner.tilts_deg=[-15.0,30.0]"], "planner.tilts_deg[0]=-15.0: must be in [0, 90)"),
    (["level_cameras.max_tilt_deg=-3"], "level_cameras.max_tilt_deg=-3: must be at least 0"),
    (["grounder=llm", "grounder.timeout_s=0"], "grounder.timeout_s=0.0: must be greater than 0"),
    (["grounder=llm", "grounder.timeout_s=-5"], "grounder.timeout_s=-5.0: must be greater than 0"),
    (["grounder=llm", "grounder.timeout_s=nan"], "grounder.timeout_s=nan: must be greater than 0"),
    (["representation=pointcloud", "representation.voxel_size=0"], "representation.voxel_size=0.0: must be greater than 0"),
    (["representation=pointcloud", "representation.feature_temperature=0"], "representation.feature_temperature=0.0: must be greater than 0"),
    (["sampler=free_space", "sampler.cell_m=0"], "sampler.cell_m=0.0: must be greater than 0"),
    (["sampler=grid", "sampler.yaw_steps=0"], "sampler.yaw_steps=0: must be greater than 0"),
    (["planner.dt=0"], "planner.dt=0.0: must be greater than 0"),
    (["planner.max_grasps=0"], "planner.max_grasps=0: must be greater than 0"),
    (["env.num_cameras=0"], "env.num_cameras=0: must be greater than 0"),
    (["env=sim_clutter", "env.clutter.num_objects=[0,14]"], "env.clutter.num_objects[0]=0: must be greater than 0"),
    (["env.physics_hz=0"], "env.physics_hz=0: must be greater than 0"),
    (["planner.velocity_scale=1.5"], "planner.velocity_scale=1.5: must be in (0, 1]"),
    (["robot.max_joint_velocity=0"], "robot.max_joint_velocity=0.0: must be greater than 0"),
    (["detection.name_match_m=-0.1"], "detection.name_match_m=-0.1: must be greater than 0"),
    (["refine_cameras.robot_spacing_m=0"], "refine_cameras.robot_spacing_m=0: must be greater than 0"),
])
def test_the_issues_values_are_refused_naming_the_option_and_its_range(overrides, message):
    with pytest.raises(FgsError) as e:
        validated(_with(overrides))
    assert str(e.value) == message


def test_the_cli_prints_the_refusal_in_one_line_before_anything_is_built(tmp_path):
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-m", "fgs_core.app.cli", "run", "planner.collision_margin=-0.01", f"hydra.run.dir={tmp_path}"],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 2, out.stderr[-500:]
    assert out.stderr.strip().splitlines()[-1] == "fgs: error: planner.collision_margin=-0.01: must be at least 0"
    assert "Traceback" not in out.stderr and not (tmp_path / "episode.json").exists()


def test_a_component_built_in_python_is_checked_too():
    from fgs_samplers.free_space import FreeSpaceSampler

    with pytest.raises(ConfigError, match=r"^sampler=free_space: cell_m=0.0: must be greater than 0$"):
        FreeSpaceSampler(cell_m=0.0)
    assert FreeSpaceSampler(cell_m=0.02).options.cell_m == 0.02


# ----------------------------------------------------------------------------- shapes and orders
# Limits a single number cannot say (issue 32): a point of three numbers, a [low, high] pair, an
# option that must stay below another. The walk tries every declared one.

def _shaped(cls):
    return [(f, domain_of(f)) for f, shape, _ in numeric_fields(cls) if shape == "seq" and domain_of(f) and (domain_of(f).length or domain_of(f).pair)]


@pytest.mark.parametrize("cls", [c for c in _all_classes() if _shaped(c) or getattr(c, "option_order", ())], ids=lambda c: c.__name__)
def test_a_wrong_length_a_reversed_pair_and_a_crossed_order_are_refused_in_one_line(cls):
    defaults = dataclasses.asdict(cls())
    for f, d in _shaped(cls):
        default = list(defaults[f.name])
        short = default[:-1] or [1.0, 2.0, 3.0, 4.0, 5.0]
        with pytest.raises(ConfigError) as err:
            check_values(cls, {**defaults, f.name: short}, "x.")
        msg = str(err.value)
        assert "\n" not in msg and msg.startswith(f"x.{f.name}=") and ("numbers" in msg or "pair" in msg), msg
        if d.pair and default[0] < default[1]:
            with pytest.raises(ConfigError, match=rf"^x\.{f.name}=\[.*\]: must be a \[low, high\] pair with low <= high$"):
                check_values(cls, {**defaults, f.name: default[::-1]}, "x.")
    for below, above in getattr(cls, "option_order", ()):
        crossed = {**defaults, below: defaults[above], above: defaults[below]}
        with pytest.raises(ConfigError, match=rf"^x\.{below}=.* must be below x\.{above}="):
            check_values(cls, crossed, "x.")


@pytest.mark.parametrize("overrides, message", [
    (["env.depth_noise_model.hole_radius_px=[3,1]"], "env.depth_noise_model.hole_radius_px=[3, 1]: must be a [low, high] pair with low <= high"),
    (["env.camera_target=[0.5]"], "env.camera_target=[0.5]: must be 3 numbers, got 1"),
    (["env.near_m=5"], "env.near_m=5.0 must be below env.far_m=4.0"),
    (["env.depth_noise_model.min_range_m=5"], "env.depth_noise_model.min_range_m=5.0 must be below env.depth_noise_model.max_range_m=3.0"),
    (["env=sim_clutter", "env.clutter.num_objects=[9,3]"], "env.clutter.num_objects=[9, 3]: must be a [low, high] pair"),
])
def test_the_composed_config_refuses_shapes_and_orders_naming_the_option(overrides, message):
    with pytest.raises(FgsError) as err:
        validated(_compose(*overrides))
    assert str(err.value).startswith(message), str(err.value)
