"""``fgs report``: the paper's Table I layout from the summaries of a multirun.

Tasks are column groups, variants columns, and the five metric rows of the paper follow. The
paper's own numbers (real UR5, 25 trials) are printed beside ours (simulation), labelled.
Summaries that share a variant (a sweep over ``env=...`` or ``sampler=...`` without an
experiment) are told apart by the overrides of their jobs that differ, as ``auto
[env=sim_miscalibrated]``; none is dropped.
"""

from __future__ import annotations

import csv
import glob
import json
import os
from typing import Any

TASK_ORDER = ["cutter_to_box", "apple_to_bowl", "sponge_to_tray"]
TASK_TITLES = {"cutter_to_box": "Cutter to Box", "apple_to_bowl": "Apple to Bowl", "sponge_to_tray": "Sponge to Tray"}

# Table I of the paper (real robot, 25 trials each). None = not reported ("—").
PAPER_TABLE_I: dict[str, dict[str, dict[str, Any]]] = {
    "cutter_to_box": {
        "no_depth": {"successes": 0, "max_consecutive": 0, "mean_consecutive": 0.0, "position_error_cm_mean": None, "position_error_cm_std": None},
        "auto": {"successes": 21, "max_consecutive": 8, "mean_consecutive": 6.4, "position_error_cm_mean": 1.8, "position_error_cm_std": 0.7},
        "human": {"successes": 23, "max_consecutive": 11, "mean_consecutive": 9.6, "position_error_cm_mean": 1.5, "position_error_cm_std": 0.6},
        "rekep": {"successes": 15, "max_consecutive": 6, "mean_consecutive": 4.2, "position_error_cm_mean": None, "position_error_cm_std": None},
    },
    "apple_to_bowl": {
        "no_depth": {"successes": 3, "max_consecutive": 2, "mean_consecutive": 0.5, "position_error_cm_mean": 6.1, "position_error_cm_std": 2.5},
        "auto": {"successes": 23, "max_consecutive": 11, "mean_consecutive": 9.3, "position_error_cm_mean": 5.6, "position_error_cm_std": 2.1},
        "human": {"successes": 24, "max_consecutive": 13, "mean_consecutive": 11.8, "position_error_cm_mean": 5.0, "position_error_cm_std": 1.8},
        "rekep": {"successes": 19, "max_consecutive": 7, "mean_consecutive": 6.5, "position_error_cm_mean": None, "position_error_cm_std": None},
    },
    "sponge_to_tray": {
        "no_depth": {"successes": 0, "max_consecutive": 0, "mean_consecutive": 0.0, "position_error_cm_mean": None, "position_error_cm_std": None},
        "auto": {"successes": 16, "max_consecutive": 6, "mean_consecutive": 5.3, "position_error_cm_mean": 3.8, "position_error_cm_std": 1.3},
        "human": {"successes": 19, "max_consecutive": 7, "mean_consecutive": 7.6, "position_error_cm_mean": 3.3, "position_error_cm_std": 1.1},
        "rekep": {"successes": 10, "max_consecutive": 4, "mean_consecutive": 3.9, "position_error_cm_mean": None, "position_error_cm_std": None},
    },
}
PAPER_TRIALS = 25

ROWS = [
    ("Max Consecutive", "max_consecutive", 0),
    ("Mean Consecutive", "mean_consecutive", 1),
    ("Successful Place Rate", "rate", None),
    ("Mean Position Error (cm)", "position_error_cm_mean", 2),
    ("Std Position Error (cm)", "position_error_cm_std", 2),
]


# overrides that name the job's place in the grid, not its pipeline
_NOT_A_VARIANT = ("task=", "trials=", "first_seed=", "save_scene=", "save_images=", "hydra.", "hydra/")


def _overrides(summary_path: str) -> list[str]:
    """The job's command-line overrides, from Hydra's ``.hydra/overrides.yaml`` beside the
    summary (or a copied ``overrides.yaml``); [] when neither is there."""
    import yaml

    d = os.path.dirname(summary_path)
    for p in (os.path.join(d, ".hydra", "overrides.yaml"), os.path.join(d, "overrides.yaml")):
        if os.path.isfile(p):
            with open(p) as f:
                return [str(o) for o in (yaml.safe_load(f) or [])]
    return []


def label_columns(summaries: list[dict]) -> None:
    """Set each summary's ``_label``: its variant, followed by the overrides that tell it apart
    from other summaries of the same variant; a summary still ambiguous within its task gets
    its directory's name too."""
    by_variant: dict[str, list[dict]] = {}
    for s in summaries:
        by_variant.setdefault(s["variant"], []).append(s)
    for v, group in by_variant.items():
        sets = [{o for o in s.get("_overrides", []) if not o.startswith(_NOT_A_VARIANT)} for s in group]
        common = set.intersection(*sets) if sets else set()
        for s, own in zip(group, sets):
            extra = sorted(own - common)
            s["_label"] = f"{v} [{', '.join(extra)}]" if extra else v
    seen: dict[tuple[str, str], int] = {}
    for s in summaries:
        seen[(s["task"], s["_label"])] = seen.get((s["task"], s["_label"]), 0) + 1
    for s in summaries:
        if seen[(s["task"], s["_label"])] > 1:
            s["_label"] += f" ({os.path.basename(os.path.dirname(s.get('_path', '')))})"


def _label(summary: dict) -> str:
    """The column name of a summary: ``label_columns``' label, else its variant."""
    return summary.get("_label", summary["variant"])


def find_summaries(dirs: list[str]) -> list[dict]:
    """Every summary.json under the given directories (recursively), with ``_path``,
    ``_overrides`` and ``_label`` (``label_columns``) added."""
    out = []
    for d in dirs:
        if os.path.isfile(d) and d.endswith(".json"):
            paths = [d]
        else:
            if not os.path.isdir(d):
                raise FileNotFoundError(f"{d}: no such directory")
            paths = sorted(glob.glob(os.path.join(d, "**", "summary.json"), recursive=True))
        for p in paths:
            with open(p) as f:
                s = json.load(f)
            s["_path"] = p
            s["_overrides"] = _overrides(p)
            out.append(s)
    label_columns(out)
    return out


def _cell(summary: dict | None, key: str, nd: int | None, trials: int | None = None) -> str:
    if summary is None:
        return ""
    if key == "rate":
        n = summary.get("trials", trials)
        return f"{summary['successes']}/{n}"
    v = summary.get(key)
    if v is None:
        return "—"
    return f"{v:.{nd}f}" if nd else f"{int(round(v))}"


def build_table(summaries: list[dict], with_paper: bool = True) -> tuple[list[str], list[list[str]]]:
    """Header and rows of the Table I layout; columns are (task, source, variant)."""
    tasks = [t for t in TASK_ORDER if any(s["task"] == t for s in summaries)]
    tasks += sorted({s["task"] for s in summaries} - set(tasks))
    columns: list[tuple[str, str, str, dict | None]] = []
    for t in tasks:
        mine = {_label(s): s for s in summaries if s["task"] == t}
        for v in sorted(mine):
            columns.append((t, "ours (sim)", v, mine[v]))
        if with_paper and t in PAPER_TABLE_I:
            for v, s in PAPER_TABLE_I[t].items():
                columns.append((t, "paper (real UR5)", v, {**s, "trials": PAPER_TRIALS}))
    header = ["metric"] + [f"{TASK_TITLES.get(t, t)} / {src} / {v}" for t, src, v, _ in columns]
    rows = [[title] + [_cell(s, key, nd) for _, _, _, s in columns] for title, key, nd in ROWS]
    return header, rows


def build_comparison(summaries: list[dict], against: str) -> tuple[list[str], list[list[str]]]:
    """Each column's successes against the ``against`` column's, per task and over the tasks
    both ran: the counts, the difference in success rate and Fisher's exact two-sided p-value."""
    labels = sorted({_label(s) for s in summaries})
    if against not in labels:
        raise ValueError(f"--against {against!r}: no such column; the columns are {', '.join(labels)}")
    by = {(s["task"], _label(s)): s for s in summaries}
    tasks = [t for t in TASK_ORDER if (t, against) in by] + sorted({t for t, v in by if v == against} - set(TASK_ORDER))
    header = ["column", "task", "successes", against, "difference", "Fisher p (two-sided)"]
    rows = []
    for label in labels:
        if label == against:
            continue
        pooled = [0, 0, 0, 0]
        for t in tasks:
            if (t, label) not in by:
                continue
            mine, base = by[(t, label)], by[(t, against)]
            counts = (int(mine["successes"]), int(mine["trials"]), int(base["successes"]), int(base["trials"]))
            pooled = [p + c for p, c in zip(pooled, counts)]
            rows.append(_comparison_row(label, TASK_TITLES.get(t, t), *counts))
        if pooled[1] and len([t for t in tasks if (t, label) in by]) > 1:
            rows.append(_comparison_row(label, "all tasks", *pooled))
    return header, rows


def _fisher_p(a: int, n_a: int, b: int, n_b: int) -> float:
    from scipy.stats import fisher_exact

    return float(fisher_exact([[a, n_a - a], [b, n_b - b]], alternative="two-sided")[1])


def _comparison_row(label: str, task: str, a: int, n_a: int, b: int, n_b: int) -> list[str]:
    diff = a / n_a - b / n_b
    return [label, task, f"{a}/{n_a}", f"{b}/{n_b}", f"{100 * diff:+.1f} pp", f"{_fisher_p(a, n_a, b, n_b):.3g}"]


def _markdown(header: list[str], rows: list[list[str]]) -> list[str]:
    return ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)] + ["| " + " | ".join(r) + " |" for r in rows]


def write_report(dirs: list[str], out_dir: str, with_paper: bool = True, against: str | None = None) -> dict[str, str]:
    """Write table.md, table.csv and success.png into ``out_dir``; returns their paths. With
    ``against`` (a column's label, e.g. ``rekep``), table.md also compares every column's
    successes with that one's (``build_comparison``) and comparison.csv holds that table."""
    summaries = find_summaries(dirs)
    if not summaries:
        raise FileNotFoundError(f"no summary.json under {', '.join(dirs)}: run `fgs bench` (or `fgs bench -m ...`) first")
    comparison = build_comparison(summaries, against) if against else None
    os.makedirs(out_dir, exist_ok=True)
    header, rows = build_table(summaries, with_paper)
    md = _markdown(header, rows)
    note = "\nOurs: measured in simulation by `fgs bench`." + (" Paper: Table I of the paper, a real UR5 (human-assisted = `human`)." if with_paper else "")
    paths = {"markdown": os.path.join(out_dir, "table.md"), "csv": os.path.join(out_dir, "table.csv"), "plot": os.path.join(out_dir, "success.png")}
    md += [note]
    if comparison:
        md += ["", f"Against `{against}` (ours, simulation; Fisher's exact test of the success counts):", "", *_markdown(*comparison)]
        paths["comparison"] = os.path.join(out_dir, "comparison.csv")
        with open(paths["comparison"], "w", newline="") as f:
            csv.writer(f).writerows([comparison[0], *comparison[1]])
    with open(paths["markdown"], "w") as f:
        f.write("\n".join(md) + "\n")
    with open(paths["csv"], "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        w.writerows(rows)
    _plot(summaries, paths["plot"], with_paper)
    return paths


def _plot(summaries: list[dict], path: str, with_paper: bool) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tasks = [t for t in TASK_ORDER if any(s["task"] == t for s in summaries)]
    tasks += sorted({s["task"] for s in summaries} - set(tasks))
    bars: list[tuple[str, dict[str, float]]] = []
    for v in sorted({_label(s) for s in summaries}):
        bars.append((f"ours (sim): {v}", {s["task"]: s["success_rate"] for s in summaries if _label(s) == v}))
    if with_paper:
        for v in ["no_depth", "auto", "human", "rekep"]:
            bars.append((f"paper (real): {v}", {t: PAPER_TABLE_I[t][v]["successes"] / PAPER_TRIALS for t in tasks if t in PAPER_TABLE_I}))
    fig, ax = plt.subplots(figsize=(max(6, 2.5 * len(tasks)), 4.8))
    width = 0.8 / max(1, len(bars))
    for k, (label, vals) in enumerate(bars):
        xs = [i + k * width for i, t in enumerate(tasks) if t in vals]
        ys = [vals[t] for t in tasks if t in vals]
        ax.bar(xs, ys, width, label=label, hatch="//" if label.startswith("paper") else None, alpha=0.85)
    ax.set_xticks([i + 0.4 - width / 2 for i in range(len(tasks))])
    ax.set_xticklabels([TASK_TITLES.get(t, t) for t in tasks])
    ax.set_ylabel("successful place rate")
    ax.set_ylim(0, 1.05)
    ax.legend(fontsize=7, ncol=4, loc="upper center", bbox_to_anchor=(0.5, -0.1), frameon=False)
    ax.set_title("Success rate: ours (simulation) vs. the paper (real robot)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
