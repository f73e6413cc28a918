"""Pictures of env=sim_clutter scenes: every camera's RGB and depth, as PNG files.

    python bench/render_clutter.py --task apple_to_bowl --seeds 0,1 --out clutter_views
    python bench/render_clutter.py --figure docs/img/sim_clutter.png   # the docs' figure (seed 0)

Per seed and camera ``<task>_<seed>_<cam>_rgb.png`` and ``..._depth.png`` (depth in grey,
near bright, missing black), and the designed pairs printed as ``obs.metadata["pairs"]`` holds
them. ``--figure`` writes one image instead: the first three cameras' RGB over their depth,
each view at half size.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def _yaml(path: Path) -> dict:
    import yaml

    return yaml.safe_load(path.read_text())


def depth_image(depth: np.ndarray, near: float = 0.4, far: float = 2.6) -> np.ndarray:
    """(H,W) metres -> (H,W,3) uint8: near bright, far dark, missing black."""
    d = np.asarray(depth, float)
    g = np.where(d > 0, 40 + 215 * np.clip((far - d) / (far - near), 0, 1), 0)
    return np.repeat(g[..., None], 3, axis=2).astype(np.uint8)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--task", default="apple_to_bowl")
    ap.add_argument("--seeds", default="0")
    ap.add_argument("--out", default="clutter_views")
    ap.add_argument("--figure", default=None, help="write one figure (RGB over depth, half size) to this PNG instead")
    args = ap.parse_args(argv)

    from PIL import Image

    from fgs_sim.env import SimEnv

    node = {k: v for k, v in _yaml(ROOT / "conf" / "env" / "sim_clutter.yaml").items() if k != "defaults"}
    env = SimEnv(task=_yaml(ROOT / "conf" / "task" / f"{args.task}.yaml"), robot=_yaml(ROOT / "conf" / "robot" / "ur5e.yaml"), **node)
    try:
        seeds = [int(s) for s in args.seeds.split(",")]
        if args.figure:
            obs = env.reset(seeds[0])
            tiles = []
            for f in obs.frames[:3]:
                rgb = Image.fromarray(f.rgb).resize((f.rgb.shape[1] // 2, f.rgb.shape[0] // 2), Image.BILINEAR)
                dep = Image.fromarray(depth_image(f.depth)).resize(rgb.size, Image.NEAREST)
                tiles.append((rgb, dep))
            w, h = tiles[0][0].size
            fig = Image.new("RGB", (w * len(tiles), 2 * h))
            for i, (rgb, dep) in enumerate(tiles):
                fig.paste(rgb, (i * w, 0))
                fig.paste(dep, (i * w, h))
            Path(args.figure).parent.mkdir(parents=True, exist_ok=True)
            fig.save(args.figure, optimize=True)
            print(f"wrote {args.figure} ({Path(args.figure).stat().st_size // 1024} KB)")
            return 0
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        for seed in seeds:
            obs = env.reset(seed)
            md = obs.metadata
            print(f"{args.task} seed {seed}: {len(md['labels'])} objects; clutter {', '.join(md['clutter'])}")
            for r in md["pairs"]:
                print(f"  {r['kind']:<11} {' + '.join(r['pair']):<32} gap {r['gap_m']} m{'' if r['holds'] else ' (did not hold)'}")
            for f in obs.frames:
                stem = out / f"{args.task}_{seed}_{f.camera.name}"
                Image.fromarray(f.rgb).save(f"{stem}_rgb.png")
                Image.fromarray(depth_image(f.depth)).save(f"{stem}_depth.png")
        print(f"wrote {out}/")
    finally:
        env.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
