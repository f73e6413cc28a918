"""Class-agnostic segmentation quality and speed of detector=geometric, masks withheld.

    python bench/bench_detector.py                          # env=sim_nomask, 3 tasks x 25 seeds
    python bench/bench_detector.py --env sim_hard           # the harder rig's noise and calibration
    python bench/bench_detector.py --touching               # two pairs of objects placed in contact
    python bench/bench_detector.py --hd --seeds 5           # one 1280x720 camera: segmentation time
    python bench/bench_detector.py --env sim_clutter        # the cluttered real table: counts objects
    python bench/bench_detector.py --set crease_split=true  # a detector option (repeatable)

Each trial observes the simulated scene with the instance masks withheld and runs
``GeometricDetector.segment``. Every instance is matched to the simulated object that covers
most of its mask pixels over all views (by the simulator's own segmentation), when that object
covers at least half of them. A trial finds its objects *exactly once* when every task object
and distractor is the match of exactly one instance; instances matched to nothing (the arm, a
fragment of table) are counted as extras. Per object the surface IoU within 1 cm of the
instance's fused points against the object's true visible surface is reported (the measure
of ``bench/bench_pointcloud.py``; the truth is back-projected through the cameras as the
observation reports them, so a miscalibrated rig's IoU measures the segmentation alone), and with ``--touching`` whether each pair that was placed
in contact came out as two instances. On ``env=sim_clutter`` the counts are per object (every
object with at least ``MIN_OBJECT_POINTS`` pixels in view, clutter included: found exactly once
of all), spurious instances per scene, and the pairs of ``obs.metadata["pairs"]`` that held after
settling (stacked, touching, inside, same_colour) split into two instances. Results are appended per trial to ``--out``/trials.jsonl
as they are produced; the summary goes to ``--out``/summary.json.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
TASKS = "cutter_to_box,apple_to_bowl,sponge_to_tray"
TOUCHING = [["manipulated", "reference"], ["distractor", "manipulated"]]
PAIR_KINDS = ("stacked", "touching", "inside", "same_colour")
MIN_OBJECT_POINTS = 30  # env=sim_clutter: an object counts when this many of its pixels are in view (all views)


def _yaml(path: Path) -> dict:
    import yaml

    return yaml.safe_load(path.read_text())


def env_options(env: str, touching: bool, hd: bool) -> dict:
    """SimEnv keyword arguments of an env preset (``conf/env/<env>.yaml``) with masks withheld."""
    opts: dict = {}
    if env != "sim":
        node = _yaml(ROOT / "conf" / "env" / f"{env}.yaml")
        opts.update({k: v for k, v in node.items() if k != "defaults"})
    opts["provide_masks"] = False
    if touching:
        opts["touching_pairs"] = TOUCHING
    if hd:
        opts.update(image_width=1280, image_height=720, num_cameras=1)
    return opts


def true_surfaces_as_reported(env, obs) -> dict[str, np.ndarray]:
    """Each object's visible surface, noise-free, back-projected through the cameras as the
    observation reports them: with a miscalibrated rig the truth sits where the views put it,
    so the IoU measures the segmentation, not the calibration error."""
    from fgs_core.geometry.points import backproject

    out: dict[str, list] = {}
    for cam, frame in zip(env._cameras, obs.frames):
        _, depth, seg = env._render(cam)
        for name, o in env._objects.items():
            m = seg == o.body
            if m.any():
                out.setdefault(name, []).append(backproject(depth, frame.camera, m)[0])
    return {k: np.concatenate(v) for k, v in out.items()}


def evaluate_trial(env, detector, obs) -> dict:
    """One trial's record (see the module doc)."""
    from fgs_detectors.evaluation import match_instances
    from fgs_pointcloud.evaluation import surface_iou

    t0 = time.perf_counter()
    seg = detector.segment(obs)
    seconds = time.perf_counter() - t0
    matches = match_instances(seg.instances, env.true_instance_masks(obs))
    truth = true_surfaces_as_reported(env, obs)
    found = {name: [i for i, (m, _) in enumerate(matches) if m == name] for name in truth}
    iou = {}
    for name, idx in found.items():
        iou[name] = round(surface_iou(np.asarray(seg.instances[idx[0]].points), truth[name])[0], 4) if len(idx) == 1 else 0.0
    touching = []
    for rec in (obs.metadata or {}).get("touching", []):
        if rec.get("touching"):
            a, b = rec["pair"]
            touching.append({"pair": [a, b], "split": len(found.get(a, [])) == 1 and len(found.get(b, [])) == 1})
    extra: dict = {}
    if "pairs" in (obs.metadata or {}):  # env=sim_clutter: count objects, and the designed pairs by kind
        visible = {n for n, pts in truth.items() if len(pts) >= MIN_OBJECT_POINTS}
        extra["objects"] = len(visible)
        extra["objects_once"] = sum(1 for n in visible if len(found.get(n, [])) == 1)
        extra["objects_missed"] = sorted(n for n in visible if not found.get(n))
        extra["objects_split"] = sorted(n for n in visible if len(found.get(n, [])) > 1)
        extra["pairs"] = [
            {"pair": r["pair"], "kind": r["kind"], "split": all(len(found.get(n, [])) == 1 for n in r["pair"])}
            for r in obs.metadata["pairs"]
            if r.get("holds") and all(n in visible for n in r["pair"])
        ]
    return {
        "exact": all(len(v) == 1 for v in found.values()),
        "found": {k: len(v) for k, v in found.items()},
        "extras": sum(1 for m, _ in matches if m is None),
        "iou": iou,
        "touching": touching,
        "seconds": round(seconds, 4),
        "timings_s": {k: round(v, 4) for k, v in seg.timings_s.items()},
        "image": [obs.frames[0].camera.width, obs.frames[0].camera.height, len(obs.frames)],
        **extra,
    }


def summarize(records: list[dict]) -> dict:
    """Totals over trial records: exact-once rate, IoU per object kind, touching splits, time;
    with env=sim_clutter's ground truth also per object (found exactly once of all visible
    objects), spurious instances per scene and the designed pairs split, per kind."""
    ious = [v for r in records for v in r["iou"].values()]
    pairs = [t for r in records for t in r["touching"]]
    objects: dict = {}
    if records and all("objects" in r for r in records):
        n_obj = sum(r["objects"] for r in records)
        once = sum(r["objects_once"] for r in records)
        objects = {
            "objects": n_obj,
            "objects_once": once,
            "objects_once_rate": round(once / max(n_obj, 1), 4),
            "spurious_per_scene": round(sum(r["extras"] for r in records) / len(records), 3),
            "pairs_split": {
                k: [sum(p["split"] for r in records for p in r["pairs"] if p["kind"] == k), sum(1 for r in records for p in r["pairs"] if p["kind"] == k)]
                for k in PAIR_KINDS
            },
        }
    return {
        "trials": len(records),
        "exact": sum(r["exact"] for r in records),
        "exact_rate": round(sum(r["exact"] for r in records) / max(len(records), 1), 4),
        "iou_mean": round(float(np.mean(ious)), 4) if ious else None,
        "iou_min": round(float(np.min(ious)), 4) if ious else None,
        "extras": sum(r["extras"] for r in records),
        "touching_pairs": len(pairs),
        "touching_split": sum(t["split"] for t in pairs),
        "seconds_median": round(statistics.median(r["seconds"] for r in records), 4) if records else None,
        "seconds_max": round(max(r["seconds"] for r in records), 4) if records else None,
        **objects,
    }


def objects_line(s: dict) -> str:
    """The per-object figures of a summary (env=sim_clutter), one line."""
    pk = "; ".join(f"{k} {v[0]}/{v[1]}" for k, v in s["pairs_split"].items())
    return (f"objects exactly once {s['objects_once']}/{s['objects']} ({s['objects_once_rate']:.1%}); "
            f"spurious {s['spurious_per_scene']} per scene; pairs split: {pk}")


def scene_arguments(ap: argparse.ArgumentParser, seeds: int) -> None:
    """The options that say which simulated scenes are measured (this script's and bench_sam_auto's)."""
    ap.add_argument("--tasks", default=TASKS)
    ap.add_argument("--seeds", type=int, default=seeds)
    ap.add_argument("--env", default="sim", help="an env preset of conf/env (sim, sim_hard, sim_miscalibrated, sim_clutter)")
    ap.add_argument("--touching", action="store_true", help="place two pairs of objects in contact")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    scene_arguments(ap, seeds=25)
    ap.add_argument("--hd", action="store_true", help="one 1280x720 camera instead of the preset's views")
    ap.add_argument("--out", default=None, help="folder for trials.jsonl and summary.json")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="a detector option (a field of GeometricDetectorConfig), e.g. --set crease_split=true; repeatable")
    args = ap.parse_args(argv)

    from fgs_detectors.geometric import GeometricDetector
    from fgs_sim.env import SimEnv

    robot = _yaml(ROOT / "conf" / "robot" / "ur5e.yaml")
    import yaml

    options = {}
    for item in args.set:
        key, sep, value = item.partition("=")
        if not sep:
            ap.error(f"--set takes KEY=VALUE, got {item!r}")
        options[key.strip()] = yaml.safe_load(value)
    detector = GeometricDetector(**options)
    out = Path(args.out) if args.out else None
    if out:
        out.mkdir(parents=True, exist_ok=True)
    records: dict[str, list[dict]] = {}
    for task in args.tasks.split(","):
        env = SimEnv(task=_yaml(ROOT / "conf" / "task" / f"{task}.yaml"), robot=robot, **env_options(args.env, args.touching, args.hd))
        try:
            for seed in range(args.seeds):
                obs = env.reset(seed)
                if seed == 0:
                    detector.segment(obs)  # warm-up: imports
                rec = {"task": task, "seed": seed, **evaluate_trial(env, detector, obs)}
                records.setdefault(task, []).append(rec)
                if out:
                    with open(out / "trials.jsonl", "a") as f:
                        f.write(json.dumps(rec) + "\n")
                if "objects" in rec:
                    if rec["objects_once"] < rec["objects"] or rec["extras"] or any(not p["split"] for p in rec["pairs"]):
                        unsplit = [f"{p['kind']} {'+'.join(p['pair'])}" for p in rec["pairs"] if not p["split"]]
                        print(f"  {task} seed {seed}: {rec['objects_once']}/{rec['objects']} once; missed {rec['objects_missed']}, "
                              f"split {rec['objects_split']}, extras {rec['extras']}, pairs not split {unsplit}")
                elif not rec["exact"] or any(not t["split"] for t in rec["touching"]):
                    print(f"  {task} seed {seed}: found {rec['found']}, extras {rec['extras']}, touching {rec['touching']}")
        finally:
            env.close()
        s = summarize(records[task])
        print(f"{task}: exactly once {s['exact']}/{s['trials']}; IoU mean {s['iou_mean']} min {s['iou_min']}; "
              f"touching split {s['touching_split']}/{s['touching_pairs']}; extras {s['extras']}; "
              f"segmentation {s['seconds_median']} s median, {s['seconds_max']} s max")
        if "objects" in s:
            print(f"{task}: {objects_line(s)}")
    summary = {"env": args.env, "touching": args.touching, "hd": args.hd, "options": options, "tasks": {t: summarize(r) for t, r in records.items()},
               "all": summarize([r for rs in records.values() for r in rs])}
    a = summary["all"]
    print(f"all: exactly once {a['exact']}/{a['trials']} ({a['exact_rate']:.1%}); IoU mean {a['iou_mean']}; "
          f"touching split {a['touching_split']}/{a['touching_pairs']}; segmentation {a['seconds_median']} s median")
    if "objects" in a:
        print(f"all: {objects_line(a)}")
    if out:
        (out / "summary.json").write_text(json.dumps(summary, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
