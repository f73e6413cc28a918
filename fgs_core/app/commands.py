"""Commands that plugins add to ``fgs``, and the helpers a command uses.

A plugin adds a command by implementing ``fgs_add_commands`` (``fgs_core/hookspecs.py``) and
returning :class:`Command` objects. The helpers below give a plugin's command the conventions
of the built-in ones: ``error`` for the one-line ``fgs: error: ...`` message, and
``hydra_command`` (with ``plugin_system``, ``run_dir``, ``choices``, ``save_plugins``,
``validated``) for a command that takes Hydra overrides like ``fgs run``.

This module imports nothing heavy and no plugin.
"""

from __future__ import annotations

import os
import sys
from typing import Any, Callable, Iterable, NoReturn

from fgs_core.config import RobotConfig, check_config
from fgs_core.errors import ConfigError, FgsError
from fgs_core.hookspecs import Command
from fgs_core.interfaces import KINDS
from fgs_core.registry import active_plugins, get_plugin_system, register_configs
from fgs_core.safe_text import name_problem, printable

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
    task) call this instead, or Hydra reports the exception with a traceback. ``MSG`` is shown
    through ``fgs_core.safe_text.printable``: a control character in it is escaped."""
    print(f"fgs: error: {printable(msg)}", file=sys.stderr)  # one line: file or model text inside is escaped
    sys.exit(code)


def plugin_system():
    """The process-wide plugin system, with every component in Hydra's ConfigStore."""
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
    options, overrides = split_options(argv)
    return options + overrides


def split_options(argv: list[str]) -> tuple[list[str], list[str]]:
    """``argv``'s options (each with its value: ``--cfg job``) and its overrides, in order."""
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
    return options, overrides


def read_task_yaml(path: str) -> tuple[Any, str | None]:
    """The task file ``path`` as YAML data and None, or None and what makes it unreadable as a
    YAML mapping, in one line (the parser's problem, its line and column): Hydra would
    otherwise end in the parser's traceback."""
    import yaml

    try:
        with open(path, encoding="utf-8") as fh:
            doc = yaml.load(fh, Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))  # noqa: S506 - a safe loader
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        what = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        return None, printable(f"{path} is not valid YAML{where}: {what}; see docs/tasks.md for the format")
    except (OSError, UnicodeDecodeError, RecursionError) as exc:
        return None, printable(f"cannot read {path}: {exc}")
    if not isinstance(doc, dict):
        return None, f"{path} must hold a mapping of the task's fields (name, objects, target, ...), got {type(doc).__name__}; see docs/tasks.md"
    return doc, None


def task_yaml_error(path: str) -> str | None:
    """``read_task_yaml``'s one-line error, or None when the file reads as a mapping."""
    return read_task_yaml(path)[1]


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
            bad = task_yaml_error(path)
            if bad:
                error(f"task={v}: {bad}")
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


_OUR_SUBDIR = "hydra.output_subdir=null"
# Hydra's log file is opened at its first line, not before the job starts: a refused job makes none
_OUR_LOG = "++hydra.job_logging.handlers.file.delay=true"
_saved_subdir: "str | None" = ".hydra"  # where the running job's config files go (set by the job, in its own process)


def _take_output_subdir(argv: list[str]) -> tuple[list[str], "str | None", "str | None"]:
    """``argv`` without a ``hydra.output_subdir=`` override, the folder it names (``.hydra``
    when none; None for ``null``) and the override itself."""
    rest, subdir, given = [], ".hydra", None
    for a in argv:
        key, sep, value = a.partition("=")
        if sep and key.lstrip("+~") == "hydra.output_subdir":
            given = a
            subdir = None if value.strip() in ("null", "~", "") else value.strip()
        else:
            rest.append(a)
    return rest, subdir, given


def save_hydra_config(out_dir: str, subdir: "str | None", task_cfg: Any, given: "str | None" = None) -> None:
    """Hydra's three files (``config.yaml``, ``hydra.yaml``, ``overrides.yaml``) in
    ``out_dir/subdir``, with Hydra's content, each written whole (``fgs_core.app.atomic``). fgs
    writes them itself, once the job holds its directory's lock (Hydra would write them before
    the job starts, over the files of a run that another process is writing)."""
    if subdir is None:
        return
    from hydra.core.hydra_config import HydraConfig
    from omegaconf import OmegaConf

    from fgs_core.app.atomic import ensure_folder, write_text

    hydra_cfg = OmegaConf.create(OmegaConf.to_container(HydraConfig.instance().cfg, resolve=False, enum_to_str=True))
    hydra_cfg.hydra.output_subdir = subdir  # as Hydra would have written it
    hydra_cfg.hydra.overrides.hydra = [given if o == _OUR_SUBDIR else o for o in hydra_cfg.hydra.overrides.hydra
                                       if o != _OUR_SUBDIR or given]
    target = ensure_folder(os.path.join(out_dir, subdir), "folder of the run's config")
    write_text(os.path.join(target, "config.yaml"), OmegaConf.to_yaml(task_cfg))
    write_text(os.path.join(target, "hydra.yaml"), OmegaConf.to_yaml(hydra_cfg))
    write_text(os.path.join(target, "overrides.yaml"), OmegaConf.to_yaml(hydra_cfg.hydra.overrides.task))


def _job(task_fn: Callable[[Any], None], subdir: "str | None", given: "str | None", lock: "str | None",
         check: "Callable[[Any, str], None] | None") -> Callable[[Any], None]:
    """``task_fn`` as the Hydra job: it takes the run directory's lock (``lock`` names what the
    directory is; None: no lock, no files), runs ``check(cfg, run_dir)``, writes Hydra's files
    (``save_hydra_config``), then runs. A refused lock, a full disk or a folder that cannot be
    written is one line, and a refused job (a locked run, an option outside its domain) has
    touched none of the run's files."""
    import functools

    @functools.wraps(task_fn)
    def job(cfg: Any) -> None:
        global _saved_subdir
        import logging

        from fgs_core.app.atomic import output_error, remove_stale_temporaries

        _saved_subdir = subdir
        logging.raiseExceptions = False  # a log line that a full disk refuses is dropped, not printed as a traceback
        if lock is None:
            return task_fn(cfg)
        from fgs_core.app.runlock import locked

        out_dir = run_dir()
        try:
            validated(cfg)  # a refused option touches no file of the run directory, .hydra/ included
            with locked(out_dir, lock, shared=True) as held:
                if held.note:
                    print(f"fgs: note: {held.note}", file=sys.stderr)
                if check is not None:
                    check(cfg, out_dir)
                remove_stale_temporaries(out_dir)  # a killed run's; the lock says no writer is using them
                save_hydra_config(out_dir, subdir, cfg, given)
                return task_fn(cfg)
        except FgsError as exc:
            error(str(exc))
        except OSError as exc:  # the lock file or a file of the run that the disk or the folder refused
            error(str(output_error(exc.filename or out_dir, exc)))

    return job


def composition_error(exc: BaseException) -> str:
    """Hydra's composition error as one line: the override, what is wrong, and the option's
    place (``planner.dt=abc: Value 'abc' of type 'str' could not be converted to Float (option
    planner.dt of PlacoOmplPlannerConfig)``); a missing group option lists the options."""
    head = [ln.strip() for ln in str(exc).splitlines()]
    head = head[: head.index("Config search path:")] if "Config search path:" in head else head
    where = ""
    cause = exc.__cause__
    if cause is not None:
        lines = [ln.strip() for ln in str(cause).splitlines() if ln.strip()]
        keys = dict(ln.replace(":", "=", 1).split("=", 1) for ln in lines[1:] if ln.startswith(("full_key", "object_type", "reference_type")))
        key, owner = keys.get("full_key", "").strip(), keys.get("object_type", "").strip()
        where = f" (option {key} of {owner})" if key and owner not in ("", "list", "dict") else (f" (option {key})" if key else "")
        head = head + lines[:1]
        if head[0].startswith("Error merging override "):
            head = [head[0][len("Error merging override "):] + ":"] + head[1:]
    text, options = [], []
    for ln in head:
        if not ln:
            continue
        if ln.startswith("Available options in"):
            text.append("; available" + ln[len("Available"):])
        elif text and text[-1].startswith("; available options in") or options:
            options.append(ln)
        else:
            text.append(ln)
    line = " ".join(text).replace(" ; available", "; available") + (" " + ", ".join(options) if options else "")
    return line + where


def _compose_first(overrides: list[str], argv: list[str]) -> None:
    """Compose the config before Hydra runs the job (a multirun: each value of its sweeps once,
    ``_sweep_points``), so that a value of the wrong type, an unknown option or a missing group
    option is the CLI's one line (``composition_error``), not Hydra's block of lines; a config
    that composes is left to Hydra (about 0.15 s a composition)."""
    from hydra import compose, initialize_config_module
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    try:
        with initialize_config_module(config_module="fgs_conf", version_base="1.3"):
            for each in _sweep_points(overrides):
                compose("config", overrides=each)
    except (HydraException, OmegaConfBaseException) as exc:
        extra = missing_launcher(argv)  # a launcher whose extra is not installed: say which
        if extra:
            print(f"fgs: error: {printable(composition_error(exc))}", file=sys.stderr)
            print(f"fgs: {extra}", file=sys.stderr)
            sys.exit(2)
        error(composition_error(exc))


def _sweep_points(overrides: list[str]) -> list[list[str]]:
    """The override lists that put every value of a multirun's sweeps in at least once (each
    sweep's first value, then each other value alone): as many compositions as values, not the
    grid. Sweeps Hydra's parser cannot list here (a glob) are left to Hydra."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    try:
        parsed = OverridesParser.create().parse_overrides(overrides)
        sweeps = [(i, [f"{o.get_key_element()}={v}" for v in o.sweep_string_iterator()]) for i, o in enumerate(parsed) if o.is_sweep_override()]
    except Exception:  # Hydra's own parse reports what is wrong
        return [overrides]
    base = list(overrides)
    for i, values in sweeps:
        base[i] = values[0] if values else base[i]
    points = [base]
    for i, values in sweeps:
        points += [base[:i] + [v] + base[i + 1:] for v in values[1:]]
    return points


def hydra_app(task_fn: Callable[[Any], None], job_name: str, argv: list[str], lock: "str | None" = None,
              check: "Callable[[Any, str], None] | None" = None) -> None:
    """Run ``task_fn(cfg)`` as a Hydra app over ``conf/config.yaml`` with ``argv`` (overrides, -m, --cfg...).

    ``lock``: what the run directory is called in messages ("run directory"); the job then
    holds the directory's lock (``fgs_core.app.runlock``) before anything is written into it, and
    writes Hydra's own files itself (``save_hydra_config``), after ``check(cfg, run_dir)``,
    which may refuse the directory (raise an ``FgsError``). None: no lock, Hydra's usual files."""
    import hydra

    plugin_system()
    register_ray_launcher()
    _check_output_dirs(argv)
    argv = task_file_overrides(argv)
    subdir, given = None, None
    if lock is not None:
        argv, subdir, given = _take_output_subdir(argv)
        argv = argv + [_OUR_SUBDIR] + ([] if any(a.lstrip("+~").startswith("hydra/job_logging") for a in argv) else [_OUR_LOG])
    ours = [] if any(a.startswith("hydra.job.name=") for a in argv) else [f"hydra.job.name={job_name}"]
    sys.argv = [f"fgs-{job_name}"] + options_then_overrides(argv + ours)
    _compose_first(split_options(argv + ours)[1], argv)
    job = _job(task_fn, subdir, given, lock, check)
    app = hydra.main(version_base="1.3", config_path="pkg://fgs_conf", config_name="config")(job)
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


def hydra_command(task_fn: Callable[[Any], None], name: str, argv: list[str], usage: str, description: str,
                  lock: "str | None" = "run directory", check: "Callable[[Any, str], None] | None" = None) -> None:
    """A command over Hydra overrides, as ``fgs run``: ``-h``/``--help`` prints ``hydra_help``,
    otherwise ``task_fn(cfg)`` runs on the composed config in its run directory (``run_dir()``),
    holding the directory's lock (``lock``, see ``hydra_app``; None for a command that writes no files)."""
    if "-h" in argv or "--help" in argv:
        print(hydra_help(usage, description))
        return
    hydra_app(task_fn, name, argv, lock=lock, check=check)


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

    from fgs_core.app.atomic import ensure_folder, write_json

    rows = active_plugins(system, choices())
    sub = _saved_subdir if HydraConfig.get().output_subdir is None else HydraConfig.get().output_subdir
    target = ensure_folder(os.path.join(run_dir, sub), "folder of the run's config") if sub else run_dir
    write_json(os.path.join(target, "plugins.json"), rows, indent=1)
    return rows


def validated(cfg: Any) -> Any:
    """Check what the schema cannot before anything heavy is built: the robot block against
    its schema, every numeric option against the domain it declares (``num_candidates`` at
    least 1, ``planner.collision_margin`` at least 0, ...: ``fgs_core.config.check_config``),
    ``max_candidates`` against ``num_candidates``, the ``variant`` and task names (folder names:
    ``fgs_core.safe_text.name_problem``) and an ``instruction`` given but empty."""
    from omegaconf import OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    if cfg.get("robot") is not None:
        try:
            OmegaConf.merge(OmegaConf.structured(RobotConfig), cfg.robot)
        except OmegaConfBaseException as exc:
            raise FgsError(f"robot config: {exc.msg if hasattr(exc, 'msg') else exc}") from None
    check_config(cfg)  # every numeric option within the domain it declares (fgs_core.options)
    most, k = cfg.get("max_candidates"), cfg.get("num_candidates")
    if isinstance(most, int) and isinstance(k, int) and most < k:
        raise FgsError(f"max_candidates={most} is below num_candidates={k}: the candidates drawn when none is feasible go up to "
                       "max_candidates in all; raise it, or set max_candidates=null to draw num_candidates only")
    task = cfg.get("task")
    for key, value in (("variant", cfg.get("variant")), ("task.name", task.get("name") if hasattr(task, "get") else None)):
        problem = None if value is None else name_problem(value)
        if problem is not None:  # it names summaries and the folders fgs merge makes
            raise FgsError(f"{key}: {problem}; choose a name such as {'my_variant' if key == 'variant' else 'my_task'}")
    instruction = cfg.get("instruction")
    if isinstance(instruction, str):
        from fgs_core.safe_text import clean_text

        clean_text(instruction, "instruction", FgsError)  # control characters refused before anything is built
    if instruction is not None and not str(instruction).strip():
        raise FgsError('instruction="" is empty: give the words ("put the apple in the bowl"), or leave instruction out '
                       "to use the task's (or the capture's) own")
    return cfg
