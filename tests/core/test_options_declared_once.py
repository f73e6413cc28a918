"""Each component's options are declared by its config dataclass: an implementation that
declares them again may not give another default (the drift this guards against: the OMPL
planner's joint_window was np.pi in its __init__ and 3.14159 in its config)."""

import dataclasses
import importlib
import inspect

import pytest

from fgs_core.config import component_options
from fgs_core.errors import ConfigError
from fgs_core.registry import get_plugin_system

# the components whose __init__ takes **options only, read through fgs_core.config.component_options
DECLARED_ONCE = {("planner", "placo"), ("planner", "ompl"), ("planner", "placo_ompl"),
                 ("scorer", "constraints"), ("scorer", "workspace"), ("scorer", "support"), ("scorer", "fcl"), ("scorer", "pybullet"),
                 ("sampler", "uniform"), ("sampler", "sobol"), ("sampler", "grid"), ("sampler", "cem"), ("sampler", "rekep"),
                 ("features", "sim_detector"), ("features", "clip"), ("features", "dinov2"), ("labeller", "clip"), ("labeller", "sim"),
                 ("labeller", "human_viewer"), ("representation", "pointcloud"), ("grounder", "rule"), ("grounder", "llm"),
                 ("selector", "human"), ("selector", "oracle"), ("selector", "human_viewer"),
                 ("detector", "owlv2_sam"), ("detector", "grounding_dino_sam"), ("detector", "sam_auto"), ("env", "recorded"), ("env", "ur_rtde"),
                 ("scorer", "composite")}


def _nothing(v):
    return v is None or (isinstance(v, (dict, list, tuple)) and len(v) == 0)


def _implementation(info):
    module, _, name = info.target.rpartition(".")
    try:
        return getattr(importlib.import_module(module), name)
    except ImportError as exc:  # an optional extra that is not installed here
        pytest.skip(f"{info.kind}/{info.name}: {exc}")


@pytest.mark.parametrize("info", get_plugin_system().registry.all(), ids=lambda i: f"{i.kind}/{i.name}")
def test_no_option_has_two_different_defaults(info):
    impl = _implementation(info)
    params = {n: p for n, p in inspect.signature(impl.__init__ if inspect.isclass(impl) else impl).parameters.items()
              if p.kind not in (p.VAR_KEYWORD, p.VAR_POSITIONAL)}  # **options is the one declaration's way in
    fields = {f.name: f for f in dataclasses.fields(info.config_class) if f.name != "_target_"}
    for name, p in params.items():
        if name not in fields or p.default is inspect.Parameter.empty:
            continue
        f = fields[name]
        default = f.default if f.default is not dataclasses.MISSING else f.default_factory()
        if isinstance(default, str) and default.startswith("${"):
            continue  # an interpolation (env=recorded's observation: the top-level key): Hydra resolves it
        same = p.default == default or (isinstance(p.default, (tuple, list)) and list(p.default) == list(default))
        assert same or (_nothing(p.default) and _nothing(default)), f"{info.kind}/{info.name}.{name}: {p.default!r} in __init__, {default!r} in its config"
    if (info.kind, info.name) in DECLARED_ONCE:
        assert not [n for n in params if n in fields], f"{info.kind}/{info.name} declares its options again in __init__"


def test_component_options_types_and_names_what_is_wrong():
    @dataclasses.dataclass
    class Cfg:
        _target_: str = "x.Y"
        steps: int = 3
        gain: float = 0.5
        names: list = dataclasses.field(default_factory=list)

    o = component_options(Cfg, {"_target_": "x.Y", "steps": "7", "names": ("a",)}, "sampler=mine")
    assert o.steps == 7 and o.gain == 0.5 and o.names == ["a"]
    with pytest.raises(ConfigError, match=r"sampler=mine: unknown option\(s\) \['stpes'\]; valid options: steps, gain, names"):
        component_options(Cfg, {"stpes": 1}, "sampler=mine")
    with pytest.raises(ConfigError, match="sampler=mine: option 'gain'"):
        component_options(Cfg, {"gain": "high"}, "sampler=mine")


# ----------------------------------------------------------------------------- one declaration per option
# The options issue 30 found declared more than once, each now declared in one place: a test per
# place that used to repeat it, failing when a second declaration (and so a second default) returns.

def _yaml(path):
    import os

    import yaml

    import fgs_conf

    with open(os.path.join(os.path.dirname(fgs_conf.__file__), path)) as f:
        return yaml.safe_load(f) or {}


def _defaults(cls):
    out = {}
    for f in dataclasses.fields(cls):
        if f.default is not dataclasses.MISSING:
            out[f.name] = f.default
        elif f.default_factory is not dataclasses.MISSING:
            v = f.default_factory()
            out[f.name] = _defaults(type(v)) if dataclasses.is_dataclass(v) else v
    return out


def _restated(preset, defaults, path=""):
    """The keys of ``preset`` that restate a default of the schema (a second declaration)."""
    out = []
    for k, v in preset.items():
        if k not in defaults:
            continue
        if isinstance(v, dict) and isinstance(defaults[k], dict):
            out += _restated(v, defaults[k], f"{path}{k}.")
        elif v == defaults[k] or (isinstance(v, list) and list(v) == list(defaults[k] or [])):
            out.append(f"{path}{k}={v!r}")
    return out


def test_the_root_config_values_are_declared_in_the_schema_only():
    """conf/config.yaml selects the groups; seed, num_candidates, detection.*, level_cameras.* ...
    are declared (with their units and domains) in fgs_core.config.RootConfig alone."""
    from fgs_core.config import RootConfig

    root = _yaml("config.yaml")
    assert set(root) <= {"defaults", "hydra"}, f"conf/config.yaml declares root options again: {sorted(set(root) - {'defaults', 'hydra'})}"
    assert {f.name for f in dataclasses.fields(RootConfig)} >= {"seed", "num_candidates", "detection", "level_cameras", "refine_cameras"}


def test_no_preset_restates_a_default_of_its_schema():
    """A preset sets only what it changes: a preset value equal to its schema's default is the
    same option declared twice (and drifts when one of them changes)."""
    import os

    import fgs_conf
    from fgs_core.config import RobotConfig, RootConfig

    conf = os.path.dirname(fgs_conf.__file__)
    sim = get_plugin_system().registry.get("env", "sim").config_class
    found = []
    for group, schema in (("env", sim), ("robot", RobotConfig), ("experiment", RootConfig)):
        for name in sorted(os.listdir(os.path.join(conf, group))):
            if name.endswith(".yaml"):
                preset = {k: v for k, v in _yaml(f"{group}/{name}").items() if k != "defaults"}
                found += [f"{group}/{name}: {r}" for r in _restated(preset, _defaults(schema))]
    assert not found, found


def test_the_region_options_are_declared_once_in_RegionOptions():
    from fgs_core.relations import RegionOptions
    from fgs_samplers.region import target_region

    region = {f.name for f in dataclasses.fields(RegionOptions)}
    for info in get_plugin_system().registry.all():
        # a sampler drawing over the target region (rekep's own `clearance` is another quantity)
        if info.kind == "sampler" and len(region & {f.name for f in dataclasses.fields(info.config_class)}) >= 3:
            assert issubclass(info.config_class, RegionOptions), f"sampler/{info.name} declares region options of its own"
    params = set(inspect.signature(target_region).parameters)
    assert not params & region, f"target_region declares region options again: {sorted(params & region)}"


def test_the_matcher_takes_the_grounders_options_without_defaults_of_its_own():
    from fgs_grounders.config import RuleGrounderConfig
    from fgs_grounders.matching import ObjectMatcher

    shared = {"encoder": "text_encoder", "min_score": "min_score", "margin": "ambiguity_margin", "pick_best": "pick_best",
              "confidence_margin": "confidence_margin"}
    fields = {f.name: f for f in dataclasses.fields(ObjectMatcher)}
    grounder = {f.name for f in dataclasses.fields(RuleGrounderConfig)}
    for mine, theirs in shared.items():
        assert theirs in grounder
        f = fields[mine]
        assert f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING, f"ObjectMatcher.{mine} has a default of its own"


def test_the_viewers_host_and_port_are_declared_once():
    from fgs_viewer import app, config, select

    for cls in (config.ViewerSelectorConfig, config.ViewerLabellerConfig, config.ViewerSettings):
        assert issubclass(cls, config.ViewerAddress)
    for fn in (app.ForecastViewer.__init__, app.serve_path, app.name_run_dir, select.live_viewer):
        p = inspect.signature(fn).parameters
        assert (p["host"].default, p["port"].default) == (config.ViewerAddress.host, config.ViewerAddress.port), fn
