"""The support-plane chooser (``fgs_core.geometry.support_plane``) on env=sim_clutter: a finite table
above a wider tiled floor, furniture beside it, oblique cameras rolled up to 10 degrees.

    python bench/bench_table_plane.py                       # 25 scenes (seeds 0-24), apple_to_bowl
    python bench/bench_table_plane.py --seeds 5 --task cutter_to_box

Per scene and camera: the share of the image that is floor (true depth below z = -0.3 m) and the
plane chosen from the camera's whole view in the world frame (no workspace crop, no height
prior: the floor, the chair, the cabinet and the second table all in it); a choice is the table
when it lies within 1 cm of the true top (z = 0). Then ``detector=geometric``'s own choice per
view (workspace-cropped, obs.table_height as its weak prior) and the points it dropped beyond the
table's edge. Then ``fgs calibrate --table-fallback``'s computation (``calibrate_table_plane``)
on camera 0, given its true x, y and heading: the height and the two tilt angles against the
true pose (limits: 5 mm, 0.5 degrees). Per-scene lines for failures; a summary at the end.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def _yaml(path: Path) -> dict:
    import yaml

    return yaml.safe_load(path.read_text())


def _down(T):
    return math.degrees(math.asin(max(-1.0, min(1.0, -T[2, 2]))))


def _roll(T):
    return math.degrees(math.asin(max(-1.0, min(1.0, T[2, 0]))))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--task", default="apple_to_bowl")
    ap.add_argument("--seeds", type=int, default=25)
    ap.add_argument("--env", default="sim_clutter")
    ap.add_argument("--out", default=None, help="a JSON file for the per-scene records")
    args = ap.parse_args(argv)

    sys.path.insert(0, str(ROOT / "bench"))
    from bench_detector import env_options

    from fgs_calibrate.calibrate import calibrate_table_plane
    from fgs_core.geometry.points import backproject
    from fgs_core.geometry.support_plane import SupportPlaneError, choose_support_plane
    from fgs_detectors.geometric import GeometricDetector
    from fgs_sim.env import SimEnv

    robot = _yaml(ROOT / "conf" / "robot" / "ur5e.yaml")
    env = SimEnv(task=_yaml(ROOT / "conf" / "task" / f"{args.task}.yaml"), robot=robot, **env_options(args.env, False, False))
    detector = GeometricDetector()
    up = np.array([0.0, 0.0, 1.0])
    records = []
    try:
        for seed in range(args.seeds):
            obs = env.reset(seed)
            rec: dict = {"seed": seed, "views": []}
            for frame, cam in zip(obs.frames, env._cameras):
                pts = backproject(frame.depth, cam)[0]
                floor = float(np.mean(pts[:, 2] < -0.3)) if len(pts) else 0.0
                try:
                    sp = choose_support_plane(pts, up=up, eye=cam.T_world_cam[:3, 3], camera=cam.name)
                    h, why = sp.height, sp.lines()
                except SupportPlaneError as exc:
                    h, why = float("nan"), [str(exc)]
                rec["views"].append({"camera": cam.name, "floor_share": round(floor, 3), "chosen_z": round(h, 4),
                                     "table": bool(abs(h) < 0.01), "why": why})
            seg = detector.segment(obs)
            rec["detector_z"] = {int(k): round(v.height, 4) for k, v in seg.support_planes.items()}
            rec["detector_table"] = bool(seg.support_planes) and all(abs(v.height) < 0.01 for v in seg.support_planes.values())
            rec["dropped_points"] = int(len(seg.dropped_points))
            cam = env._cameras[0]
            T = cam.T_world_cam
            heading = math.degrees(math.atan2(T[1, 2], T[0, 2]))
            try:
                res = calibrate_table_plane(obs, cam.name, T[:2, 3].tolist(), heading)[0]
                G = res.T_world_cam
                rec["fallback"] = {"height_err_mm": round(float(abs(G[2, 3] - T[2, 3])) * 1000.0, 3),
                                   "down_err_deg": round(abs(_down(G) - _down(T)), 4), "roll_err_deg": round(abs(_roll(G) - _roll(T)), 4),
                                   "true_roll_deg": round(_roll(T), 2), "true_down_deg": round(_down(T), 2)}
            except Exception as exc:  # reported, counted as a failure
                rec["fallback"] = {"error": str(exc)}
            records.append(rec)
            fb = rec["fallback"]
            ok_fb = "error" not in fb and fb["height_err_mm"] <= 5.0 and max(fb["down_err_deg"], fb["roll_err_deg"]) <= 0.5
            views_ok = all(v["table"] for v in rec["views"])
            print(f"seed {seed}: floor share {[v['floor_share'] for v in rec['views']]}, chosen z {[v['chosen_z'] for v in rec['views']]}, "
                  f"detector z {list(rec['detector_z'].values())}, dropped {rec['dropped_points']}, fallback {fb}"
                  + ("" if views_ok and rec["detector_table"] and ok_fb else "  <-- FAIL"))
            if not views_ok:
                for v in rec["views"]:
                    if not v["table"]:
                        print("   " + v["camera"] + ":\n     " + "\n     ".join(v["why"]))
    finally:
        env.close()
    views = [v for r in records for v in r["views"]]
    fbs = [r["fallback"] for r in records if "error" not in r["fallback"]]
    n = len(records)
    with_floor = [r for r in records if any(v["floor_share"] > 0.05 for v in r["views"])]
    print(f"scenes {n} (with the floor in view, over 5% of some image: {len(with_floor)}); views {len(views)}, "
          f"floor share median {np.median([v['floor_share'] for v in views]):.2f}")
    print(f"whole-view chooser: the table in {sum(v['table'] for v in views)}/{len(views)} views; "
          f"scenes with every view right {sum(all(v['table'] for v in r['views']) for r in records)}/{n}")
    print(f"detector=geometric: the table in every view in {sum(r['detector_table'] for r in records)}/{n} scenes")
    if fbs:
        print(f"table fallback (camera 0): {len(fbs)}/{n} ran; height error max {max(f['height_err_mm'] for f in fbs):.2f} mm, "
              f"tilt error max {max(max(f['down_err_deg'], f['roll_err_deg']) for f in fbs):.3f} deg; within 5 mm and 0.5 deg: "
              f"{sum(f['height_err_mm'] <= 5 and max(f['down_err_deg'], f['roll_err_deg']) <= 0.5 for f in fbs)}/{n}")
    if args.out:
        Path(args.out).write_text(json.dumps(records, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
