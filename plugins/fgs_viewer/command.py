"""``fgs view``: serve a run directory in the browser 3D viewer, or name its objects (``--name``).

Imported by ``plugin.py`` when ``fgs`` starts: viser and the viewer load only when the command runs.
"""

from __future__ import annotations

import argparse

from fgs_core.commands import Command, error

HELP = "Serve a run directory in a browser 3D viewer: scene, candidates, scores, grasp, planned motion."


def _add_arguments(ap: argparse.ArgumentParser) -> None:
    ap.add_argument("run_dir", metavar="RUN_DIR", help="a run directory of `fgs run` (episode.json, scene.ply)")
    ap.add_argument("--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1: this machine only)")
    ap.add_argument("--port", type=int, default=8080, help="port to listen on (default 8080)")
    ap.add_argument("--once", action="store_true", help="load, report and exit without serving (a check)")
    ap.add_argument("--name", action="store_true",
                    help="name the run's unnamed objects (object_<k>) in the browser; writes RUN_DIR/names.json and "
                         "prints the `fgs run ... detection.names=...` command that reruns with them")
    ap.add_argument("--all", action="store_true", help="with --name: offer every object, named or not")
    ap.add_argument("--timeout", type=float, default=0.0, metavar="S", help="with --name: stop waiting after S seconds (0: no limit)")


def _run(args: argparse.Namespace) -> None:
    if (args.all or args.timeout) and not args.name:
        error("--all and --timeout go with --name")
    if args.timeout < 0:
        error(f"--timeout must be >= 0 seconds (0: no limit), got {args.timeout:g}")
    try:
        from fgs_viewer.app import name_run_dir, serve_run_dir
    except ImportError as exc:
        error(str(exc))
    if args.name:
        from fgs_viewer.select import close_live_viewers

        try:
            name_run_dir(args.run_dir, host=args.host, port=args.port, timeout_s=args.timeout, all_objects=args.all)
        finally:
            close_live_viewers()
        return
    serve_run_dir(args.run_dir, host=args.host, port=args.port, block=not args.once)


VIEW = Command(name="view", help=HELP, run=_run, add_arguments=_add_arguments)
