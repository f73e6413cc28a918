"""How far from the reference the table placements of a benchmark ended: the true clearances.

    python bench/relation_gaps.py multirun/relations_suite [--csv gaps.csv]

For every trial of a ``results.jsonl`` below the given folders whose task relation rests
beside its reference (``near``, ``next_to``, ``left_of``, ``right_of``, ``in_front_of``,
``behind``, ``away_from``), the simulator's true hulls (``conf/task/<task>.yaml``, built by
``fgs_sim``) are put at the recorded final poses and measured as the success tests measure
them: the footprints' clearance (``fgs_core.geometry.placement.footprint_clearance``) and, for the
directional kinds, the clearance along the direction and the sideways offset
(``fgs_core.geometry.placement.directional_offsets``). Prints one table row per task (cm: mean, min,
max, and every trial's value) and the forecast error of those trials.
"""

from __future__ import annotations

import argparse
import glob
import os
import sys

import numpy as np
import yaml

from fgs_core.app.bench import read_results

CONF = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "conf")
DIRECTIONS = {"left_of": "left", "right_of": "right", "in_front_of": "front", "behind": "back"}
BESIDE = {"near", "next_to", "away_from", *DIRECTIONS}


def _load(*parts: str) -> dict:
    with open(os.path.join(CONF, *parts), encoding="utf-8") as f:
        return yaml.safe_load(f)


_HULLS: dict[str, dict] = {}


def true_hulls(task: str) -> dict[str, np.ndarray]:
    """Object name -> its true convex hull's vertices in its own frame (the simulator's)."""
    if task not in _HULLS:
        from fgs_sim.env import SimEnv

        with SimEnv(task=_load("task", f"{task}.yaml"), robot=_load("robot", "ur5e.yaml")) as env:
            _HULLS[task] = {n: np.asarray(o.geom.hull, float) for n, o in env._objects.items()}
    return _HULLS[task]


def _pose(rec: dict) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    w, x, y, z = rec["quat_wxyz"]
    T = np.eye(4)
    T[:3, :3] = Rotation.from_quat([x, y, z, w]).as_matrix()
    T[:3, 3] = rec["position"]
    return T


def measure(record: dict) -> dict | None:
    """The true clearance (m) of one trial's final state, with the directional offsets; None
    for a trial that is not a table placement or was never placed."""
    from fgs_core.geometry.placement import directional_offsets, footprint_clearance
    from fgs_core.geometry.polygons import convex_hull_2d
    from fgs_core.relations import direction_of

    d = record.get("outcome_details") or {}
    kind = d.get("relation")
    if kind not in BESIDE or not d.get("final_poses") or d.get("object") not in (d.get("attached_objects") or []):
        return None
    hulls = true_hulls(str(record["task"]))
    world = {}
    for name in (d["object"], d["reference"]):
        T = _pose(d["final_poses"][name])
        world[name] = convex_hull_2d((hulls[name] @ T[:3, :3].T + T[:3, 3])[:, :2])
    a, b = world[d["object"]], world[d["reference"]]
    out = {"task": record["task"], "seed": record["seed"], "kind": kind, "success": bool(record.get("success")),
           "gap": float(footprint_clearance(a[None], b)[0]), "forecast_error_cm": record.get("forecast_error_cm")}
    if kind in DIRECTIONS:
        a_dir = direction_of(DIRECTIONS[kind], np.array([1.0, 0.0]), np.array([0.0, 1.0]))  # robot frame = world, base yaw 0
        g, lateral, half_width = (float(np.asarray(x).ravel()[0]) for x in directional_offsets(a[None], b, a_dir))
        out.update(gap_along=g, lateral=lateral, half_width=half_width)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("dirs", nargs="+", help="fgs bench job or multirun folders")
    ap.add_argument("--csv", help="also write every trial's figures here")
    args = ap.parse_args(argv)
    paths = sorted(p for d in args.dirs for p in glob.glob(os.path.join(d, "**", "results.jsonl"), recursive=True))
    if not paths:
        print(f"no results.jsonl under {', '.join(args.dirs)}: run fgs bench first", file=sys.stderr)
        return 1
    rows = [m for p in paths for m in map(measure, read_results(p)) if m is not None]
    by_task: dict[str, list[dict]] = {}
    for m in rows:
        by_task.setdefault(m["task"], []).append(m)
    print("| task (kind) | trials | success | clearance (cm): mean [min, max] | along the direction (cm) | sideways (cm) | every trial's clearance (cm) | forecast error (cm, mean) |")
    print("|---|---|---|---|---|---|---|---|")
    for task, ms in sorted(by_task.items()):
        ms = sorted(ms, key=lambda m: m["seed"])
        g = 100 * np.array([m["gap_along"] if "gap_along" in m else m["gap"] for m in ms])
        side = "" if "lateral" not in ms[0] else f"{100 * np.mean([m['lateral'] for m in ms]):.1f} [{100 * np.max([m['lateral'] for m in ms]):.1f} max]"
        along = "" if "gap_along" not in ms[0] else f"{g.mean():.1f} [{g.min():.1f}, {g.max():.1f}]"
        c = 100 * np.array([m["gap"] for m in ms])
        fe = [m["forecast_error_cm"] for m in ms if m["forecast_error_cm"] is not None]
        print(f"| {task} ({ms[0]['kind']}) | {len(ms)} | {sum(m['success'] for m in ms)} | {c.mean():.1f} [{c.min():.1f}, {c.max():.1f}] | {along} | {side} "
              f"| {', '.join(f'{v:.1f}' for v in g)} | {np.mean(fe) if fe else float('nan'):.2f} |")
    fe = [m["forecast_error_cm"] for m in rows if m["forecast_error_cm"] is not None]
    print(f"\n{len(rows)} table placements; forecast error {np.mean(fe):.3f} cm mean, {np.max(fe):.3f} cm max")
    if args.csv:
        import csv

        keys = ["task", "seed", "kind", "success", "gap", "gap_along", "lateral", "half_width", "forecast_error_cm"]
        with open(args.csv, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=keys)
            w.writeheader()
            for m in rows:
                w.writerow({k: m.get(k) for k in keys})
    return 0


if __name__ == "__main__":
    sys.exit(main())
