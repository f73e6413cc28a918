"""Object extraction quality and speed of representation=pointcloud on the simulated tasks.

    python bench/bench_pointcloud.py                                  # 3 tasks x 25 seeds
    python bench/bench_pointcloud.py --tasks apple_to_bowl --seeds 5
    python bench/bench_pointcloud.py --no-noise                       # ideal depth and masks

For every trial it builds the scene from the env's observation (its depth and detection noise
on, unless --no-noise) and compares each task object with the simulator's truth: the object's
visible surface in the same cameras, back-projected from noise-free depth with the
simulator's own segmentation. Per object it reports a surface IoU within 1 cm (precision:
fused points near the true surface; recall: true surface near fused points; IoU = 1 / (1/P +
1/R - 1)), and per trial whether every object was found exactly once with its label. Also
prints the median build and render times (one 320x240 observation view).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

from fgs_pointcloud.evaluation import surface_iou, true_surfaces

ROOT = Path(__file__).resolve().parents[1]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--tasks", default="apple_to_bowl,cutter_to_box,sponge_to_tray")
    ap.add_argument("--seeds", type=int, default=25)
    ap.add_argument("--no-noise", action="store_true", help="turn the env's depth and detection noise off")
    ap.add_argument("--json", default=None, help="write the summary here")
    args = ap.parse_args(argv)

    import yaml

    from fgs_pointcloud.builder import PointCloudRepresentation
    from fgs_sim.env import SimEnv

    robot = yaml.safe_load((ROOT / "conf" / "robot" / "ur5e.yaml").read_text())
    rep = PointCloudRepresentation(text_encoder="hash")
    summary: dict = {}
    for task in args.tasks.split(","):
        tdict = yaml.safe_load((ROOT / "conf" / "task" / f"{task}.yaml").read_text())
        opts = {"depth_noise": False, "detection_noise": False} if args.no_noise else {}
        env = SimEnv(task=tdict, robot=robot, **opts)
        ious: dict[str, list[float]] = defaultdict(list)
        build_s, render_s, exact = [], [], 0
        failures = []
        for seed in range(args.seeds):
            obs = env.reset(seed)
            if seed == 0:
                rep.build(obs)  # warm-up (imports)
            t = time.perf_counter()
            scene = rep.build(obs)
            build_s.append(time.perf_counter() - t)
            t = time.perf_counter()
            scene.render(obs.frames[0].camera)
            render_s.append(time.perf_counter() - t)
            truth = true_surfaces(env)
            labels = {n: o.label for n, o in env._objects.items()}
            ok = sorted(o.label for o in scene.objects) == sorted(labels[n] for n in truth)
            exact += ok
            if not ok:
                failures.append({"seed": seed, "objects": [o.id for o in scene.objects]})
            for name, pts in truth.items():
                objs = [o for o in scene.objects if o.label == labels[name]]
                ious[name].append(surface_iou(np.asarray(objs[0].points), pts)[0] if len(objs) == 1 else 0.0)
        env.close()
        row = {
            "trials": args.seeds,
            "all_objects_exact": exact,
            "iou_mean": {k: round(float(np.mean(v)), 3) for k, v in ious.items()},
            "iou_min": {k: round(float(np.min(v)), 3) for k, v in ious.items()},
            "build_s_median": round(statistics.median(build_s), 3),
            "render_s_median": round(statistics.median(render_s), 3),
            "failures": failures,
        }
        summary[task] = row
        print(f"{task}: objects exact {exact}/{args.seeds}; IoU mean {row['iou_mean']} min {row['iou_min']}; "
              f"build {row['build_s_median']} s, render {row['render_s_median']} s (medians)")
        for f in failures:
            print("   failure:", f)
    if args.json:
        Path(args.json).write_text(json.dumps(summary, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
