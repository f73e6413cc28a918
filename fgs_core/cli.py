"""The ``fgs`` command.

``fgs run``, ``fgs bench`` and ``fgs ground`` are Hydra apps over ``conf/config.yaml``: they take
overrides (``planner=placo seed=3``) and ``-m`` for multiruns. ``fgs report`` and ``fgs plugins``
read files and the registry, so they take plain options.
"""

from __future__ import annotations

import json
import os
import sys
from typing import Any, Callable

# numpy's threaded BLAS makes the many small (N,3)@(3,3) products of the pipeline slower, not
# faster, on a few cores (measured: 50x on a loaded 2-core machine). Set before numpy loads;
# export OPENBLAS_NUM_THREADS yourself to choose otherwise.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from fgs_core.interfaces import KINDS, FgsError  # noqa: E402

COMMANDS = {
    "run": "Run one episode (observe, forecast, select, plan, execute) and write episode.json, forecast.png, scene.ply.",
    "bench": "Run N seeded trials of a task; append results.jsonl, write summary.json and table.md; resumes.",
    "merge": "Pool benchmark runs split by seed (shards, or an extension run later) into one bench directory per task and variant.",
    "report": "Gather the summary.json files of benchmark runs into the paper's Table I layout (markdown, CSV, plot).",
    "ground": "Ground an instruction in the scene of a task and print the TaskSpec as JSON.",
    "plugins": "List every registered component by kind, with its plugin and distribution.",
    "capture": "Write an env's observation (env=sim reset(seed)) as a capture folder that env=recorded reads back.",
    "view": "Serve a run directory in a browser 3D viewer: scene, candidates, scores, grasp, planned motion.",
    "calibrate": "Camera extrinsics (T_world_cam) of a capture from a ChArUco board (at a known pose, or held by the arm) or the table plane; writes capture.json.",
}

_HYDRA_HELP = """Overrides (Hydra):
  KEY=VALUE              set a value, e.g. seed=3 num_candidates=128
  GROUP=OPTION           pick a component, e.g. planner=placo sampler=sobol
  -m / --multirun        sweep: sampler=uniform,grid seed=0,1 (add hydra/launcher=joblib for parallel jobs)
  --cfg job              print the composed config and exit
  hydra.run.dir=DIR      where the run writes its files
"""

_ground_instruction: str | None = None


def _err(msg: str, code: int = 2) -> None:
    print(f"fgs: error: {msg}", file=sys.stderr)
    sys.exit(code)


def _system():
    from fgs_core.registry import get_plugin_system, register_configs

    system = get_plugin_system()
    register_configs(system)
    return system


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


def _print_help(cmd: str) -> None:
    usage = {
        "run": "fgs run [OVERRIDES...]",
        "bench": "fgs bench [-m] [OVERRIDES...]   (trials=25 first_seed=0 task=... variant=...)",
        "ground": 'fgs ground "INSTRUCTION" [OVERRIDES...]',
        "capture": "fgs capture [OVERRIDES...]   (task=... seed=... hydra.run.dir=OUT; +depth_scale=0.0001 metres per unit of the 16-bit depth PNGs, the default; +depth_format=npy for lossless float32 depth)",
    }[cmd]
    print(f"usage: {usage}\n\n{COMMANDS[cmd]}\n\n{_HYDRA_HELP}\n{_groups_help()}")


def _run_dir() -> str:
    from hydra.core.hydra_config import HydraConfig

    return HydraConfig.get().runtime.output_dir


def _choices() -> dict[str, str]:
    from hydra.core.hydra_config import HydraConfig

    return {k: str(v) for k, v in HydraConfig.get().runtime.choices.items() if not k.startswith("hydra/")}


def _is_multirun() -> bool:
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    return HydraConfig.get().mode == RunMode.MULTIRUN


def _save_plugins(run_dir: str, system) -> list[dict]:
    """Write the active plugins with distributions and versions beside Hydra's saved config."""
    from fgs_core.registry import active_plugins

    rows = active_plugins(system, _choices())
    from hydra.core.hydra_config import HydraConfig

    sub = HydraConfig.get().output_subdir
    target = os.path.join(run_dir, sub) if sub else run_dir
    os.makedirs(target, exist_ok=True)
    with open(os.path.join(target, "plugins.json"), "w") as f:
        json.dump(rows, f, indent=1)
    return rows


def _validated(cfg: Any) -> Any:
    """Check the robot block against its schema before anything heavy is built."""
    from omegaconf import OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    from fgs_core.config import RobotConfig

    if cfg.get("robot") is not None:
        try:
            OmegaConf.merge(OmegaConf.structured(RobotConfig), cfg.robot)
        except OmegaConfBaseException as exc:
            raise FgsError(f"robot config: {exc.msg if hasattr(exc, 'msg') else exc}") from None
    return cfg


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
    from fgs_core.pipeline import build_components, run_episode

    system = _system()
    run_dir = _run_dir()
    plugins = _save_plugins(run_dir, system)
    try:
        components = build_components(_validated(cfg))
    except FgsError as exc:
        _err(str(exc))
    try:
        result = run_episode(cfg, components, int(cfg.seed), run_dir, system=system, plugins=plugins)
    finally:
        components.close()
    print(f"{episode_summary(result)}; wrote {os.path.join(run_dir, 'episode.json')}")
    if result.failure_reason in ("detection", "grounding", "error") and not _is_multirun():
        _err(f"{result.failure_reason}: {result.error}" + ("" if result.failure_reason != "error" else " (traceback in episode.json)"))


def _task_bench(cfg: Any) -> None:
    from fgs_core.bench import run_bench

    system = _system()
    run_dir = _run_dir()
    plugins = _save_plugins(run_dir, system)
    try:
        summary = run_bench(_validated(cfg), run_dir, system, plugins, progress=True)
    except FgsError as exc:
        _err(str(exc))
    print(
        f"{summary['task']}/{summary['variant']}: {summary['successes']}/{summary['trials']} successes, "
        f"max consecutive {summary['max_consecutive']}, mean consecutive {summary['mean_consecutive']:.1f}; "
        f"wrote {os.path.join(run_dir, 'summary.json')}"
    )


def _task_ground(cfg: Any) -> None:
    from fgs_core.interfaces import GroundingError
    from fgs_core.pipeline import instantiate_component

    cfg = _validated(cfg)
    task = cfg.get("task")
    from omegaconf import OmegaConf

    try:
        env = instantiate_component(cfg, "env", task=OmegaConf.to_container(task, resolve=True), robot=OmegaConf.to_container(cfg.robot, resolve=True))
        features = instantiate_component(cfg, "features")
        representation = instantiate_component(cfg, "representation")
        grounder = instantiate_component(cfg, "grounder")
    except FgsError as exc:
        _err(str(exc))
    try:
        obs = env.reset(int(cfg.seed))
        feats = [features.extract(f) for f in obs.frames] if features is not None else None
        scene = representation.build(obs, feats)
        spec = grounder.ground(_ground_instruction or "", scene)
    except GroundingError as exc:
        extra = f"; candidates: {', '.join(exc.candidates)}" if exc.candidates else ""
        _err(f"grounding failed: {exc}{extra}")
    finally:
        getattr(env, "close", lambda: None)()
    out = spec.to_json()
    out["scene_objects"] = [{"id": o.id, "label": o.label, "centroid": [round(float(x), 4) for x in o.centroid]} for o in scene.objects]
    print(json.dumps(out, indent=2))


def _task_capture(cfg: Any) -> None:
    """Reset the env for ``seed`` and write what it sees into the run directory as a capture
    folder (``capture.json``, rgb/, depth/, masks/), with the robot state and the instruction."""
    from omegaconf import OmegaConf

    from fgs_core.pipeline import instantiate_component

    try:
        from fgs_recorded.capture import write_capture
    except ImportError as exc:
        _err(f"fgs capture needs the fgs_recorded plugin of forecast-gs ({exc})")
    system = _system()
    run_dir = _run_dir()
    _save_plugins(run_dir, system)
    cfg = _validated(cfg)
    task = OmegaConf.to_container(cfg.task, resolve=True) if cfg.get("task") is not None else None
    robot = OmegaConf.to_container(cfg.robot, resolve=True) if cfg.get("robot") is not None else None
    try:
        env = instantiate_component(cfg, "env", task=task, robot=robot)
    except FgsError as exc:
        _err(str(exc))
    try:
        seed = int(cfg.seed)
        obs = env.reset(seed)
        instruction = cfg.get("instruction") or env.instruction(seed)
        scale = float(cfg.get("depth_scale", 1e-4) or 1e-4)  # 0.1 mm steps, up to 6.5 m
        depth_format = str(cfg.get("depth_format", "png"))  # png (16-bit) or npy (float32, lossless)
        if depth_format not in ("png", "npy"):
            _err(f"depth_format={depth_format!r}: valid are png (16-bit PNG, scaled) and npy (float32 metres, lossless)")
        path = write_capture(
            obs,
            run_dir,
            instruction=str(instruction),
            task=(task or {}).get("name"),
            seed=seed,
            depth_scale=scale,
            depth_format=depth_format,
            extra={"source": f"fgs capture env={_choices().get('env', '?')}"},
        )
    finally:
        getattr(env, "close", lambda: None)()
    print(f"wrote {path}: {len(obs.frames)} cameras, depth_scale {scale} m; instruction {instruction!r}")


def _cmd_view(argv: list[str]) -> None:
    import argparse

    ap = argparse.ArgumentParser(prog="fgs view", description=COMMANDS["view"])
    ap.add_argument("run_dir", metavar="RUN_DIR", help="a run directory of `fgs run` (episode.json, scene.ply)")
    ap.add_argument("--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1: this machine only)")
    ap.add_argument("--port", type=int, default=8080, help="port to listen on (default 8080)")
    ap.add_argument("--once", action="store_true", help="load, report and exit without serving (a check)")
    ap.add_argument("--name", action="store_true",
                    help="name the run's unnamed objects (object_<k>) in the browser; writes RUN_DIR/names.json and "
                         "prints the `fgs run ... detection.names=...` command that reruns with them")
    ap.add_argument("--all", action="store_true", help="with --name: offer every object, named or not")
    ap.add_argument("--timeout", type=float, default=0.0, metavar="S", help="with --name: stop waiting after S seconds (0: no limit)")
    args = ap.parse_args(argv)
    if (args.all or args.timeout) and not args.name:
        _err("--all and --timeout go with --name")
    if args.timeout < 0:
        _err(f"--timeout must be >= 0 seconds (0: no limit), got {args.timeout:g}")
    try:
        from fgs_viewer.app import name_run_dir, serve_run_dir
    except ImportError as exc:
        _err(str(exc))
    if args.name:
        from fgs_viewer.select import close_live_viewers

        try:
            name_run_dir(args.run_dir, host=args.host, port=args.port, timeout_s=args.timeout, all_objects=args.all)
        finally:
            close_live_viewers()
        return
    serve_run_dir(args.run_dir, host=args.host, port=args.port, block=not args.once)


_CALIBRATE_EPILOG = """modes (one of):
  --board-pose X,Y,Z,YAW_DEG   the board lies face up at this pose in the robot base frame: its origin (the
                               top-left corner of its image) at X,Y,Z metres, its x edge at YAW_DEG from +x
  --hand-eye DIR [DIR ...]     capture folders of the board fixed to the gripper at several arm poses, each
                               with metadata.T_world_gripper (4x4) or metadata.tcp_pose (UR: x,y,z,rx,ry,rz)
  --table-fallback             one camera, no board: height and tilt from the table plane in its depth,
                               x, y and yaw from --base-xy and --heading-deg (only as good as those numbers)

examples:
  fgs calibrate CAPTURE --board 11,8,0.05,0.035,DICT_4X4_50 --board-pose 0.165,-0.053,0.001,45
  fgs calibrate CAPTURE --board 7,5,0.05,0.035,DICT_4X4_50 --hand-eye poses/*
  fgs calibrate CAPTURE --table-fallback --camera cam0 --base-xy 1.35,0 --heading-deg 180

A camera that does not find the board, finds too few corners or fits them worse than --max-error-px is
named, and then nothing is written. Needs OpenCV for the board modes: pip install 'forecast-gs[calibrate]'.
See docs/real-robot.md, "Calibrating the cameras"."""


def _cmd_calibrate(argv: list[str]) -> None:
    import argparse
    import re

    from fgs_core.interfaces import ObservationError

    ap = argparse.ArgumentParser(prog="fgs calibrate", description=COMMANDS["calibrate"], epilog=_CALIBRATE_EPILOG,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("capture", metavar="CAPTURE", help="the capture folder (its capture.json gets each camera's T_world_cam)")
    ap.add_argument("--board", metavar="SX,SY,SQUARE_M,MARKER_M[,DICT]",
                    help="the ChArUco board: squares along x and y, square and marker lengths (metres, as printed), "
                         "ArUco dictionary (default DICT_4X4_50)")
    mode = ap.add_mutually_exclusive_group(required=True)
    mode.add_argument("--board-pose", metavar="X,Y,Z,YAW_DEG", help="mode A: where the board lies (see below)")
    mode.add_argument("--hand-eye", nargs="+", metavar="DIR", help="mode B: hand-eye capture folders (see below)")
    mode.add_argument("--table-fallback", action="store_true", help="one camera without a board (see below)")
    ap.add_argument("--base-xy", metavar="X,Y", help="--table-fallback: the camera's optical centre in the base frame, metres")
    ap.add_argument("--heading-deg", type=float, metavar="DEG",
                    help="--table-fallback: the optical axis' direction seen from above, degrees from +x counter-clockwise")
    ap.add_argument("--camera", action="append", default=[], metavar="NAME", help="calibrate only this camera (repeatable; default all)")
    ap.add_argument("--max-error-px", type=float, default=1.0, metavar="PX", help="refuse a camera whose RMS reprojection error is above this (default 1.0)")
    ap.add_argument("--min-corners", type=int, default=8, metavar="N", help="refuse a view with fewer board corners (default 8)")
    ap.add_argument("--min-poses", type=int, default=5, metavar="N", help="--hand-eye: refuse a camera that sees the board in fewer captures (default 5)")
    ap.add_argument("--plane-inlier-mm", type=float, default=5.0, metavar="MM", help="--table-fallback: RANSAC inlier distance (default 5)")
    ap.add_argument("--dry-run", action="store_true", help="print the extrinsics, write nothing")
    # an option value that starts with a minus ("--base-xy -0.3,0.5") is a value, not an option
    joined, i = [], 0
    while i < len(argv):
        a = argv[i]
        if a in ("--board-pose", "--base-xy", "--heading-deg") and i + 1 < len(argv) and re.match(r"-[0-9.]", argv[i + 1]):
            joined.append(f"{a}={argv[i + 1]}")
            i += 2
            continue
        joined.append(a)
        i += 1
    args = ap.parse_args(joined)
    if args.table_fallback and args.board:
        _err("--board is not used by --table-fallback (it needs no board)")
    if not args.table_fallback and (args.base_xy is not None or args.heading_deg is not None):
        _err("--base-xy and --heading-deg go with --table-fallback")
    try:
        from fgs_calibrate.calibrate import CalibrationError, calibrate
        from fgs_calibrate.config import BoardSpec, CalibrateRequest, parse_numbers
    except ImportError as exc:
        _err(f"fgs calibrate needs the fgs_calibrate plugin of forecast-gs: pip install 'forecast-gs[calibrate]' ({exc})")

    def load(path: str):
        from fgs_core.registry import get_plugin_system

        p = os.path.expanduser(path)
        if not os.path.exists(p):
            raise ObservationError(f"{path!r} does not exist; give a capture folder (with capture.json)")
        obs = get_plugin_system().hook.fgs_load_observation(path=p, config={"check_depth": False})
        if obs is None:
            raise ObservationError(f"no observation loader recognises {path!r}; give a capture folder with capture.json "
                                   "(read by the fgs_recorded plugin of forecast-gs)")
        return obs

    if args.table_fallback:
        mode_name = "table_plane"
    else:
        mode_name = "board_pose" if args.board_pose is not None else "hand_eye"
    request = CalibrateRequest(
        capture=args.capture,
        mode=mode_name,
        board=BoardSpec.parse(args.board) if args.board else None,
        board_pose=tuple(parse_numbers(args.board_pose, 4, "--board-pose X,Y,Z,YAW_DEG")) if args.board_pose else None,
        hand_eye=tuple(args.hand_eye or ()),
        base_xy=tuple(parse_numbers(args.base_xy, 2, "--base-xy X,Y")) if args.base_xy else None,
        heading_deg=args.heading_deg,
        cameras=tuple(args.camera),
        max_error_px=args.max_error_px,
        min_corners=args.min_corners,
        min_poses=args.min_poses,
        plane_inlier_m=args.plane_inlier_mm / 1000.0,
        dry_run=args.dry_run,
    )
    try:
        lines = calibrate(request, load)
    except CalibrationError as exc:
        for line in exc.lines:
            print(f"fgs: error: {line}", file=sys.stderr)
        _err("nothing was written" + ("" if args.dry_run else f" to {args.capture}"))
    for line in lines:
        print(line)


_VALUE_OPTIONS = {"--cfg", "-c", "--package", "-p", "--config-path", "-cp", "--config-name", "-cn", "--config-dir", "-cd", "--experimental-rerun"}
_INFO_CHOICES = {"all", "config", "defaults", "defaults-tree", "plugins", "searchpath"}


def _options_then_overrides(argv: list[str]) -> list[str]:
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


def _hydra_app(task_fn: Callable[[Any], None], job_name: str, argv: list[str]) -> None:
    import hydra

    _system()
    ours = [] if any(a.startswith("hydra.job.name=") for a in argv) else [f"hydra.job.name={job_name}"]
    sys.argv = [f"fgs-{job_name}"] + _options_then_overrides(argv + ours)
    app = hydra.main(version_base="1.3", config_path="pkg://fgs_conf", config_name="config")(task_fn)
    try:
        app()
    except ValueError as exc:  # Hydra's own usage errors (e.g. --cfg together with -m)
        _err(str(exc))


def _cmd_plugins(argv: list[str]) -> None:
    import argparse

    ap = argparse.ArgumentParser(prog="fgs plugins", description=COMMANDS["plugins"])
    ap.add_argument("--json", action="store_true", help="print JSON instead of a table")
    args = ap.parse_args(argv)
    from fgs_core.registry import get_plugin_system

    system = get_plugin_system()
    comps = [c.to_json() for c in system.registry.all()]
    if args.json:
        print(json.dumps({"plugins": system.plugins, "components": comps}, indent=1))
        return
    for kind in KINDS:
        rows = [c for c in comps if c["kind"] == kind]
        print(f"{kind}:")
        if not rows:
            print("  (none)")
        for c in rows:
            print(f"  {c['name']:<16} {c['target']:<52} {c['distribution']} {c['version']}")
    for b in system.broken:
        print(f"broken plugin {b['name']} ({b['module']}, {b['distribution']}): {b['error']}")


def _cmd_report(argv: list[str]) -> None:
    import argparse

    from fgs_core.report import write_report

    ap = argparse.ArgumentParser(prog="fgs report", description=COMMANDS["report"])
    ap.add_argument("dirs", nargs="+", metavar="DIR", help="bench or multirun directories (searched for summary.json)")
    ap.add_argument("--out", default=None, help="output directory (default: the first DIR)")
    ap.add_argument("--no-paper", action="store_true", help="leave out the paper's numbers")
    ap.add_argument("--against", default=None, metavar="COLUMN",
                    help="also compare every column's successes with this column's (e.g. rekep): difference and Fisher's exact p, per task and pooled")
    args = ap.parse_args(argv)
    try:
        paths = write_report(args.dirs, args.out or args.dirs[0], with_paper=not args.no_paper, against=args.against)
    except (FileNotFoundError, KeyError, ValueError) as exc:
        _err(str(exc))
    with open(paths["markdown"]) as f:
        print(f.read())
    print("wrote " + ", ".join(paths.values()))


def _cmd_merge(argv: list[str]) -> None:
    import argparse

    from fgs_core.merge import merge_runs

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
            print(f"  note: {note}")


def main(argv: list[str] | None = None) -> None:
    global _ground_instruction
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help", "help"):
        print("usage: fgs COMMAND [ARGS...]\n\nforecast-gs: forecast the task-completed scene, then act.\n\ncommands:")
        for name, text in COMMANDS.items():
            print(f"  {name:<8} {text}")
        print("\n`fgs COMMAND --help` says more.")
        return
    cmd, rest = argv[0], argv[1:]
    if cmd not in COMMANDS:
        _err(f"unknown command {cmd!r}; commands: {', '.join(COMMANDS)}")
    try:
        if cmd == "plugins":
            return _cmd_plugins(rest)
        if cmd == "report":
            return _cmd_report(rest)
        if cmd == "merge":
            return _cmd_merge(rest)
        if cmd == "view":
            return _cmd_view(rest)
        if cmd == "calibrate":
            return _cmd_calibrate(rest)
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
        if cmd == "capture":
            return _hydra_app(_task_capture, cmd, rest)
        return _hydra_app(_task_run if cmd == "run" else _task_bench, cmd, rest)
    except FgsError as exc:
        _err(str(exc))


if __name__ == "__main__":  # pragma: no cover
    main()
