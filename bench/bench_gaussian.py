"""Benchmark of the Gaussian representation: quality and speed.

    python bench/bench_gaussian.py                       # simulator tasks, 3 seeds each
    python bench/bench_gaussian.py --seeds 5 --tasks apple_to_bowl
    python bench/bench_gaussian.py --synthetic           # no simulator: synthetic tabletop
    python bench/bench_gaussian.py --raster-only         # rasterizer timings only
    python bench/bench_gaussian.py --seeds 25 --depth yes --no-raster   # the 25-seed IoU
    python bench/bench_gaussian.py --seeds 1 --tasks apple_to_bowl --depth yes --no-raster --startup 3
                                                         # the default episode's fit, and fgs run's start-up

Measures, per task and seed, with and without depth supervision: PSNR of the re-rendered input
views, median |rendered - true| depth on the objects' pixels (true depth and masks from a
noise-free twin of the simulator with the same seed), the surface IoU within 1 cm of every
object (task objects and distractors; ``fgs_pointcloud.evaluation.surface_iou``, the measure
``bench/bench_pointcloud.py`` reports) and, for comparison, the IoU of their occupied 1 cm
voxels (which penalises a sparser sampling of the same surface), fit time and the render time of one view; then the
rasterizer's time per call against the number of Gaussians and pixels; with ``--startup N``,
the time ``fgs run task=apple_to_bowl seed=0`` takes from its start to its first stage, over N
fresh processes (``bench/bench_startup.py``). Prints a markdown report, with the figures
measured at commit d38a8fd beside them, and writes it (and the raw records as JSON) with
``--out``. Times on a machine shared with other work are upper bounds; the load average is
in the report.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]

# Measured at commit d38a8fd on a 2-core machine (fgs run task=apple_to_bowl seed=0): the
# representation took 12.8 s of a 15.4 s episode, and the run started its first stage about
# 10 s after it was launched (imports and building the components).
REFERENCE = {"commit": "d38a8fd", "representation_s": 12.8, "episode_s": 15.4, "startup_s": 10.0}


def _load_yaml(path):
    import yaml

    with open(path) as fh:
        return yaml.safe_load(fh)


def rasterizer_timings(counts=(10000, 30000, 60000), sizes=((160, 120), (320, 240), (640, 480)), reps=10):
    """ms per forward and per forward+backward of one view of a synthetic tabletop."""
    import torch

    from fgs_gaussian import _ext
    from fgs_gaussian.rasterizer import CPURasterizer, PinholeView

    _ext.load().retain_freed_memory()
    torch.set_flush_denormal(True)
    rows = []
    for n in counts:
        g = torch.Generator().manual_seed(0)
        means = torch.cat([torch.rand(n, 2, generator=g) * 0.6 - 0.3, torch.rand(n, 1, generator=g) * 0.05], 1)
        quats = torch.nn.functional.normalize(torch.randn(n, 4, generator=g), dim=-1)
        # density-matched footprint: the table area is covered about three times over
        s = float(np.sqrt(0.36 * 3 / n / np.pi))
        scales = torch.full((n, 3), s)
        op = torch.full((n,), 0.7)
        vals = torch.rand(n, 3, generator=g)
        for w, h in sizes:
            T = np.eye(4)
            T[:3, :3] = np.diag([1, -1, -1])
            T[:3, 3] = [0, 0, 0.7]
            f = 0.5 * w / np.tan(np.radians(30))
            cam = PinholeView(np.linalg.inv(T), f, f, (w - 1) / 2, (h - 1) / 2, w, h)
            r = CPURasterizer()
            params = [t.clone().requires_grad_(True) for t in (means, quats, scales, op, vals)]
            fwd, both = [], []
            for i in range(reps + 2):
                t0 = time.perf_counter()
                with torch.no_grad():
                    r.render(*params, cam)
                t1 = time.perf_counter()
                v, d, a = r.render(*params, cam)
                (v.sum() + d.sum()).backward()
                t2 = time.perf_counter()
                if i >= 2:
                    fwd.append(t1 - t0)
                    both.append(t2 - t1)
            rows.append({"gaussians": n, "width": w, "height": h, "forward_ms": 1e3 * statistics.median(fwd),
                         "forward_backward_ms": 1e3 * statistics.median(both), "tile_entries": r.stats()[1]})
            print(f"  raster N={n:6d} {w}x{h}: fwd {rows[-1]['forward_ms']:.1f} ms, fwd+bwd {rows[-1]['forward_backward_ms']:.1f} ms",
                  flush=True)
    return rows


def _peak_rss_gb() -> float:
    """The process's peak resident memory so far (GB; Linux reports ru_maxrss in KiB)."""
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20


def _voxels(points, voxel=0.01):
    return {tuple(v) for v in np.floor(np.asarray(points) / voxel).astype(int)}


def _true_surfaces(obs_true):
    """label -> (M,3) world points of its visible surface, from true depth and true masks."""
    out: dict[str, list] = {}
    for f in obs_true.frames:
        K, T = np.asarray(f.camera.K), np.asarray(f.camera.T_world_cam)
        for d in f.detections:
            m = d.mask & np.isfinite(f.depth) & (f.depth > 0)
            vv, uu = np.nonzero(m)
            z = f.depth[vv, uu]
            pc = np.stack([(uu - K[0, 2]) / K[0, 0] * z, (vv - K[1, 2]) / K[1, 1] * z, z], axis=1)
            out.setdefault(d.label, []).append(pc @ T[:3, :3].T + T[:3, 3])
    return {k: np.concatenate(v) for k, v in out.items()}


def evaluate(scene, obs, obs_true, labels, twin=None):
    """Quality figures of ``scene``; ``twin`` (the noise-free SimEnv after its reset) gives
    each simulated object's true surface, else the true masks of ``obs_true`` do (per label)."""
    from fgs_gaussian.synthetic import depth_error_on_objects, psnr

    surface, voxel = {}, {}
    if twin is not None:
        from fgs_pointcloud.evaluation import object_ious, true_surfaces

        surface = {k: v[0] for k, v in object_ious(scene, twin).items()}
        names = {n: o.label for n, o in twin._objects.items()}
        truth = {names[k]: v for k, v in true_surfaces(twin).items()}
    else:
        from fgs_pointcloud.evaluation import surface_iou

        truth = {k: v for k, v in _true_surfaces(obs_true).items() if k in labels}
        for lab, pts in truth.items():
            objs = [o for o in scene.objects if o.label == lab]
            surface[lab] = surface_iou(np.asarray(objs[0].points), pts)[0] if len(objs) == 1 else 0.0
    for lab, pts in truth.items():
        tv = _voxels(pts)
        voxel[lab] = max([len(_voxels(o.points) & tv) / max(1, len(_voxels(o.points) | tv)) for o in scene.objects if o.label == lab],
                         default=0.0)
    cam = obs.frames[0].camera
    times = []
    for _ in range(5):
        t0 = time.perf_counter()
        scene.render(cam)
        times.append(time.perf_counter() - t0)
    return {"psnr_db": psnr(scene, obs), "depth_err_mm": 1e3 * depth_error_on_objects(scene, obs_true, missed_m=0.1), "iou": surface,
            "voxel_iou": voxel, "render_s": statistics.median(times)}


def sim_cases(tasks, seeds, num_cameras, size=None):
    from fgs_sim.env import SimEnv

    extra = {} if size is None else {"image_width": size[0], "image_height": size[1]}

    robot = _load_yaml(ROOT / "conf" / "robot" / "ur5e.yaml")
    for task in tasks:
        tdict = _load_yaml(ROOT / "conf" / "task" / f"{task}.yaml")
        labels = [o.get("label", k) for k, o in tdict["objects"].items() if o.get("role") in ("manipulated", "reference")]
        env = SimEnv(task=tdict, robot=robot, num_cameras=num_cameras, **extra)
        twin = SimEnv(task=tdict, robot=robot, num_cameras=num_cameras, depth_noise=False, detection_noise=False, **extra)
        for seed in seeds:
            yield task, seed, env.reset(seed), twin.reset(seed), labels, twin
        env.close()
        twin.close()


def synthetic_cases(seeds):
    from fgs_gaussian import synthetic

    for seed in seeds:
        gt = synthetic.make_scene(seed=seed)
        obs = synthetic.render_observation(gt, depth_noise=0.002, seed=seed)
        truth = synthetic.render_observation(gt)
        yield "synthetic", seed, obs, truth, ["apple", "bowl"], None


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--tasks", nargs="+", default=["apple_to_bowl", "cutter_to_box", "sponge_to_tray"])
    ap.add_argument("--seeds", type=int, default=3, help="seeds 0..N-1 per task")
    ap.add_argument("--cameras", type=int, default=4)
    ap.add_argument("--size", default=None, metavar="WxH", help="simulated image size (default: env=sim's 320x240), e.g. 1280x720")
    ap.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE", help="GaussianConfig options, e.g. fit_pixels=0")
    ap.add_argument("--synthetic", action="store_true", help="use the synthetic tabletop instead of the simulator")
    ap.add_argument("--raster-only", action="store_true")
    ap.add_argument("--no-raster", action="store_true")
    ap.add_argument("--iterations", type=int, default=None, help="override GaussianConfig.iterations")
    ap.add_argument("--depth", default="both", choices=["both", "yes", "no"], help="with depth supervision, without, or both")
    ap.add_argument("--text-encoder", default="minilm", choices=["minilm", "hash"])
    ap.add_argument("--startup", type=int, default=0, metavar="N",
                    help="also time fgs run's start-up (to its first stage) over N fresh processes")
    ap.add_argument("--out", default=None, help="write report.md and records.json into this folder")
    args = ap.parse_args(argv)

    import torch

    from fgs_gaussian.representation import GaussianRepresentation

    records = []
    if not args.raster_only:
        from fgs_features.sim_detector import SimDetectorFeatures

        fx = SimDetectorFeatures(text_encoder=args.text_encoder)
        size = None if not args.size else tuple(int(v) for v in args.size.lower().split("x"))
        cases = synthetic_cases(range(args.seeds)) if args.synthetic else sim_cases(args.tasks, range(args.seeds), args.cameras, size)
        import yaml

        options = {k: yaml.safe_load(v) for k, v in (kv.split("=", 1) for kv in args.set)}
        modes = {"both": (True, False), "yes": (True,), "no": (False,)}[args.depth]
        for task, seed, obs, obs_true, labels, twin in cases:
            feats = [fx.extract(f) for f in obs.frames]
            for depth_sup in modes:
                kw = {"depth_supervision": depth_sup, **options}
                if args.iterations is not None:
                    kw["iterations"] = args.iterations
                rep = GaussianRepresentation(**kw)
                t0 = time.perf_counter()
                c0 = time.process_time()
                scene = rep.build(obs, feats)
                build_s, cpu_s = time.perf_counter() - t0, time.process_time() - c0
                rec = {"task": task, "seed": seed, "depth_supervision": depth_sup, "views": len(obs.frames),
                       "width": obs.frames[0].camera.width, "height": obs.frames[0].camera.height,
                       "build_s": build_s, "build_cpu_s": cpu_s, "fit_s": rep.last_model.info["fit_s"],
                       "features_s": rep.last_model.info["features_s"], "gaussians": len(scene.model),
                       "objects": [o.id for o in scene.objects], "fit_scale": rep.last_model.info.get("fit_scale"),
                       "budget": rep.last_model.info.get("budget"), "peak_rss_gb": _peak_rss_gb()}
                rec.update(evaluate(scene, obs, obs_true, labels, twin))
                records.append(rec)
                print(f"  {task} seed {seed} depth={depth_sup}: {rec['gaussians']} Gaussians (scale {rec['fit_scale']}, {rec['budget']}), "
                      f"peak RSS {rec['peak_rss_gb']:.2f} GB, PSNR {rec['psnr_db']:.1f} dB, depth err {rec['depth_err_mm']:.1f} mm, "
                      f"IoU { {k: round(v, 3) for k, v in rec['iou'].items()} }, build {build_s:.1f} s (cpu {cpu_s:.1f} s), render {rec['render_s']:.3f} s", flush=True)
    raster = [] if args.no_raster else rasterizer_timings()
    startup = []
    if args.startup > 0:
        sys.path.insert(0, str(Path(__file__).resolve().parent))
        from bench_startup import run_once

        for _ in range(args.startup):
            startup.append(run_once(["task=apple_to_bowl", "seed=0"], first_stage_only=True))
            print(f"  start-up: {startup[-1]['startup_s']:.2f} s (cpu {startup[-1]['startup_cpu_s']:.2f} s); heavy modules by then: "
                  f"{', '.join(startup[-1]['heavy_loaded_before_first_stage']) or 'none'}", flush=True)

    lines = ["# Gaussian representation benchmark", "",
             f"Command: `python bench/bench_gaussian.py {' '.join(argv if argv is not None else sys.argv[1:])}`",
             f"Machine: {os.cpu_count()} CPUs, torch {torch.__version__}, {torch.get_num_threads()} threads, "
             f"load average {' '.join(f'{v:.2f}' for v in os.getloadavg())} at the end", "",
             f"At commit {REFERENCE['commit']} (2 cores): the representation took {REFERENCE['representation_s']} s of a "
             f"{REFERENCE['episode_s']} s episode (fgs run task=apple_to_bowl seed=0), the run reached its first stage "
             f"about {REFERENCE['startup_s']:.0f} s after it was started.", ""]
    if records:
        lines += ["| task | depth | PSNR (dB) | depth err. objects (mm, median) | surface IoU (mean) | surface IoU (min) "
                  "| voxel IoU (mean) | fit (s) | build (s) | render (s) |",
                  "|---|---|---|---|---|---|---|---|---|---|"]
        groups: dict = {}
        for r in records:
            groups.setdefault((r["task"], r["depth_supervision"]), []).append(r)
        for (task, ds), rs in groups.items():
            ious = [v for r in rs for v in r["iou"].values()]
            vox = [v for r in rs for v in r["voxel_iou"].values()]
            lines.append(
                f"| {task} | {'yes' if ds else 'no'} | {statistics.median(r['psnr_db'] for r in rs):.1f} "
                f"| {statistics.median(r['depth_err_mm'] for r in rs):.1f} | {np.mean(ious) if ious else float('nan'):.3f} "
                f"| {min(ious) if ious else float('nan'):.2f} | {np.mean(vox) if vox else float('nan'):.2f} "
                f"| {statistics.median(r['fit_s'] for r in rs):.1f} | {statistics.median(r['build_s'] for r in rs):.1f} "
                f"| {statistics.median(r['render_s'] for r in rs):.3f} |")
        lines += ["", f"{len(records)} fits, medians over seeds; {records[0]['views']} views of {records[0]['width']}x{records[0]['height']}.", ""]
    if startup:
        lines += [f"Start-up of fgs run task=apple_to_bowl seed=0 (process start to the first stage), median of {len(startup)}: "
                  f"{statistics.median(r['startup_s'] for r in startup):.2f} s wall, "
                  f"{statistics.median(r['startup_cpu_s'] for r in startup):.2f} s cpu "
                  f"(at {REFERENCE['commit']}: about {REFERENCE['startup_s']:.0f} s); heavy modules imported by then: "
                  f"{', '.join(startup[0]['heavy_loaded_before_first_stage']) or 'none'}.", ""]
    if raster:
        lines += ["| Gaussians | image | forward (ms) | forward+backward (ms) | tile entries |", "|---|---|---|---|---|"]
        for r in raster:
            lines.append(f"| {r['gaussians']} | {r['width']}x{r['height']} | {r['forward_ms']:.1f} | {r['forward_backward_ms']:.1f} | {r['tile_entries']} |")
    report = "\n".join(lines) + "\n"
    print(report)
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        (out / "report.md").write_text(report)
        (out / "records.json").write_text(json.dumps({"fits": records, "raster": raster, "startup": startup, "reference": REFERENCE}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
