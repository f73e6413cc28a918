"""The ``fgs`` command.

``fgs run``, ``fgs bench`` and ``fgs ground`` are Hydra apps over ``conf/config.yaml``: they take
overrides (``planner=placo seed=3``) and ``-m`` for multiruns. ``fgs report``, ``fgs merge``
and ``fgs plugins`` read files and the registry, so they take plain options.
Plugins add the other commands (``fgs capture``, ``fgs view``, ``fgs calibrate``, ``fgs export``...) through the
``fgs_add_commands`` hook; this module imports no plugin.
"""

from __future__ import annotations

import json
import os
import sys
from typing import Any

# numpy's threaded BLAS makes the many small (N,3)@(3,3) products of the pipeline slower, not
# faster, on a few cores (measured: 50x on a loaded 2-core machine). Set before numpy loads;
# export OPENBLAS_NUM_THREADS yourself to choose otherwise.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from fgs_core.app.commands import (  # noqa: E402
    collect_commands,
    hydra_help,
)
from fgs_core.app.commands import (
    error as _err,
)
from fgs_core.app.commands import (
    hydra_app as _hydra_app,
)
from fgs_core.app.commands import (
    options_then_overrides as _options_then_overrides,  # noqa: F401 - tests import it from here
)
from fgs_core.app.commands import (
    plugin_system as _system,
)
from fgs_core.app.commands import (
    run_dir as _run_dir,
)
from fgs_core.app.commands import (
    save_plugins as _save_plugins,
)
from fgs_core.app.commands import (
    validated as _validated,
)
from fgs_core.errors import FgsError  # noqa: E402
from fgs_core.hookspecs import Command  # noqa: E402
from fgs_core.interfaces import KINDS  # noqa: E402
from fgs_core.safe_text import printable  # noqa: E402

COMMANDS = {
    "run": "Run one episode (observe, forecast, select, plan, execute) and write episode.json, forecast.png, scene.ply.",
    "bench": "Run N seeded trials of a task; append results.jsonl, write summary.json and table.md; resumes.",
    "merge": "Pool benchmark runs split by seed (shards, or an extension run later) into one bench directory per task and variant.",
    "report": "Gather the summary.json files of benchmark runs into the paper's Table I layout (markdown, CSV, plot).",
    "ground": "Ground an instruction in the scene of a task and print the TaskSpec as JSON.",
    "plugins": "List every registered component by kind and every relation kind, with its plugin and distribution.",
}

# The commands of first-party plugins, named here (never imported) so that `fgs --help` lists them
# in this order and, where the plugin is not loaded, `fgs NAME` says what to install.
_PLUGIN_COMMANDS = {
    "capture": ("fgs_recorded", "pip install forecast-gs"),
    "view": ("fgs_viewer", "pip install 'forecast-gs[viewer]'"),
    "calibrate": ("fgs_calibrate", "pip install 'forecast-gs[calibrate]'"),
    "export": ("fgs_lerobot", "pip install forecast-gs"),
}

_ground_instruction: str | None = None


def _print_help(cmd: str) -> None:
    usage = {
        "run": "fgs run [OVERRIDES...]",
        "bench": "fgs bench [-m] [OVERRIDES...]   (trials=25 first_seed=0 task=... variant=...)",
        "ground": 'fgs ground "INSTRUCTION" [OVERRIDES...]',
    }[cmd]
    print(hydra_help(usage, COMMANDS[cmd]))


def _is_multirun() -> bool:
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    return HydraConfig.get().mode == RunMode.MULTIRUN


def episode_summary(result: Any) -> str:
    """One line on what an episode did: success or the failure's reason, or, where nothing
    could be measured (a recorded capture, a real arm), the plan and whether it ran."""
    out = result.outcome
    unmeasured = out is not None and out.details.get("measured") is False and result.failure_reason is None
    if result.success:
        status = "success"
    elif unmeasured:
        plan = result.plan.status if result.plan is not None else "not planned"
        ran = "executed, not measured (judge it by eye)" if out.details.get("executed", True) else "not executed (nothing to execute it on)"
        status = f"plan {plan}; {ran}"
    else:
        status = f"failure ({result.failure_reason})"
    fe = out.forecast_error_cm if out is not None else None
    where = "" if fe is None and unmeasured else f"; forecast error {fe if fe is None else round(fe, 2)} cm"
    return (f"{result.task} seed {result.seed}: {status}; instruction {result.instruction!r}{where}; "
            f"{result.timings_s.get('total', 0.0):.1f} s")


def _task_run(cfg: Any) -> None:
    from fgs_core.app.pipeline import build_components, run_episode
    from fgs_core.app.runlock import holding

    system = _system()
    run_dir = _run_dir()
    from fgs_core.app import progress

    if progress.enabled() and not _is_multirun() and system.pm.get_plugin("fgs_core.app.progress") is None:
        system.pm.register(progress.StageReporter(), name="fgs_core.app.progress")
    try:
        with holding(run_dir) as lock:  # a second fgs run into this directory is refused
            if lock.note:
                print(f"fgs: note: {printable(lock.note)}", file=sys.stderr)
            plugins = _save_plugins(run_dir, system)
            components = build_components(_validated(cfg))
            try:
                result = run_episode(cfg, components, int(cfg.seed), run_dir, system=system, plugins=plugins)
            finally:
                components.close()
    except FgsError as exc:
        _err(str(exc))
    print(f"{episode_summary(result)}; wrote {os.path.join(run_dir, 'episode.json')}")
    if result.failure_reason in ("detection", "grounding", "error") and not _is_multirun():
        if result.failure_reason == "error":  # a user's error is its own message; a bug points at its traceback
            _err(str(result.error) + (" (traceback in episode.json)" if result.traceback else ""))
        _err(f"{result.failure_reason}: {result.error}")


def _task_bench(cfg: Any) -> None:
    from fgs_core.app.bench import run_bench
    from fgs_core.app.progress import enabled

    system = _system()
    run_dir = _run_dir()
    plugins = _save_plugins(run_dir, system)
    try:  # the trials' bar on a terminal only (a multirun's jobs write to logs and pipes)
        summary = run_bench(_validated(cfg), run_dir, system, plugins, progress=enabled())
    except FgsError as exc:
        _err(str(exc))
    print(
        f"{summary['task']}/{summary['variant']}: {summary['successes']}/{summary['trials']} successes, "
        f"max consecutive {summary['max_consecutive']}, mean consecutive {summary['mean_consecutive']:.1f}; "
        f"wrote {os.path.join(run_dir, 'summary.json')}"
    )


def _task_ground(cfg: Any) -> None:
    """The episode's stages up to grounding (``Episode.run(until="grounding")``: detection on
    frames without masks, camera levelling and refinement when enabled, as ``fgs run``), then the
    TaskSpec as JSON. Writes no files."""
    from fgs_core.app.pipeline import Episode

    episode = Episode(_validated(cfg), instruction=_ground_instruction or "")
    try:
        result = episode.run(until="grounding")
    except FgsError as exc:
        _err(str(exc))
    if result.failure_reason == "grounding":
        exc = episode.grounding_error
        extra = f"; candidates: {', '.join(exc.candidates)}" if exc is not None and exc.candidates else ""
        _err(f"grounding failed: {result.error}{extra}")
    if result.failure_reason is not None:
        if result.traceback:
            print(result.traceback, file=sys.stderr, end="")
        _err(f"{result.failure_reason}: {result.error}")
    out = episode.task.to_json()
    out["scene_objects"] = [{"id": o.id, "label": o.label, "centroid": [round(float(x), 4) for x in o.centroid]} for o in episode.scene.objects]
    print(json.dumps(out, indent=2))


def _cmd_plugins(argv: list[str]) -> None:
    import argparse

    ap = argparse.ArgumentParser(prog="fgs plugins", description=COMMANDS["plugins"])
    ap.add_argument("--json", action="store_true", help="print JSON instead of a table")
    args = ap.parse_args(argv)
    from fgs_core.registry import get_plugin_system
    from fgs_core.relations import relation_kinds, relation_plugins

    system = get_plugin_system()
    comps = [c.to_json() for c in system.registry.all()]
    by_module = {p["module"]: p for p in system.plugins}
    relations = [
        {
            "kind": k,
            "summary": v.summary,
            "reference": v.needs_reference,
            "support": v.support,
            "direction": v.direction,
            "judged": v.holds is not None,
            "params": {n: {"default": p.default, "unit": p.unit} for n, p in v.params.items()},
            "plugin": relation_plugins(system)[k],
            "distribution": by_module.get(relation_plugins(system)[k], {}).get("distribution", "<unknown>"),
        }
        for k, v in relation_kinds(system).items()
    ]
    if args.json:
        print(json.dumps({"plugins": system.plugins, "components": comps, "relations": relations}, indent=1, default=str))
        return
    for kind in KINDS:
        rows = [c for c in comps if c["kind"] == kind]
        print(f"{kind}:")
        if not rows:
            print("  (none)")
        for c in rows:
            print(f"  {c['name']:<16} {c['target']:<52} {c['distribution']} {c['version']}")
    print("relation kinds (judged: a task may name it as its goal):")
    for r in relations:
        print(f"  {r['kind']:<16} {r['plugin']:<32} {r['distribution']}{'  judged' if r['judged'] else ''}")
    for b in system.broken:
        print(f"broken plugin {b['name']} ({b['module']}, {b['distribution']}): {b['error']}")


def _cmd_report(argv: list[str]) -> None:
    import argparse

    from fgs_core.app.report import write_report

    ap = argparse.ArgumentParser(prog="fgs report", description=COMMANDS["report"])
    ap.add_argument("dirs", nargs="+", metavar="DIR", help="bench or multirun directories (searched for summary.json)")
    ap.add_argument("--out", default=None, help="output directory (default: the first DIR)")
    ap.add_argument("--no-paper", action="store_true", help="leave out the paper's numbers")
    ap.add_argument("--paper", default=None, metavar="FILE",
                    help="another paper's table (YAML in the layout of fgs_core/app/data/paper_table1.yaml, the default)")
    ap.add_argument("--against", default=None, metavar="COLUMN",
                    help="also compare every column's successes with this column's (e.g. rekep): difference and Fisher's exact p, per task and pooled")
    args = ap.parse_args(argv)
    try:
        paths = write_report(args.dirs, args.out or args.dirs[0], with_paper=not args.no_paper, against=args.against,
                             paper_table=args.paper)
    except (FileNotFoundError, KeyError, ValueError) as exc:
        _err(str(exc))
    with open(paths["markdown"]) as f:
        print(f.read())
    print("wrote " + ", ".join(paths.values()))


def _cmd_merge(argv: list[str]) -> None:
    import argparse

    from fgs_core.app.merge import merge_runs

    ap = argparse.ArgumentParser(
        prog="fgs merge",
        description=COMMANDS["merge"],
        epilog="Only trials of the same configuration (config digest) are pooled; a seed in two shards is an error. "
        "Then `fgs report OUT` reads the pooled summaries.",
    )
    ap.add_argument("dirs", nargs="+", metavar="DIR", help="bench or multirun directories (searched for results.jsonl)")
    ap.add_argument("--out", required=True, help="output directory: one <task>_<variant>/ per configuration")
    args = ap.parse_args(argv)
    try:
        summaries = merge_runs(args.dirs, args.out)
    except (FileNotFoundError, ValueError) as exc:
        _err(str(exc))
    for s in summaries:
        seeds = s["seeds"]
        print(f"{s['dir']}: {s['task']}/{s['variant']} {s['successes']}/{s['trials']} (seeds {seeds[0]}..{seeds[-1]}, from {len(s['merged_from'])} run(s))")
        for note in s.get("notes", []):
            print(f"  note: {printable(note)}")


def _plugin_commands() -> dict[str, Command]:
    """The commands the loaded plugins add: first-party ones in the order of ``_PLUGIN_COMMANDS``,
    then the others in the order their plugins were loaded."""
    from fgs_core.registry import get_plugin_system

    found = collect_commands(get_plugin_system(), COMMANDS)
    order = list(_PLUGIN_COMMANDS)
    names = sorted(found, key=lambda n: order.index(n) if n in order else len(order))
    return {n: found[n][0] for n in names}


def _not_loaded(cmd: str) -> str:
    """The error for a first-party plugin's command whose plugin is not loaded: what to install."""
    from fgs_core.registry import ENV_DISABLE_AUTOLOAD, ENV_PLUGINS, get_plugin_system

    package, install = _PLUGIN_COMMANDS[cmd]
    module = f"{package}.plugin"
    broken = [b for b in get_plugin_system().broken if b["module"] == module]
    if broken:
        why = f"its module {module} failed to import: {broken[0]['error']}"
    else:
        why = f"{module} is not loaded; with {ENV_DISABLE_AUTOLOAD}=1 name it in {ENV_PLUGINS}"
    return f"fgs {cmd} needs the {package} plugin of forecast-gs: {install} ({why})"


def version() -> str:
    """The installed forecast-gs version (the distribution's metadata)."""
    from importlib.metadata import PackageNotFoundError
    from importlib.metadata import version as dist_version

    try:
        return dist_version("forecast-gs")
    except PackageNotFoundError:  # pragma: no cover - run from a source tree without installing
        return "unknown (not installed)"


def main(argv: list[str] | None = None) -> None:
    """``fgs COMMAND ...``; output cut short by its reader (``fgs plugins | head``) ends quietly."""
    try:
        _main(argv)
    except BrokenPipeError:
        import os

        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())  # Python's own flush at exit would raise again
        sys.exit(1)


def _main(argv: list[str] | None = None) -> None:
    global _ground_instruction
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] in (["--version"], ["-V"]):
        print(f"forecast-gs {version()}")
        return
    try:
        plugin_commands = _plugin_commands()
    except FgsError as exc:  # a command name taken twice
        _err(str(exc))
    listing = {**COMMANDS, **{name: command.help for name, command in plugin_commands.items()}}
    if not argv or argv[0] in ("-h", "--help", "help"):
        print("usage: fgs COMMAND [ARGS...]\n\nforecast-gs: forecast the task-completed scene, then act.\n\ncommands:")
        for name, text in listing.items():
            print(f"  {name:<8} {text}")
        print("\n`fgs COMMAND --help` says more; `fgs --version` prints the version.")
        return
    cmd, rest = argv[0], argv[1:]
    if cmd not in listing:
        if cmd in _PLUGIN_COMMANDS:
            _err(_not_loaded(cmd))
        _err(f"unknown command {cmd!r}; commands: {', '.join(listing)}")
    try:
        if cmd in plugin_commands:
            code = plugin_commands[cmd](rest)
            if code:
                sys.exit(code)
            return
        if cmd == "plugins":
            return _cmd_plugins(rest)
        if cmd == "report":
            return _cmd_report(rest)
        if cmd == "merge":
            return _cmd_merge(rest)
        if "-h" in rest or "--help" in rest:
            return _print_help(cmd)
        if cmd == "ground":
            positional = [a for a in rest if "=" not in a and not a.startswith("-")]
            if not positional:
                _err('fgs ground needs an instruction: fgs ground "put the apple in the bowl" task=apple_to_bowl')
            _ground_instruction = positional[0]
            rest = [a for a in rest if a != positional[0]]
            rest += ["hydra.output_subdir=null", "hydra/job_logging=disabled", "hydra/hydra_logging=disabled", "hydra.run.dir=."]
            return _hydra_app(_task_ground, "ground", rest)
        if cmd == "run":
            return _hydra_app(_task_run, cmd, rest, lock="run directory")
        return _hydra_app(_task_bench, cmd, rest, lock="bench directory")
    except FgsError as exc:
        _err(str(exc))
    except OSError as exc:  # a file or folder the system refused (its name and the system's words), never a traceback
        if isinstance(exc, BrokenPipeError):
            raise
        _err(f"{exc.filename or cmd}: {exc.strerror or exc}")


if __name__ == "__main__":  # pragma: no cover
    main()
