"""How far off an env preset's reported camera poses put the scene.

    python bench/calibration_error.py --env sim_hard             # seeds 0..24
    python bench/calibration_error.py --env sim_miscalibrated --seeds 5
    python bench/calibration_error.py --env sim_hard --level     # after level_cameras
    python bench/calibration_error.py --env sim_hard --level --refine   # then refine_cameras
    python bench/calibration_error.py --env sim_hard --level --robot --refine  # against the arm first

For each trial it compares the extrinsics the observation reports with the cameras' true
poses and prints, in millimetres, where a point at the workspace centre (on the table) lands
when seen through each reported camera (its distance from the true point), and how far apart
two cameras put it (what the fusion of their views has to absorb), and the vertical part of
the first. With ``--level`` the poses are first re-levelled on the table as
``level_cameras.enabled=true`` does (``fgs_core.geometry.extrinsics``); with ``--robot`` each camera is
then aligned with the arm it sees (``fgs_core.geometry.alignment.align_to_robot``, as
``refine_cameras.robot=true``) and with ``--refine`` the views with one another. Nothing else is
fitted. Besides the centre point it prints each camera's error at the objects (absolute) and
between two cameras there.
"""

from __future__ import annotations

import argparse
import itertools
import statistics
import sys
import time

import numpy as np


def _displacement(T_reported: np.ndarray, T_true: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Where world point ``p`` seen by the true camera is placed by the reported one."""
    D = np.asarray(T_reported) @ np.linalg.inv(np.asarray(T_true))
    return D[:3, :3] @ p + D[:3, 3]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--env", default="sim_hard", help="an env preset of conf/env (or sim)")
    ap.add_argument("--task", default="apple_to_bowl")
    ap.add_argument("--seeds", type=int, default=25)
    ap.add_argument("--level", action="store_true", help="re-level the reported poses on the table first")
    ap.add_argument("--robot", action="store_true", help="then align each camera with the arm it sees (fgs_core.geometry.alignment.align_to_robot)")
    ap.add_argument("--refine", action="store_true", help="then align the views in x, y and yaw (fgs_core.geometry.alignment)")
    args = ap.parse_args(argv)

    from hydra import compose, initialize_config_module
    from hydra.core.global_hydra import GlobalHydra

    from fgs_core.app.pipeline import _plain, instantiate_component
    from fgs_core.registry import get_plugin_system, register_configs

    register_configs(get_plugin_system())
    GlobalHydra.instance().clear()
    with initialize_config_module(config_module="fgs_conf", version_base="1.3"):
        cfg = compose("config", overrides=[f"env={args.env}", f"task={args.task}"])
    env = instantiate_component(cfg, "env", task=_plain(cfg.task), robot=_plain(cfg.robot))
    planner = instantiate_component(cfg, "planner", robot=_plain(cfg.robot)) if args.robot else None
    per_camera, pairs, vertical, level_ms, refine_ms, refused, at_objects = [], [], [], [], [], [], []
    robot_ms, at_objects_abs = [], []
    try:
        for seed in range(args.seeds):
            obs = env.reset(seed)
            if args.level:
                from fgs_core.geometry.extrinsics import level_cameras_on_table

                t0 = time.perf_counter()
                obs, _ = level_cameras_on_table(obs)
                level_ms.append(1000 * (time.perf_counter() - t0))
            if args.robot:
                from fgs_core.geometry.alignment import align_to_robot

                t0 = time.perf_counter()
                pts, nrm = planner.robot_surface(obs.robot, 0.005, getattr(env, "robot_geometry", "visual"))
                obs, recs = align_to_robot(obs, pts, nrm)
                placed = [r["camera"] for r in recs if r["applied"]]
                robot_ms.append(1000 * (time.perf_counter() - t0))
                refused += [r["reason"] for r in recs if not r["applied"]]
            if args.refine:
                from fgs_core.geometry.alignment import align_cameras

                t0 = time.perf_counter()
                # as the pipeline does: the cameras the arm placed are references
                obs, recs = align_cameras(obs, fixed=placed if args.robot else ())
                refine_ms.append(1000 * (time.perf_counter() - t0))
                refused += [r["reason"] for r in recs if not r["applied"]]
            lo, hi = np.asarray(obs.workspace.lower, float), np.asarray(obs.workspace.upper, float)
            p = np.array([(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, obs.table_height])
            seen = [_displacement(f.camera.T_world_cam, cam.T_world_cam, p) for f, cam in zip(obs.frames, env.cameras)]
            cams = [1000 * float(np.linalg.norm(q - p)) for q in seen]
            apart = [1000 * float(np.linalg.norm(a - b)) for a, b in itertools.combinations(seen, 2)]
            up = [1000 * float(abs(q[2] - p[2])) for q in seen]
            for name in env.object_names:  # where the cameras disagree about each object
                q = np.asarray(env.object_pose(name))[:3, 3]
                at = [_displacement(f.camera.T_world_cam, cam.T_world_cam, q) for f, cam in zip(obs.frames, env.cameras)]
                at_objects.extend(1000 * float(np.linalg.norm(a - b)) for a, b in itertools.combinations(at, 2))
                at_objects_abs.extend(1000 * float(np.linalg.norm(a - q)) for a in at)
            per_camera += cams
            pairs += apart
            vertical += up
            print(f"seed {seed:3d}: per camera {' '.join(f'{c:5.1f}' for c in cams)} mm (vertical {' '.join(f'{c:5.1f}' for c in up)}); "
                  f"between cameras {' '.join(f'{c:5.1f}' for c in apart)} mm")
    finally:
        env.close()
        if planner is not None and hasattr(planner, "close"):
            planner.close()
    for name, v in (("per camera", per_camera), ("vertical, per camera", vertical), ("between two cameras", pairs),
                    ("per camera, at the objects", at_objects_abs), ("between two cameras, at the objects", at_objects)):
        print(f"{name}: median {statistics.median(v):.1f} mm, range {min(v):.1f} to {max(v):.1f} mm ({len(v)} values)")
    if level_ms:
        print(f"level_cameras: median {statistics.median(level_ms):.0f} ms an observation")
    if robot_ms:
        print(f"refine_cameras.robot: median {statistics.median(robot_ms):.0f} ms an observation (with the arm's surface)")
    if refine_ms:
        print(f"refine_cameras: median {statistics.median(refine_ms):.0f} ms an observation; {len(refused)} corrections refused"
              + (f" ({'; '.join(sorted(set(refused)))})" if refused else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
