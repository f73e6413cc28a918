"""Compare two benchmark grids trial by trial: did a change keep behaviour?

    python bench/compare_grids.py multirun/bench/BEFORE multirun/bench/AFTER [--out diff.txt]

Every ``results.jsonl`` under each folder is read (a multirun's jobs, or one bench run); trials
are matched by (task, variant, seed). A trial is *identical* when success, failure reason and
selected candidate agree and the forecast error and the resting position agree within
``--tol-cm`` (default 0: to the bit as written). Prints one line per differing or unmatched
trial and a count; exit status 0 when every matched trial is identical and none is unmatched.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path


def load(folder: Path) -> dict[tuple, dict]:
    """(task, variant, seed) -> the last complete record of that trial under ``folder``."""
    out: dict[tuple, dict] = {}
    for path in sorted(folder.rglob("results.jsonl")):
        for n, line in enumerate(path.read_text().splitlines(), 1):
            try:
                rec = json.loads(line)
            except json.JSONDecodeError:
                print(f"{path}:{n}: not a complete JSON line, skipped", file=sys.stderr)
                continue
            if isinstance(rec, dict) and "seed" in rec:
                out[(str(rec.get("task")), str(rec.get("variant")), int(rec["seed"]))] = rec
    return out


def _close(a, b, tol_m: float) -> bool:
    if a is None or b is None:
        return a is None and b is None
    if isinstance(a, (list, tuple)):
        return len(a) == len(b) and all(_close(x, y, tol_m) for x, y in zip(a, b))
    return math.isclose(float(a), float(b), rel_tol=0.0, abs_tol=tol_m)


def differences(a: dict, b: dict, tol_cm: float) -> list[str]:
    """What differs between two records of one trial (empty: identical)."""
    diffs = []
    for key in ("success", "failure_reason", "selected"):
        if a.get(key) != b.get(key):
            diffs.append(f"{key} {a.get(key)!r} -> {b.get(key)!r}")
    if not _close(a.get("forecast_error_cm"), b.get("forecast_error_cm"), tol_cm):
        diffs.append(f"forecast_error_cm {a.get('forecast_error_cm')} -> {b.get('forecast_error_cm')}")
    if not _close(a.get("final_position"), b.get("final_position"), tol_cm / 100.0):
        diffs.append("final_position moved")
    return diffs


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("before", type=Path)
    ap.add_argument("after", type=Path)
    ap.add_argument("--tol-cm", type=float, default=0.0, help="tolerance on forecast error and resting position (cm)")
    ap.add_argument("--out", type=Path, default=None, help="also write the lines to this file")
    args = ap.parse_args(argv)
    before, after = load(args.before), load(args.after)
    lines, same = [], 0
    for key in sorted(set(before) | set(after)):
        if key not in before or key not in after:
            lines.append(f"UNMATCHED {key} only in {'before' if key in before else 'after'}")
            continue
        d = differences(before[key], after[key], args.tol_cm)
        if d:
            lines.append(f"DIFF {key}: " + "; ".join(d))
        else:
            same += 1
    matched = len(set(before) & set(after))
    lines.append(f"{same}/{matched} matched trials identical; {len(set(before) ^ set(after))} unmatched; "
                 f"successes before {sum(bool(r.get('success')) for r in before.values())}/{len(before)}, "
                 f"after {sum(bool(r.get('success')) for r in after.values())}/{len(after)}")
    print("\n".join(lines))
    if args.out:
        args.out.write_text("\n".join(lines) + "\n")
    return 0 if same == matched and not (set(before) ^ set(after)) else 1


if __name__ == "__main__":
    sys.exit(main())
