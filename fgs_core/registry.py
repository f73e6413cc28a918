"""Plugin discovery and the bridge from registered components to Hydra's ConfigStore.

Plugins are modules named by the ``fgs.plugins`` entry-point group (first-party ones too) and
by the ``FGS_PLUGINS`` environment variable (``module,module``); ``FGS_DISABLE_PLUGIN_AUTOLOAD=1``
turns entry-point loading off, as ``PYTEST_DISABLE_PLUGIN_AUTOLOAD`` does for pytest.
"""

from __future__ import annotations

import dataclasses
import importlib
import importlib.metadata as importlib_metadata
import os
import threading
import warnings
from dataclasses import dataclass
from typing import Any

import pluggy

from fgs_core import builtin, hookspecs
from fgs_core.config import NoLogSettings, RobotConfig, RootConfig
from fgs_core.errors import ConfigError, ObservationError
from fgs_core.interfaces import KINDS
from fgs_core.types import Observation

ENTRY_POINT_GROUP = "fgs.plugins"
ENV_DISABLE_AUTOLOAD = "FGS_DISABLE_PLUGIN_AUTOLOAD"
ENV_PLUGINS = "FGS_PLUGINS"


@dataclass(frozen=True)
class ComponentInfo:
    """One registered component: its kind, name, config class and where it came from."""

    kind: str
    name: str
    config_class: type
    plugin: str
    distribution: str
    version: str

    @property
    def target(self) -> str:
        for f in dataclasses.fields(self.config_class):
            if f.name == "_target_":
                return str(f.default)
        return ""

    def to_json(self) -> dict:
        """The fields a listing shows, the config class as its ``_target_``."""
        return {"kind": self.kind, "name": self.name, "target": self.target, **{k: getattr(self, k) for k in ("plugin", "distribution", "version")}}


class ComponentRegistry:
    """Components by kind and name. Plugins add to it from ``fgs_register_components``."""

    def __init__(self) -> None:
        self._components: dict[tuple[str, str], ComponentInfo] = {}
        self._settings: dict[tuple[str, str], tuple[type, str]] = {}
        self._current_plugin: tuple[str, str, str] = ("<unknown>", "<unknown>", "")

    def add_settings(self, group: str, name: str, config_class: type) -> None:
        """Register a plugin's own settings (a dataclass, no ``_target_``) as the config group
        ``group`` (option ``name``), for the root config's defaults list to select; the root
        config declares the groups it selects (``fgs_core.config.RootConfig``)."""
        if group in KINDS or group not in {f.name for f in dataclasses.fields(RootConfig)}:
            raise ConfigError(
                f"plugin {self._current_plugin[0]!r}: settings group {group!r} is not one of the root config's "
                "settings groups (fgs_core.config.RootConfig)"
            )
        if not dataclasses.is_dataclass(config_class):
            raise ConfigError(f"settings {group}/{name}: {config_class!r} must be a dataclass")
        if (group, name) in self._settings:
            raise ConfigError(f"settings {group}/{name} registered twice: by {self._settings[(group, name)][1]} and by {self._current_plugin[0]}")
        self._settings[(group, name)] = (config_class, self._current_plugin[1])

    def settings(self) -> list[tuple[str, str, type, str]]:
        """(group, name, dataclass, distribution) of every registered settings group."""
        return [(g, n, c, d) for (g, n), (c, d) in sorted(self._settings.items())]

    def add(self, kind: str, name: str, config_class: type) -> None:
        """Register ``config_class`` (a dataclass with a string ``_target_``) as ``kind/name``."""
        if kind not in KINDS:
            raise ConfigError(f"plugin {self._current_plugin[0]!r} registers unknown kind {kind!r}; kinds are: {', '.join(KINDS)}")
        if not dataclasses.is_dataclass(config_class):
            raise ConfigError(f"{kind}/{name}: the config class {config_class!r} must be a dataclass")
        fields = {f.name: f for f in dataclasses.fields(config_class)}
        target = fields.get("_target_")
        if target is None or not isinstance(target.default, str):
            raise ConfigError(f"{kind}/{name}: the config class {config_class.__name__} needs a string _target_ field")
        key = (kind, name)
        if key in self._components:
            prev = self._components[key]
            raise ConfigError(
                f"component {kind}/{name} registered twice: by {prev.plugin} ({prev.distribution}) and by "
                f"{self._current_plugin[0]} ({self._current_plugin[1]}); rename one of them"
            )
        plugin, dist, version = self._current_plugin
        self._components[key] = ComponentInfo(kind, name, config_class, plugin, dist, version)

    def get(self, kind: str, name: str) -> ComponentInfo:
        try:
            return self._components[(kind, name)]
        except KeyError:
            raise ConfigError(f"no {kind} named {name!r}; available: {', '.join(self.names(kind)) or '(none)'}") from None

    def names(self, kind: str) -> list[str]:
        return sorted(n for (k, n) in self._components if k == kind)

    def build(self, kind: str, name: str, **options: Any) -> Any:
        """An instance of ``kind/name``: its config's defaults, ``options`` over them,
        instantiated by Hydra as ``fgs run`` would (the heavy imports happen here)."""
        from hydra.utils import instantiate
        from omegaconf import OmegaConf

        node = OmegaConf.merge(OmegaConf.structured(self.get(kind, name).config_class), options)
        return instantiate(node, _convert_="all")

    def all(self) -> list[ComponentInfo]:
        return sorted(self._components.values(), key=lambda c: (KINDS.index(c.kind), c.name))

    def __contains__(self, key: tuple[str, str]) -> bool:
        return key in self._components


@dataclass
class PluginSystem:
    """The plugin manager, the component registry and the list of loaded plugins."""

    pm: pluggy.PluginManager
    registry: ComponentRegistry
    plugins: list[dict]
    broken: list[dict] = dataclasses.field(default_factory=list)

    @property
    def hook(self) -> Any:
        return self.pm.hook

    def offered(self, hook_name: str) -> list[tuple[str, Any]]:
        """(plugin name, result) of every plain implementation of a contribution hook
        (``fgs_text_encoders``, ``fgs_relations``, ``fgs_add_commands``), in registration
        order (pluggy calls them in reverse); wrappers and None results are left out."""
        out = []
        for impl in getattr(self.pm.hook, hook_name).get_hookimpls():
            if impl.hookwrapper or getattr(impl, "wrapper", False):
                continue
            result = impl.function()
            if result is not None:
                out.append((impl.plugin_name, result))
        return out


_lock = threading.Lock()
_system: PluginSystem | None = None


def _distribution_of(module_name: str) -> tuple[str, str]:
    top = module_name.split(".")[0]
    try:
        dists = importlib_metadata.packages_distributions().get(top, [])
    except Exception:  # pragma: no cover - broken metadata
        dists = []
    for d in dists:
        try:
            return d, importlib_metadata.version(d)
        except importlib_metadata.PackageNotFoundError:
            continue
    return "<not installed>", ""


def _entry_point_plugins() -> list[tuple[str, str, str, str]]:
    """(name, module, distribution, version) for each entry point of the group."""
    out = []
    for ep in importlib_metadata.entry_points(group=ENTRY_POINT_GROUP):
        dist = getattr(ep, "dist", None)
        out.append((ep.name, ep.value, dist.metadata["Name"] if dist else "<unknown>", dist.version if dist else ""))
    return out


def _unknown_hooks(pm: pluggy.PluginManager, module: Any) -> list[str]:
    """The names of ``module``'s ``@hookimpl`` functions that match no hook specification,
    each with the closest specification's name when there is one."""
    import difflib

    known = sorted(n for n in dir(hookspecs) if n.startswith("fgs_"))
    out = []
    for caller in pm.get_hookcallers(module) or []:
        if caller.has_spec():
            continue
        close = difflib.get_close_matches(caller.name, known, n=1)
        out.append(f"{caller.name!r}" + (f" (did you mean {close[0]!r}?)" if close else f" (hooks: {', '.join(known)})"))
    return out


def build_plugin_system(extra_modules: list[str] | None = None, autoload: bool | None = None) -> PluginSystem:
    """Create a plugin manager, load plugins and collect their components (no global state)."""
    pm = pluggy.PluginManager(hookspecs.PROJECT_NAME)
    pm.add_hookspecs(hookspecs)
    pm.register(builtin, name="fgs_core.builtin")
    loaded: list[dict] = []
    if autoload is None:
        autoload = os.environ.get(ENV_DISABLE_AUTOLOAD, "").strip().lower() not in ("1", "true", "yes")
    sources: list[tuple[str, str, str, str]] = []
    if autoload:
        sources.extend(_entry_point_plugins())
    env_modules = [m.strip() for m in os.environ.get(ENV_PLUGINS, "").split(",") if m.strip()]
    for m in env_modules + list(extra_modules or []):
        dist, ver = _distribution_of(m)
        sources.append((m, m, dist, ver))
    registry = ComponentRegistry()
    broken: list[dict] = []
    seen: set[str] = set()
    for name, module_name, dist, version in sources:
        if module_name in seen:
            continue
        seen.add(module_name)
        try:
            module = importlib.import_module(module_name)
        except Exception as exc:
            # A broken plugin must not take the others down: warn, skip it, and say so in `fgs plugins`.
            message = (
                f"plugin {name!r} (module {module_name!r}, distribution {dist}) failed to import: {exc!r}; "
                f"its components are unavailable. Reinstall it, or set {ENV_DISABLE_AUTOLOAD}=1 to skip entry-point plugins."
            )
            warnings.warn(message, RuntimeWarning, stacklevel=2)
            broken.append({"name": name, "module": module_name, "distribution": dist, "error": repr(exc)})
            continue
        if pm.is_registered(module):
            continue
        pm.register(module, name=module_name)
        misspelled = _unknown_hooks(pm, module)
        if misspelled:
            # a hook implementation pluggy would never call (a misspelled name): refuse the plugin
            pm.unregister(module)
            message = f"plugin {name!r} (module {module_name!r}) implements unknown hook(s): " + "; ".join(misspelled)
            warnings.warn(message, RuntimeWarning, stacklevel=2)
            broken.append({"name": name, "module": module_name, "distribution": dist, "error": message})
            continue
        registry._current_plugin = (module_name, dist, version)
        impl = getattr(module, "fgs_register_components", None)
        if impl is not None:
            impl(registry=registry)
        loaded.append({"name": name, "module": module_name, "distribution": dist, "version": version})
    registry._current_plugin = ("<unknown>", "<unknown>", "")
    return PluginSystem(pm=pm, registry=registry, plugins=loaded, broken=broken)


def get_plugin_system(reload: bool = False) -> PluginSystem:
    """The process-wide plugin system, built on first use."""
    global _system
    with _lock:
        if _system is None or reload:
            _system = build_plugin_system()
        return _system


def register_configs(system: PluginSystem) -> None:
    """Put the root config's schema (``fgs_schema``) and the robot's (``robot/schema``, which
    every ``conf/robot/*.yaml`` extends) with the core's ``log=none``, every
    registered component (group = kind) and every plugin's settings group into Hydra's
    ConfigStore."""
    from hydra.core.config_store import ConfigStore

    cs = ConfigStore.instance()
    cs.store(name="fgs_schema", node=RootConfig, provider="forecast-gs")
    cs.store(group="robot", name="schema", node=RobotConfig, provider="forecast-gs")  # each conf/robot/*.yaml extends it
    cs.store(group="log", name="none", node=NoLogSettings, provider="forecast-gs")  # the default; plugins add others
    for info in system.registry.all():
        cs.store(group=info.kind, name=info.name, node=info.config_class, provider=info.distribution)
    for group, name, config_class, distribution in system.registry.settings():
        cs.store(group=group, name=name, node=config_class, provider=distribution)


def active_plugins(system: PluginSystem, choices: dict[str, str] | None = None) -> list[dict]:
    """The plugins and the selected component of each kind, with distributions and versions."""
    rows = []
    for p in system.plugins:
        rows.append({"type": "plugin", **p})
    for kind, name in (choices or {}).items():
        if kind in KINDS and (kind, name) in system.registry:
            rows.append({"type": "component", **system.registry.get(kind, name).to_json()})
    return rows


def load_recorded_observation(path: str, options: Any = None, system: PluginSystem | None = None,
                              fallback: Any = None, formats: tuple[str, ...] = ()) -> Any:
    """Load the recorded observation at ``path`` through the plugins' ``fgs_load_observation``
    loaders (the first that recognises it wins), then ``fallback(path, options)`` if given.
    ``ObservationError`` when the path is missing, when nobody recognises it (naming the
    plugins that load observations, and ``formats`` when given) or when a loader returns
    something other than an ``Observation``."""

    if not path:
        raise ObservationError("no observation path given: set observation=PATH (a capture folder or transforms.json)")
    path = os.path.expanduser(str(path))
    if not os.path.exists(path):
        raise ObservationError(f"observation {path!r} does not exist; give a capture folder or a transforms.json")
    system = system or get_plugin_system()
    obs = system.hook.fgs_load_observation(path=path, config=dict(options or {}))
    if obs is None and fallback is not None:
        obs = fallback(path, options)
    if obs is None:
        loaders = sorted({system.pm.get_name(impl.plugin) for impl in system.hook.fgs_load_observation.get_hookimpls()})
        known = "; known formats: " + "; ".join(formats) if formats else ""
        raise ObservationError(f"no observation loader recognises {path!r} (loaders from: {', '.join(loaders) or 'no plugin'}){known}")
    if not isinstance(obs, Observation):
        raise ObservationError(f"the loader for {path!r} returned {type(obs).__name__}, not an Observation")
    return obs
