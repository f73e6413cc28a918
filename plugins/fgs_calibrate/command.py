"""``fgs calibrate``: camera extrinsics (``T_world_cam``) of a capture folder, written into its
``capture.json``.

Imported by ``plugin.py`` when ``fgs`` starts: the implementation (``fgs_calibrate.calibrate``)
and OpenCV load only when the command runs.
"""

from __future__ import annotations

import argparse
import os
import re
import sys

from fgs_core.app.commands import error
from fgs_core.hookspecs import Command

HELP = ("Camera extrinsics (T_world_cam) of a capture from a ChArUco board (at a known pose, or held by the arm) "
        "or the table plane; writes capture.json.")

EPILOG = """modes (one of):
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


def _run(argv: list[str]) -> None:
    from fgs_core.errors import ObservationError

    ap = argparse.ArgumentParser(prog="fgs calibrate", description=HELP, epilog=EPILOG,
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
        error("--board is not used by --table-fallback (it needs no board)")
    if not args.table_fallback and (args.base_xy is not None or args.heading_deg is not None):
        error("--base-xy and --heading-deg go with --table-fallback")
    try:
        from fgs_calibrate.calibrate import CalibrationError, calibrate
        from fgs_calibrate.config import BoardSpec, CalibrateRequest, parse_numbers
    except ImportError as exc:
        error(f"fgs calibrate needs the fgs_calibrate plugin of forecast-gs: pip install 'forecast-gs[calibrate]' ({exc})")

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
            from fgs_core.safe_text import printable

            print(f"fgs: error: {printable(line)}", file=sys.stderr)
        error("nothing was written" + ("" if args.dry_run else f" to {args.capture}"))
    for line in lines:
        print(line)


CALIBRATE = Command(name="calibrate", help=HELP, run=_run)
