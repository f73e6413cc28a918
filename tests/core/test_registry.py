import dataclasses
import sys
import textwrap

import pytest

from fgs_core.errors import ConfigError
from fgs_core.registry import ENV_DISABLE_AUTOLOAD, ENV_PLUGINS, ComponentRegistry, build_plugin_system, register_configs


@dataclasses.dataclass
class _Cfg:
    _target_: str = "x.Y"
    size: int = 3


@pytest.fixture
def plugin_module(tmp_path, monkeypatch):
    (tmp_path / "fgs_test_plugin_mod.py").write_text(
        textwrap.dedent(
            """
            import dataclasses
            from fgs_core import hookimpl

            @dataclasses.dataclass
            class SelCfg:
                _target_: str = "fgs_test_plugin_mod.Sel"
                bias: float = 0.0

            class Sel:
                def __init__(self, bias=0.0):
                    self.bias = bias
                def select(self, forecast, context):
                    return forecast.feasible_ranking[0] if forecast.feasible_ranking else None

            @hookimpl
            def fgs_register_components(registry):
                registry.add("selector", "test_first", SelCfg)
            """
        )
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    yield "fgs_test_plugin_mod"
    sys.modules.pop("fgs_test_plugin_mod", None)


def test_registry_rejects_bad_registrations():
    reg = ComponentRegistry()
    with pytest.raises(ConfigError, match="unknown kind"):
        reg.add("gripper", "x", _Cfg)
    with pytest.raises(ConfigError, match="dataclass"):
        reg.add("scorer", "x", object)
    reg.add("scorer", "x", _Cfg)
    with pytest.raises(ConfigError, match="registered twice"):
        reg.add("scorer", "x", _Cfg)
    with pytest.raises(ConfigError, match="available: x"):
        reg.get("scorer", "nope")


def test_fgs_plugins_env_loads_a_module(plugin_module, monkeypatch):
    monkeypatch.setenv(ENV_DISABLE_AUTOLOAD, "1")
    monkeypatch.setenv(ENV_PLUGINS, plugin_module)
    system = build_plugin_system()
    assert system.registry.names("selector") == ["test_first"]
    assert [p["module"] for p in system.plugins] == [plugin_module]


def test_disable_autoload_skips_entry_points(monkeypatch):
    monkeypatch.setenv(ENV_DISABLE_AUTOLOAD, "1")
    monkeypatch.delenv(ENV_PLUGINS, raising=False)
    assert build_plugin_system().registry.all() == []


def test_entry_point_plugins_register_every_kind(monkeypatch):
    monkeypatch.delenv(ENV_DISABLE_AUTOLOAD, raising=False)
    system = build_plugin_system()
    from fgs_core.interfaces import KINDS

    missing = [k for k in KINDS if not system.registry.names(k)]
    assert not missing, f"no first-party component of kind(s) {missing}; broken: {system.broken}"
    assert all(c.distribution == "forecast-gs" for c in system.registry.all() if c.plugin.startswith("fgs_"))


def test_a_broken_plugin_is_reported_not_fatal(tmp_path, monkeypatch):
    (tmp_path / "fgs_broken_mod.py").write_text("raise RuntimeError('boom')\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setenv(ENV_DISABLE_AUTOLOAD, "1")
    monkeypatch.setenv(ENV_PLUGINS, "fgs_broken_mod")
    with pytest.warns(RuntimeWarning, match="boom"):
        system = build_plugin_system()
    assert system.broken and system.broken[0]["module"] == "fgs_broken_mod"


def test_components_land_in_the_config_store(plugin_module, monkeypatch):
    from hydra.core.config_store import ConfigStore

    monkeypatch.setenv(ENV_DISABLE_AUTOLOAD, "1")
    monkeypatch.setenv(ENV_PLUGINS, plugin_module)
    register_configs(build_plugin_system())
    node = ConfigStore.instance().load("selector/test_first.yaml").node
    assert node["_target_"] == "fgs_test_plugin_mod.Sel" and node["bias"] == 0.0


def test_a_misspelled_hook_refuses_the_plugin_and_names_the_hook_meant(tmp_path, monkeypatch):
    (tmp_path / "typo_plugin.py").write_text(
        "from fgs_core.hookspecs import hookimpl\n\n@hookimpl\ndef fgs_after_stag(stage, result, context, elapsed_s):\n    pass\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    with pytest.warns(RuntimeWarning, match="unknown hook"):
        system = build_plugin_system(extra_modules=["typo_plugin"], autoload=False)
    assert [b["module"] for b in system.broken] == ["typo_plugin"]
    assert "'fgs_after_stag' (did you mean 'fgs_after_stage'?)" in system.broken[0]["error"]
    assert "typo_plugin" not in [p["module"] for p in system.plugins]
