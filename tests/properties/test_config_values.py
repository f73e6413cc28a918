"""Property test of the composed config (issue 32): any option of a composed config set to a
random value, as an override would set it, is either taken or refused in one printable line
naming the option (``fgs_core.app.commands.composition_error`` for what Hydra cannot merge,
``validated`` for what the declared domains refuse), never another exception."""

from __future__ import annotations

import copy
import os

import pytest
from hydra import compose, initialize_config_module
from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.errors import ConfigCompositionException
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from omegaconf import OmegaConf
from omegaconf.errors import OmegaConfBaseException

from fgs_core.app.commands import composition_error, validated
from fgs_core.errors import FgsError
from fgs_core.registry import get_plugin_system, register_configs

EXAMPLES = int(os.environ.get("FGS_PROPERTY_EXAMPLES", "1500"))
SETTINGS = settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
PRESETS = [[], ["env=sim_clutter", "representation=pointcloud", "experiment=clutter"], ["grounder=llm", "planner=ompl", "sampler=cem"]]
VALUES = st.one_of(
    st.sampled_from(["nan", "inf", "-inf", "-1", "0", "1e9", "-1e-9", "abc", "null", "true", "[]", "[1]", "[1,2]", "[2,1]", "[a,b,c]",
                     "{}", "{a:1}", "''", "'\\x1b[2J'", "[nan,1]", "[1,2,3,4,5]"]),
    st.integers(-10**6, 10**6).map(str), st.floats(allow_nan=False, allow_infinity=False, width=32).map(repr),
)
PARSER = OverridesParser.create()


@pytest.fixture(scope="module")
def composed():
    register_configs(get_plugin_system())
    out = []
    with initialize_config_module(config_module="fgs_conf", version_base="1.3"):
        for overrides in PRESETS:
            out.append(compose("config", overrides=overrides))
    return out


def _leaves(node, prefix=""):
    """The dotted keys of a config's values (lists as a whole: an override sets a list)."""
    for k, v in node.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            yield from _leaves(v, key + ".")
        elif not str(k).startswith("_"):
            yield key


@SETTINGS
@given(data=st.data())
def test_any_option_set_to_any_value_is_taken_or_one_line(composed, data):
    k = data.draw(st.integers(0, len(composed) - 1))
    cfg = copy.deepcopy(composed[k])
    keys = sorted(_leaves(OmegaConf.to_container(cfg, resolve=False)))
    key = data.draw(st.sampled_from(keys))
    text = f"{key}={data.draw(VALUES)}"
    value = PARSER.parse_override(text).value()
    try:
        OmegaConf.update(cfg, key, value, merge=False)  # what Hydra does with the override
    except OmegaConfBaseException as cause:
        exc = ConfigCompositionException(f"Error merging override {text}")
        exc.__cause__ = cause
        line = composition_error(exc)
        assert line.isprintable() and line.startswith(text.split("=", 1)[0]), line
        return
    try:
        validated(cfg)
    except FgsError as exc:
        msg = str(exc)
        assert "\n" not in msg and msg, msg
