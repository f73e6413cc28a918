"""The 3D half of detector=sam_auto on the simulator, with masks made from the truth as SAM's
automatic generator would give them (no SAM weights are needed or used).

    python bench/bench_sam_auto.py --seeds 5               # env=sim_nomask's rig, 3 tasks
    python bench/bench_sam_auto.py --env sim_hard --seeds 5
    python bench/bench_sam_auto.py --touching --seeds 5    # two pairs of objects in contact
    python bench/bench_sam_auto.py --set overlap_radius=0.01   # any SamAutoConfig field

Each frame gets the simulator's true mask of every object (SAM's "whole" masks) and the masks
an automatic generator adds around them: the upper half of each object's mask (a part), the
union of every two objects whose masks touch (a mask of two objects), the background (all
pixels that are no object), each connected region above the table that is no object (the
arm, its mount) and the whole image. ``SamAutoDetector.segment_masks`` lifts, filters,
de-duplicates and merges them across views; the instances are scored as
``bench/bench_detector.py`` scores ``detector=geometric``'s (exactly once, extras, surface
IoU). This measures the lifting, the objects-not-parts rule and the merging across views with
ideal masks: an upper bound for what SAM's masks can give, not SAM's accuracy.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_detector import ROOT, _yaml, env_options, evaluate_trial, scene_arguments, summarize  # noqa: E402


def sam_like_masks(obs, truth) -> list[list[np.ndarray]]:
    """Per frame: the true object masks and the extra masks an automatic generator makes."""
    from scipy import ndimage

    from fgs_core.geometry.points import backproject

    out = []
    for frame, objs in zip(obs.frames, truth):
        H, W = np.asarray(frame.depth).shape
        ms = [m for _, m in objs.values() if m.any()]
        extra = []
        for m in ms:
            rows = np.flatnonzero(m.any(axis=1))
            extra.append(m & (np.arange(H)[:, None] < rows.mean()))
        grown = [ndimage.binary_dilation(m, iterations=2) for m in ms]
        for i in range(len(ms)):
            for j in range(i + 1, len(ms)):
                if (grown[i] & ms[j]).any():
                    extra.append(ms[i] | ms[j])
        objects = np.any(ms, axis=0) if ms else np.zeros((H, W), bool)
        extra.append(~objects)
        pts, pix = backproject(frame.depth, frame.camera, ~objects)
        above = np.zeros(H * W, bool)
        above[pix[pts[:, 2] > float(obs.table_height) + 0.01]] = True
        lab, n = ndimage.label(above.reshape(H, W))
        extra.extend(lab == k for k in range(1, n + 1) if np.count_nonzero(lab == k) >= 20)
        extra.append(np.ones((H, W), bool))
        out.append(ms + extra)
    return out


class TruthMasks:
    """``segment(obs)`` as bench_detector calls it: sam_auto's 3D steps on ``sam_like_masks``."""

    def __init__(self, env, detector):
        self.env, self.detector = env, detector

    def segment(self, obs):
        return self.detector.segment_masks(obs, sam_like_masks(obs, self.env.true_instance_masks(obs)))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    scene_arguments(ap, seeds=5)
    ap.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE", help="detector options (SamAutoConfig fields)")
    args = ap.parse_args(argv)

    from fgs_core.testing.tiny_models import save_tiny_sam
    from fgs_detectors.sam_auto import SamAutoDetector
    from fgs_sim.env import SimEnv

    robot = _yaml(ROOT / "conf" / "robot" / "ur5e.yaml")
    with tempfile.TemporaryDirectory() as d:
        save_tiny_sam(d)  # the detector needs a model directory; its masks are not used here
        detector = SamAutoDetector(model_path=d, **dict(kv.split("=", 1) for kv in args.set))
    records = []
    for task in args.tasks.split(","):
        env = SimEnv(task=_yaml(ROOT / "conf" / "task" / f"{task}.yaml"), robot=robot, **env_options(args.env, args.touching, False))
        try:
            for seed in range(args.seeds):
                obs = env.reset(seed)
                rec = {"task": task, "seed": seed, **evaluate_trial(env, TruthMasks(env, detector), obs)}
                records.append(rec)
                if not rec["exact"] or rec["extras"] or min(rec["iou"].values(), default=1.0) < 0.8 or any(not t["split"] for t in rec["touching"]):
                    print(f"  {task} seed {seed}: found {rec['found']}, extras {rec['extras']}, IoU {rec['iou']}")
        finally:
            env.close()
    s = summarize(records)
    print(f"all: exactly once {s['exact']}/{s['trials']}; extras {s['extras']}; IoU mean {s['iou_mean']} min {s['iou_min']}; "
          f"touching split {s['touching_split']}/{s['touching_pairs']}; "
          f"3D steps {s['seconds_median']} s median, {s['seconds_max']} s max")
    return 0


if __name__ == "__main__":
    sys.exit(main())
