"""Split the forecast error of benchmark trials into its vertical and horizontal parts.

    python bench/forecast_error_split.py multirun/table1

For every ``results.jsonl`` below the given directories (one per ``fgs bench`` job), over the
trials whose object was picked: the mean and standard deviation of the vertical error (mm,
where the object came to rest minus where the executed candidate put it; negative = below the
forecast) and the mean and largest horizontal error (mm). The forecast position is the
candidate's transform applied to the object's true initial position, as for
``forecast_error_cm``.
"""

from __future__ import annotations

import argparse
import glob
import os
import sys

import numpy as np

from fgs_core.app.bench import read_results


def split(records: list[dict]) -> dict | None:
    """Vertical and horizontal forecast errors (mm) of ``records`` (``results.jsonl`` lines)."""
    dz, dxy = [], []
    for r in records:
        d = r.get("outcome_details") or {}
        if r.get("forecast_error_cm") is None or r.get("selected") is None or r.get("failure_reason") == "grasp_failed":
            continue
        cand = next((c for c in r["candidates"] if c["index"] == r["selected"]), None)
        obj = d.get("object")
        if cand is None or obj not in d.get("initial_poses", {}) or obj not in d.get("final_poses", {}):
            continue
        T = np.asarray(cand["transform"], dtype=float)
        p0 = np.asarray(d["initial_poses"][obj]["position"], dtype=float)
        pf = np.asarray(d["final_poses"][obj]["position"], dtype=float)
        e = 1e3 * (pf - (T[:3, :3] @ p0 + T[:3, 3]))
        dz.append(e[2])
        dxy.append(float(np.hypot(e[0], e[1])))
    if not dz:
        return None
    return {"trials": len(dz), "vertical_mm_mean": float(np.mean(dz)), "vertical_mm_std": float(np.std(dz)),
            "horizontal_mm_mean": float(np.mean(dxy)), "horizontal_mm_max": float(np.max(dxy))}


def _job_order(path: str) -> list:
    """Sort key: multirun job folders 0, 1, ..., 10 in numeric order."""
    return [int(x) if x.isdigit() else x for x in path.split(os.sep)]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("dirs", nargs="+", help="fgs bench job or multirun directories")
    args = ap.parse_args(argv)
    paths = sorted((p for d in args.dirs for p in glob.glob(os.path.join(d, "**", "results.jsonl"), recursive=True)), key=_job_order)
    if not paths:
        print(f"no results.jsonl under {', '.join(args.dirs)}: run fgs bench first", file=sys.stderr)
        return 1
    print("| job | task / variant | trials | vertical (mm, mean) | vertical (mm, std) | horizontal (mm, mean) | horizontal (mm, max) |")
    print("|---|---|---|---|---|---|---|")
    for p in paths:
        records = read_results(p)
        s = split(records)
        if s is None or not records:
            continue
        name = f"{records[0].get('task')} / {records[0].get('variant')}"
        print(f"| {os.path.dirname(p)} | {name} | {s['trials']} | {s['vertical_mm_mean']:.2f} | {s['vertical_mm_std']:.2f} "
              f"| {s['horizontal_mm_mean']:.2f} | {s['horizontal_mm_max']:.2f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
