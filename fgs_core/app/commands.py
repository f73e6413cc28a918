"""Commands that plugins add to ``fgs``, and the helpers a command uses.

A plugin adds a command by implementing ``fgs_add_commands`` (``fgs_core/hookspecs.py``) and
returning :class:`Command` objects. The helpers below give a plugin's command the conventions
of the built-in ones: ``error`` for the one-line ``fgs: error: ...`` message, and
``hydra_command`` (with ``plugin_system``, ``run_dir``, ``choices``, ``save_plugins``,
``validated``) for a command that takes Hydra overrides like ``fgs run``.

This module imports nothing heavy and no plugin.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from typing import Any, Callable, Iterable, NoReturn

from fgs_core.errors import ConfigError, FgsError
from fgs_core.hookspecs import Command
from fgs_core.interfaces import KINDS

__all__ = [
    "collect_commands", "error", "hydra_command", "hydra_help", "plugin_system",
    "run_dir", "choices", "save_plugins", "validated",
]


def collect_commands(system: Any, builtin: Iterable[str]) -> "dict[str, tuple[Command, str]]":
    """The commands of every loaded plugin by name, as ``(command, plugin module)``, in the
    order the plugins were loaded. A plugin that returns something other than Command objects,
    or a name that a built-in command or another plugin has already, is a ``ConfigError``
    naming the plugin(s)."""
    taken = set(builtin)
    out: dict[str, tuple[Command, str]] = {}
    for plugin, result in system.offered("fgs_add_commands"):  # in registration order
        if isinstance(result, Command) or not isinstance(result, (list, tuple)):
            raise ConfigError(f"plugin {plugin!r}: fgs_add_commands must return a list of fgs_core.hookspecs.Command, got {type(result).__name__}")
        for command in result:
            if not isinstance(command, Command):
                raise ConfigError(f"plugin {plugin!r}: fgs_add_commands returned {command!r}, not a fgs_core.hookspecs.Command")
            name = command.name
            if not isinstance(name, str) or not name or name.startswith("-") or any(c.isspace() for c in name):
                raise ConfigError(f"plugin {plugin!r} adds a command named {name!r}; a name is one word, not starting with '-'")
            if name in taken:
                raise ConfigError(f"plugin {plugin!r} adds the command {name!r}, a built-in command of fgs; rename it")
            if name in out:
                raise ConfigError(f"command {name!r} added twice: by plugin {out[name][1]!r} and by plugin {plugin!r}; rename one of them")
            out[name] = (command, plugin)
    return out


def error(msg: str, code: int = 2) -> NoReturn:
    """Print ``fgs: error: MSG`` on stderr and exit with ``code``: the CLI's one-line error.
    Outside a Hydra app raising an ``FgsError`` does the same; inside one (a ``hydra_command``
    task) call this instead, or Hydra reports the exception with a traceback."""
    print(f"fgs: error: {msg}", file=sys.stderr)
    sys.exit(code)


def plugin_system():
    """The process-wide plugin system, with every component in Hydra's ConfigStore."""
    from fgs_core.registry import get_plugin_system, register_configs

    system = get_plugin_system()
    register_configs(system)
    return system


_HYDRA_HELP = """Overrides (Hydra):
  KEY=VALUE              set a value, e.g. seed=3 num_candidates=128
  GROUP=OPTION           pick a component, e.g. planner=placo sampler=sobol
  -m / --multirun        sweep: sampler=uniform,grid seed=0,1 (add hydra/launcher=joblib for parallel jobs)
  --cfg job              print the composed config and exit
  hydra.run.dir=DIR      where the run writes its files
"""


def _groups_help() -> str:
    from fgs_core.registry import get_plugin_system

    reg = get_plugin_system().registry
    lines = ["Component groups (GROUP=OPTION):"]
    for kind in KINDS:
        lines.append(f"  {kind:<15} {', '.join(reg.names(kind)) or '(none installed)'}")
    import fgs_conf

    conf_dir = os.path.dirname(fgs_conf.__file__)
    for group in ("task", "robot", "experiment"):
        d = os.path.join(conf_dir, group)
        names = sorted(f[:-5] for f in os.listdir(d) if f.endswith(".yaml")) if os.path.isdir(d) else []
        lines.append(f"  {group:<15} {', '.join(names) or '(none)'}")
    return "\n".join(lines)


def hydra_help(usage: str, description: str) -> str:
    """The ``--help`` text of a Hydra command: usage, description, override syntax, component groups."""
    return f"usage: {usage}\n\n{description}\n\n{_HYDRA_HELP}\n{_groups_help()}"


_VALUE_OPTIONS = {"--cfg", "-c", "--package", "-p", "--config-path", "-cp", "--config-name", "-cn", "--config-dir", "-cd", "--experimental-rerun"}
_INFO_CHOICES = {"all", "config", "defaults", "defaults-tree", "plugins", "searchpath"}


def options_then_overrides(argv: list[str]) -> list[str]:
    """Hydra's argparse takes the positional overrides in one run, so put every option (with
    its value) before every override: `fgs run -m a=1 --cfg job b=2` then parses."""
    options, overrides, i = [], [], 0
    while i < len(argv):
        a = argv[i]
        if a.startswith("-"):
            options.append(a)
            takes = a in _VALUE_OPTIONS or (a == "--info" and i + 1 < len(argv) and argv[i + 1] in _INFO_CHOICES)
            if takes and "=" not in a and i + 1 < len(argv):
                options.append(argv[i + 1])
                i += 1
        else:
            overrides.append(a)
        i += 1
    return options + overrides


def task_file_overrides(argv: list[str]) -> list[str]:
    """``task=path/to/file.yaml`` (or a comma list of files and names in a multirun): each file
    is linked as ``task/<stem>.yaml`` into a folder of its own that joins ``hydra.searchpath``,
    and the override names the stem. The simulator then finds the file through the search path
    and resolves the task's relative mesh paths from the file's own folder."""
    import hashlib
    import tempfile

    out, extra = [], []
    for a in argv:
        key, sep, value = a.partition("=")
        if not sep or key.lstrip("+~") != "task" or not any(v.strip().endswith((".yaml", ".yml")) or os.sep in v for v in value.split(",")):
            out.append(a)
            continue
        names = []
        for v in (x.strip() for x in value.split(",")):
            if not (v.endswith((".yaml", ".yml")) or os.sep in v):
                names.append(v)
                continue
            path = os.path.abspath(os.path.expanduser(v))
            if not os.path.isfile(path):
                error(f"task={v}: no such task file ({path}); give a task name (fgs run --help lists them) or a YAML file")
            stem = os.path.splitext(os.path.basename(path))[0]
            if stem in names:
                error(f"task={value}: two task files are both called {stem!r}; rename one")
            folder = os.path.join(tempfile.gettempdir(), f"fgs-tasks-{os.getuid()}", hashlib.sha1(path.encode()).hexdigest()[:12])
            os.makedirs(os.path.join(folder, "task"), exist_ok=True)
            link = os.path.join(folder, "task", f"{stem}.yaml")
            if os.path.islink(link) and os.readlink(link) != path:
                os.remove(link)
            if not os.path.lexists(link):
                os.symlink(path, link)
            extra.append(folder)
            names.append(stem)
        out.append(f"{key}={','.join(names)}")
    if not extra:
        return out
    paths = ",".join(f"file://{f}" for f in dict.fromkeys(extra))
    for i, a in enumerate(out):
        key, _, value = a.partition("=")
        if key.lstrip("+") == "hydra.searchpath" and value.startswith("[") and value.endswith("]"):
            inner = value[1:-1].strip()
            out[i] = f"{key}=[{inner + ',' if inner else ''}{paths}]"
            return out
    return out + [f"hydra.searchpath=[{paths}]"]


def _check_output_dirs(argv: list[str]) -> None:
    """Refuse a ``hydra.run.dir``/``hydra.sweep.dir`` that cannot be a writable folder (a file on
    its path, a folder that cannot be written) in one line, before Hydra trips over it."""
    for a in argv:
        key, sep, value = a.partition("=")
        if not sep or key.lstrip("+") not in ("hydra.run.dir", "hydra.sweep.dir") or "${" in value or not value:
            continue
        p = os.path.abspath(os.path.expanduser(value))
        while not os.path.exists(p) and os.path.dirname(p) != p:
            p = os.path.dirname(p)
        if not os.path.isdir(p):
            error(f"{key}={value}: {p} is a file, not a folder; choose another folder")
        if not os.access(p, os.W_OK | os.X_OK):
            error(f"{key}={value}: the folder {p} cannot be written; choose another folder")


CLUSTER_EXTRA = "pip install 'forecast-gs[cluster]'"

# The launchers of the cluster extra (docs/multirun.md) and the module each one needs.
_CLUSTER_LAUNCHERS = {
    "submitit_local": "hydra_plugins.hydra_submitit_launcher",
    "submitit_slurm": "hydra_plugins.hydra_submitit_launcher",
    "fgs_ray": "ray",
}


def register_ray_launcher() -> None:
    """Make ``hydra/launcher=fgs_ray`` known to Hydra however forecast-gs was installed (Hydra's
    own scan of the ``hydra_plugins`` namespace misses it in an editable install)."""
    try:
        from hydra_plugins.fgs_ray_launcher.ray_launcher import RayLauncher
    except ImportError:
        return
    from hydra.core.plugins import Plugins

    Plugins.instance().register(RayLauncher)


def _importable(module: str) -> bool:
    import importlib
    import importlib.util

    if "." in module:  # a Hydra plugin: what Hydra's scan of the namespace finds
        try:
            return importlib.util.find_spec(module) is not None
        except ImportError:
            return False
    try:
        importlib.import_module(module)
    except ImportError:
        return False
    return True


def missing_launcher(argv: list[str]) -> str | None:
    """The line to add to Hydra's error when ``argv`` selects a launcher of the cluster extra
    that is not installed (or hydra-ray-launcher's, which cannot be installed beside ours)."""
    for a in argv:
        key, sep, value = a.partition("=")
        if not sep or key.lstrip("+~") != "hydra/launcher":
            continue
        value = value.strip()
        if value in ("ray", "ray_aws"):
            return (f"hydra/launcher={value} is hydra-ray-launcher's, which cannot be installed beside forecast-gs's pins "
                    f"(it needs cloudpickle<3 or hydra-core>=1.4); forecast-gs's Ray launcher is hydra/launcher=fgs_ray: {CLUSTER_EXTRA}")
        module = _CLUSTER_LAUNCHERS.get(value)
        if module is not None and not _importable(module):
            return f"hydra/launcher={value} needs the cluster extra of forecast-gs, which is not installed: {CLUSTER_EXTRA}"
    return None


def hydra_app(task_fn: Callable[[Any], None], job_name: str, argv: list[str]) -> None:
    """Run ``task_fn(cfg)`` as a Hydra app over ``conf/config.yaml`` with ``argv`` (overrides, -m, --cfg...)."""
    import hydra

    plugin_system()
    register_ray_launcher()
    _check_output_dirs(argv)
    argv = task_file_overrides(argv)
    ours = [] if any(a.startswith("hydra.job.name=") for a in argv) else [f"hydra.job.name={job_name}"]
    sys.argv = [f"fgs-{job_name}"] + options_then_overrides(argv + ours)
    app = hydra.main(version_base="1.3", config_path="pkg://fgs_conf", config_name="config")(task_fn)
    try:
        app()
    except ValueError as exc:  # Hydra's own usage errors (e.g. --cfg together with -m)
        error(str(exc))
    except SystemExit as exc:  # Hydra has printed its error; say which extra a missing launcher comes with
        if exc.code not in (0, None):
            line = missing_launcher(argv)
            if line:
                print(f"fgs: {line}", file=sys.stderr)
        raise


def hydra_command(task_fn: Callable[[Any], None], name: str, argv: list[str], usage: str, description: str) -> None:
    """A command over Hydra overrides, as ``fgs run``: ``-h``/``--help`` prints ``hydra_help``,
    otherwise ``task_fn(cfg)`` runs on the composed config in its run directory (``run_dir()``)."""
    if "-h" in argv or "--help" in argv:
        print(hydra_help(usage, description))
        return
    hydra_app(task_fn, name, argv)


def run_dir() -> str:
    """The run directory of the Hydra app that is running."""
    from hydra.core.hydra_config import HydraConfig

    return HydraConfig.get().runtime.output_dir


def choices() -> dict[str, str]:
    """The selected option of each config group (``env``, ``planner``, ``task``...) of the running Hydra app."""
    from hydra.core.hydra_config import HydraConfig

    return {k: str(v) for k, v in HydraConfig.get().runtime.choices.items() if not k.startswith("hydra/")}


def save_plugins(run_dir: str, system) -> list[dict]:
    """Write the active plugins with distributions and versions beside Hydra's saved config."""
    from hydra.core.hydra_config import HydraConfig

    from fgs_core.registry import active_plugins

    rows = active_plugins(system, choices())
    sub = HydraConfig.get().output_subdir
    target = os.path.join(run_dir, sub) if sub else run_dir
    os.makedirs(target, exist_ok=True)
    with open(os.path.join(target, "plugins.json"), "w") as f:
        json.dump(rows, f, indent=1)
    return rows


def validated(cfg: Any) -> Any:
    """Check what the schema cannot before anything heavy is built: the robot block against
    its schema, and the pipeline's counts (``num_candidates``, ``max_plan_attempts``,
    ``trials`` at least 1; ``first_seed`` and ``seed`` at least 0; an ``instruction`` given
    but empty)."""
    from omegaconf import OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    from fgs_core.config import RobotConfig

    at_least = {"num_candidates": 1, "max_plan_attempts": 1, "trials": 1, "first_seed": 0, "seed": 0}
    for key, low in at_least.items():
        v = cfg.get(key)
        if isinstance(v, int) and not isinstance(v, bool) and v < low:
            meaning = {"num_candidates": "candidates to forecast", "max_plan_attempts": "candidates to try planning for",
                       "trials": "trials", "first_seed": "the first trial index", "seed": "the trial index"}[key]
            raise FgsError(f"{key}={v}: {meaning} must be at least {low}")
    most, k = cfg.get("max_candidates"), cfg.get("num_candidates")
    if isinstance(most, int) and isinstance(k, int) and most < k:
        raise FgsError(f"max_candidates={most} is below num_candidates={k}: the candidates drawn when none is feasible go up to "
                       "max_candidates in all; raise it, or set max_candidates=null to draw num_candidates only")
    instruction = cfg.get("instruction")
    if instruction is not None and not str(instruction).strip():
        raise FgsError('instruction="" is empty: give the words ("put the apple in the bowl"), or leave instruction out '
                       "to use the task's (or the capture's) own")

    if cfg.get("robot") is not None:
        try:
            OmegaConf.merge(OmegaConf.structured(RobotConfig), cfg.robot)
        except OmegaConfBaseException as exc:
            raise FgsError(f"robot config: {exc.msg if hasattr(exc, 'msg') else exc}") from None
    return cfg
