"""Measure `fgs calibrate --board-pose` against the simulator's true camera poses, per
resolution, over several seeds (the numbers in docs/real-robot.md, "Calibrating the cameras").

    python bench/calibration_board.py --resolutions 320x240,640x480,960x720,1280x960 --seeds 0-4
    python bench/calibration_board.py --resolutions 320x240 --board 7,5,0.1,0.07

The board is centred at (0.5, 0) on the table, turned 45 degrees (the simulator's default
board unless --board says otherwise); each seed is a different layout of the Apple-to-Bowl
objects on and around it. Uses the same functions as the command (no files written).
"""

from __future__ import annotations

import argparse
import math
import os

import numpy as np
import yaml
from scipy.spatial.transform import Rotation

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _seeds(text: str) -> list[int]:
    if "-" in text:
        a, b = text.split("-")
        return list(range(int(a), int(b) + 1))
    return [int(x) for x in text.split(",")]


def main() -> None:
    from fgs_calibrate.board import Board
    from fgs_calibrate.calibrate import CalibrationError, calibrate_board_pose
    from fgs_calibrate.config import BoardSpec, board_pose_matrix
    from fgs_sim.env import SimEnv

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--resolutions", default="320x240,640x480,960x720,1280x960")
    ap.add_argument("--seeds", default="0-4")
    ap.add_argument("--board", default="11,8,0.05,0.035,DICT_4X4_50")
    ap.add_argument("--task", default="apple_to_bowl")
    args = ap.parse_args()
    spec = BoardSpec.parse(args.board)
    with open(os.path.join(REPO, "conf", "task", f"{args.task}.yaml")) as fh:
        task = yaml.safe_load(fh)
    with open(os.path.join(REPO, "conf", "robot", "ur5e.yaml")) as fh:
        robot = yaml.safe_load(fh)
    w, h = spec.squares_x * spec.square_length_m, spec.squares_y * spec.square_length_m
    T0 = board_pose_matrix(0.0, 0.0, 0.001, 45.0)
    origin = np.array([0.5, 0.0, 0.001]) - T0[:3, :3] @ [w / 2, h / 2, 0.0]
    pose = [float(origin[0]), float(origin[1]), 0.001, 45.0]
    board_cfg = dict(enabled=True, pose=pose, **spec.to_json())
    board = Board(spec)
    T_world_board = board_pose_matrix(*pose)
    print(f"board {args.board} ({w:.2f} x {h:.2f} m), origin {np.round(origin, 4).tolist()}, yaw 45 deg; seeds {args.seeds}")
    for res in args.resolutions.split(","):
        W, H = (int(v) for v in res.split("x"))
        env = SimEnv(task=task, robot=robot, image_width=W, image_height=H, calibration_board=board_cfg)
        rows: dict[str, list] = {}
        failed = []
        try:
            for seed in _seeds(args.seeds):
                obs = env.reset(seed)
                truth = {c.name: c.T_world_cam for c in env.cameras}
                for f in obs.frames:
                    try:
                        r = calibrate_board_pose(obs, board, T_world_board, [f.camera.name], min_corners=6, max_error_px=5.0)[0]
                    except CalibrationError as exc:
                        failed.append(f"seed {seed} {exc.lines[0]}")
                        continue
                    T, Tt = r.T_world_cam, truth[f.camera.name]
                    mm = float(np.linalg.norm(T[:3, 3] - Tt[:3, 3]) * 1000)
                    deg = float(math.degrees(Rotation.from_matrix(T[:3, :3].T @ Tt[:3, :3]).magnitude()))
                    rows.setdefault(f.camera.name, []).append((mm, deg, r.corners, r.rms_px))
        finally:
            env.close()
        for name in sorted(rows):
            a = np.array(rows[name])
            print(f"{W}x{H} {name}: {len(a)} views, position error max {a[:, 0].max():.2f} mm (median {np.median(a[:, 0]):.2f}), "
                  f"rotation max {a[:, 1].max():.3f} deg (median {np.median(a[:, 1]):.3f}), corners {int(a[:, 2].min())}-{int(a[:, 2].max())}, "
                  f"RMS {a[:, 3].min():.2f}-{a[:, 3].max():.2f} px")
        for line in failed:
            print(f"{W}x{H} failed: {line}")


if __name__ == "__main__":
    main()
