"""``fgs view PATH``: serve a run directory, a recorded observation (a capture folder, a nerfstudio
dataset) or a PLY file in the browser 3D viewer, or name a run's objects (``--name``).

Imported by ``plugin.py`` when ``fgs`` starts: viser and the viewer load only when the command runs.
"""

from __future__ import annotations

import argparse

from fgs_core.app.commands import error
from fgs_core.hookspecs import Command
from fgs_viewer.config import ViewerAddress

HELP = ("Look at a run directory (scene, candidates, scores, grasp, planned motion), a capture folder, a nerfstudio "
        "dataset or a PLY file in a browser 3D viewer.")


def _add_arguments(ap: argparse.ArgumentParser) -> None:
    from fgs_viewer.data import KINDS

    ap.add_argument("path", metavar="PATH", help="what to show: " + "; ".join(KINDS))
    ap.add_argument("--host", default=ViewerAddress.host, help=f"address to listen on (default {ViewerAddress.host}: this machine only)")
    ap.add_argument("--port", type=int, default=ViewerAddress.port, help=f"port to listen on (default {ViewerAddress.port})")
    ap.add_argument("--up", default=None, metavar="AXIS",
                    help="the scene's up axis, one of +x -x +y -y +z -z (default +z, the robot's world frame; nerfstudio and INRIA 3DGS "
                         "scenes are often -y: --up -y); the camera starts framing the scene's bounds")
    # `--up -y` as well as `--up=-y`: argparse reads a value that starts with "-" as an option
    # unless it looks like a negative number; -x, -y and -z count as such here (view takes no
    # such option). Without this private attribute (another Python), write --up=-y.
    matcher = getattr(ap, "_negative_number_matcher", None)
    if matcher is not None and hasattr(matcher, "pattern"):
        import re

        ap._negative_number_matcher = re.compile(f"(?:{matcher.pattern})|^-[xyzXYZ]$")
    ap.add_argument("--once", action="store_true", help="load everything, print what would be shown and exit without serving (a check)")
    ap.add_argument("--name", action="store_true",
                    help="with PATH a run directory: name the run's unnamed objects (object_<k>) in the browser; writes PATH/names.json and "
                         "prints the `fgs run ... detection.names=...` command that reruns with them")
    ap.add_argument("--all", action="store_true", help="with --name: offer every object, named or not")
    ap.add_argument("--timeout", type=float, default=0.0, metavar="S", help="with --name: stop waiting after S seconds (0: no limit)")


def _run(args: argparse.Namespace) -> None:
    if (args.all or args.timeout) and not args.name:
        error("--all and --timeout go with --name")
    if args.up is not None:
        from fgs_viewer.data import ViewerError
        from fgs_viewer.framing import parse_up

        try:
            parse_up(args.up)
        except ViewerError as exc:
            error(f"--up: {exc}")
        if args.name:
            error("--up goes with showing a PATH, not with --name (a run's objects are in the robot's frame, +z up)")
    if args.timeout < 0:
        error(f"--timeout must be >= 0 seconds (0: no limit), got {args.timeout:g}")
    try:
        from fgs_viewer.app import name_run_dir, serve_path
    except ImportError as exc:
        error(str(exc))
    if args.name:
        from fgs_viewer.select import close_live_viewers

        try:
            name_run_dir(args.path, host=args.host, port=args.port, timeout_s=args.timeout, all_objects=args.all)
        finally:
            close_live_viewers()
        return
    serve_path(args.path, host=args.host, port=args.port, block=not args.once, up=args.up)


VIEW = Command(name="view", help=HELP, run=_run, add_arguments=_add_arguments)
