"""The multi-goal grid (docs/sequences.md): per task and variant, trials where every goal held,
goals met of all goals, steps replanned, buffer moves and failure reasons, from ``results.jsonl``.

    python bench/sequences_grid.py multirun/sequences [more folders...]
"""

from __future__ import annotations

import json
import sys
from collections import defaultdict
from pathlib import Path


def rows(folders: list[str]) -> dict[tuple[str, str], list[dict]]:
    out: dict[tuple[str, str], dict[int, dict]] = defaultdict(dict)
    for folder in folders:
        for path in sorted(Path(folder).rglob("results.jsonl")):
            for line in path.read_text().splitlines():
                try:
                    r = json.loads(line)
                except json.JSONDecodeError:
                    continue
                out[(str(r.get("task")), str(r.get("variant")))].setdefault(int(r["seed"]), r)
    return {k: [v[s] for s in sorted(v)] for k, v in out.items()}


def summary(records: list[dict]) -> dict:
    met = total = replans = buffers = steps = 0
    reasons: dict[str, int] = defaultdict(int)
    errs = []
    for r in records:
        seq = r.get("sequence") or {}
        goals = seq.get("goals") or []
        met += sum(1 for g in goals if g.get("met"))
        total += len(goals) or len((seq.get("plan") or {}).get("goals") or [])
        replans += int(seq.get("replanned") or 0)
        steps += int(seq.get("steps_run") or 0)
        buffers += sum(1 for s in seq.get("steps") or [] if s.get("goal") is None)
        errs += [s["true_forecast_error_cm"] for s in seq.get("steps") or [] if s.get("true_forecast_error_cm") is not None]
        if not r.get("success"):
            reasons[r.get("failure_reason") or "unknown"] += 1
    return {"trials": len(records), "successes": sum(1 for r in records if r.get("success")), "goals_met": met, "goals": total,
            "steps": steps, "replanned": replans, "buffer_moves": buffers,
            "step_forecast_error_cm_median": sorted(errs)[len(errs) // 2] if errs else None, "failures": dict(reasons),
            "seeds": [r["seed"] for r in records]}


def main(argv: list[str]) -> int:
    if not argv:
        print(__doc__)
        return 2
    print("| task | variant | all goals met | goals met | steps (buffer moves) | replanned | median step forecast error (cm) | failures |")
    print("|---|---|---|---|---|---|---|---|")
    for (task, variant), recs in sorted(rows(argv).items()):
        s = summary(recs)
        fe = "-" if s["step_forecast_error_cm_median"] is None else f"{s['step_forecast_error_cm_median']:.2f}"
        fails = ", ".join(f"{k} {v}" for k, v in sorted(s["failures"].items())) or "-"
        print(f"| `{task}` | {variant} | {s['successes']}/{s['trials']} | {s['goals_met']}/{s['goals']} | {s['steps']} ({s['buffer_moves']}) | "
              f"{s['replanned']} | {fe} | {fails} |")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
