"""``fgs report``: the paper's Table I layout from the summaries of a multirun.

Tasks are column groups, variants columns, and the metric rows of the paper follow. The
layout and the paper's own numbers (real UR5, 25 trials) are data, ``fgs_core/app/data/
paper_table1.yaml`` (``fgs report --paper FILE`` takes another paper's), printed beside ours
(simulation), labelled.
Summaries that share a variant (a sweep over ``env=...`` or ``sampler=...`` without an
experiment) are told apart by the overrides of their jobs that differ, as ``auto
[env=sim_miscalibrated]``; none is dropped.
"""

from __future__ import annotations

import csv
import glob
import io
import os
from dataclasses import dataclass

from fgs_core.app.atomic import ensure_folder, replace_with, write_text
from fgs_core.app.records import read_summary
from fgs_core.safe_text import printable

PAPER_TABLE = os.path.join(os.path.dirname(__file__), "data", "paper_table1.yaml")


@dataclass(frozen=True)
class PaperTable:
    """A paper's table as data (``fgs_core/app/data/paper_table1.yaml`` is the default): the task
    order and titles, the metric rows (title, summary key or ``rate``, decimals), the paper's
    figures per task and variant, its number of trials and the label of its columns."""

    tasks: tuple[str, ...]
    titles: dict
    rows: tuple[tuple[str, str, int | None], ...]
    columns: dict
    trials: int
    source: str
    title: str = ""


def load_paper_table(path: str | None = None) -> PaperTable:
    """The table layout and the paper's figures from ``path`` (YAML, the layout of
    ``fgs_core/app/data/paper_table1.yaml``); a ``ValueError`` naming the file and the field for a
    malformed one."""
    import yaml

    path = path or PAPER_TABLE
    try:
        with open(path) as f:
            d = yaml.safe_load(f)
    except OSError as exc:
        raise FileNotFoundError(f"--paper {path}: {exc.strerror}") from None
    try:
        tasks = tuple(str(t["name"]) for t in d["tasks"])
        titles = {str(t["name"]): str(t.get("title", t["name"])) for t in d["tasks"]}
        rows = tuple((str(r["title"]), str(r["key"]), r.get("decimals")) for r in d["rows"])
        columns = {str(t): {str(v): dict(m) for v, m in (vs or {}).items()} for t, vs in (d.get("columns") or {}).items()}
        return PaperTable(tasks, titles, rows, columns, int(d["trials"]), str(d.get("source", "paper")), str(d.get("title", "")))
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        raise ValueError(f"{path}: not a paper table ({type(exc).__name__}: {exc}); see {PAPER_TABLE} for the layout") from None


# overrides that name the job's place in the grid, not its pipeline
_NOT_A_VARIANT = ("task=", "trials=", "first_seed=", "save_scene=", "save_images=", "hydra.", "hydra/")


def _overrides(summary_path: str) -> list[str]:
    """The job's command-line overrides, from Hydra's ``.hydra/overrides.yaml`` beside the
    summary (or a copied ``overrides.yaml``); [] when neither is there."""
    import yaml

    d = os.path.dirname(summary_path)
    for p in (os.path.join(d, ".hydra", "overrides.yaml"), os.path.join(d, "overrides.yaml")):
        if os.path.isfile(p):
            try:
                with open(p, "rb") as f:
                    found = yaml.safe_load(f.read(1 << 20))
            except (OSError, ValueError, yaml.YAMLError) as exc:
                found = exc
            if found is None:
                return []
            if not isinstance(found, list) or not all(isinstance(o, (str, int, float, bool)) for o in found):
                import logging

                logging.getLogger(__name__).warning("%s: not a list of overrides (%s); its column is labelled by its variant only",
                                                    printable(p), printable(type(found).__name__))
                return []
            return [printable(str(o)) for o in found]  # file text: it labels columns on the terminal and in table.md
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
            s = read_summary(p)  # checked field by field: a ConfigError naming the file and the field
            s["_path"] = p
            s["_overrides"] = _overrides(p)
            out.append(s)
    label_columns(out)
    return out


def rate_interval(k: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """The Wilson score interval of a success rate k/n (scipy's ``binomtest``)."""
    from scipy.stats import binomtest

    ci = binomtest(int(k), int(n)).proportion_ci(confidence_level=confidence, method="wilson")
    return float(ci.low), float(ci.high)


def _cell(summary: dict | None, key: str, nd: int | None, trials: int | None = None) -> str:
    if summary is None:
        return ""
    if key == "rate":
        n = summary.get("trials", trials)
        return f"{summary['successes']}/{n}"
    if key == "rate_ci":
        n = summary.get("trials", trials)
        if not n:
            return "—"
        lo, hi = rate_interval(summary["successes"], n)
        return f"{100 * lo:.0f}–{100 * hi:.0f} %"
    v = summary.get(key)
    if not isinstance(v, (int, float)) or isinstance(v, bool):  # a field another paper's table names that this summary lacks
        return "—"
    return f"{v:.{nd}f}" if nd else f"{int(round(v))}"


def build_table(summaries: list[dict], with_paper: bool = True, paper: PaperTable | None = None) -> tuple[list[str], list[list[str]]]:
    """Header and rows of the paper's table layout (``paper``, default the shipped Table I);
    columns are (task, source, variant)."""
    paper = paper or load_paper_table()
    tasks = [t for t in paper.tasks if any(s["task"] == t for s in summaries)]
    tasks += sorted({s["task"] for s in summaries} - set(tasks))
    columns: list[tuple[str, str, str, dict | None]] = []
    for t in tasks:
        mine = {_label(s): s for s in summaries if s["task"] == t}
        for v in sorted(mine):
            columns.append((t, "ours (sim)", v, mine[v]))
        if with_paper and t in paper.columns:
            for v, s in paper.columns[t].items():
                columns.append((t, paper.source, v, {**s, "trials": paper.trials}))
    header = ["metric"] + [f"{paper.titles.get(t, t)} / {src} / {v}" for t, src, v, _ in columns]
    rows = [[title] + [_cell(s, key, nd) for _, _, _, s in columns] for title, key, nd in paper.rows]
    return header, rows


def build_comparison(summaries: list[dict], against: str, paper: PaperTable | None = None) -> tuple[list[str], list[list[str]]]:
    """Each column's successes against the ``against`` column's, per task and over the tasks
    both ran: the counts, the difference in success rate and Fisher's exact two-sided p-value."""
    paper = paper or load_paper_table()
    labels = sorted({_label(s) for s in summaries})
    if against not in labels:
        raise ValueError(f"--against {against!r}: no such column; the columns are {', '.join(labels)}")
    by = {(s["task"], _label(s)): s for s in summaries}
    tasks = [t for t in paper.tasks if (t, against) in by] + sorted({t for t, v in by if v == against} - set(paper.tasks))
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
            if not counts[1] or not counts[3]:  # a summary of no trials has no rate to compare
                continue
            pooled = [p + c for p, c in zip(pooled, counts)]
            rows.append(_comparison_row(label, paper.titles.get(t, t), *counts))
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


def write_report(dirs: list[str], out_dir: str, with_paper: bool = True, against: str | None = None,
                 paper_table: str | None = None) -> dict[str, str]:
    """Write table.md, table.csv and success.png into ``out_dir``; returns their paths. With
    ``against`` (a column's label, e.g. ``rekep``), table.md also compares every column's
    successes with that one's (``build_comparison``) and comparison.csv holds that table.
    ``paper_table``: a YAML file of another paper's table (default: the shipped Table I)."""
    paper = load_paper_table(paper_table)
    summaries = find_summaries(dirs)
    if not summaries:
        raise FileNotFoundError(f"no summary.json under {', '.join(dirs)}: run `fgs bench` (or `fgs bench -m ...`) first")
    comparison = build_comparison(summaries, against, paper) if against else None
    ensure_folder(out_dir, "report folder")
    header, rows = build_table(summaries, with_paper, paper)
    md = _markdown(header, rows)
    note = "\nOurs: measured in simulation by `fgs bench`." + (f" Paper: {paper.title or paper.source}." if with_paper else "")
    paths = {"markdown": os.path.join(out_dir, "table.md"), "csv": os.path.join(out_dir, "table.csv"), "plot": os.path.join(out_dir, "success.png")}
    md += [note]
    if comparison:
        md += ["", f"Against `{against}` (ours, simulation; Fisher's exact test of the success counts):", "", *_markdown(*comparison)]
        paths["comparison"] = os.path.join(out_dir, "comparison.csv")
        write_text(paths["comparison"], _csv([comparison[0], *comparison[1]]), newline="")
    write_text(paths["markdown"], "\n".join(md) + "\n")
    write_text(paths["csv"], _csv([header, *rows]), newline="")
    replace_with(paths["plot"], lambda tmp: _plot(summaries, tmp, with_paper, paper))
    return paths


def _csv(rows: list[list[str]]) -> str:
    buf = io.StringIO(newline="")
    csv.writer(buf).writerows(rows)
    return buf.getvalue()


def _plot(summaries: list[dict], path: str, with_paper: bool, paper: PaperTable) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tasks = [t for t in paper.tasks if any(s["task"] == t for s in summaries)]
    tasks += sorted({s["task"] for s in summaries} - set(tasks))
    bars: list[tuple[str, dict[str, float]]] = []
    n_ours = len({_label(s) for s in summaries})
    for v in sorted({_label(s) for s in summaries}):
        bars.append((f"ours (sim): {v}", {s["task"]: (s["successes"] / s["trials"], (s["successes"], s["trials"]))
                                          for s in summaries if _label(s) == v and s.get("trials")}))
    if with_paper:
        variants = list(dict.fromkeys(v for t in tasks for v in paper.columns.get(t, {})))
        for v in variants:
            bars.append((f"{paper.source}: {v}", {t: (paper.columns[t][v]["successes"] / paper.trials, (paper.columns[t][v]["successes"], paper.trials))
                                                  for t in tasks if v in paper.columns.get(t, {})}))
    fig, ax = plt.subplots(figsize=(max(6, 2.5 * len(tasks)), 4.8))
    width = 0.8 / max(1, len(bars))
    for k, (label, vals) in enumerate(bars):
        xs = [i + k * width for i, t in enumerate(tasks) if t in vals]
        ys = [vals[t][0] for t in tasks if t in vals]
        cis = [rate_interval(*vals[t][1]) for t in tasks if t in vals]  # the 95 % Wilson interval as an error bar
        err = [[y - lo for y, (lo, _) in zip(ys, cis)], [hi - y for y, (_, hi) in zip(ys, cis)]]
        ax.bar(xs, ys, width, label=label, hatch="//" if k >= n_ours else None, alpha=0.85, yerr=err, capsize=2)
    ax.set_xticks([i + 0.4 - width / 2 for i in range(len(tasks))])
    ax.set_xticklabels([paper.titles.get(t, t) for t in tasks])
    ax.set_ylabel("successful place rate")
    ax.set_ylim(0, 1.05)
    ax.legend(fontsize=7, ncol=4, loc="upper center", bbox_to_anchor=(0.5, -0.1), frameon=False)
    ax.set_title("Success rate with its 95 % interval:\nours (simulation) vs. the paper (real robot)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=120, bbox_inches="tight", pad_inches=0.15)  # the legend below the axes and the title inside the image
    plt.close(fig)
