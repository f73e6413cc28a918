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
