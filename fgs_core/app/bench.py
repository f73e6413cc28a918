"""``fgs bench``: N seeded trials of one pipeline configuration, resumable.

Layout of a bench directory::

    results.jsonl     one EpisodeResult a line, appended (and flushed) as each trial ends
    summary.json      the paper's Table I metrics for this task and variant
    table.md          the same, as a small markdown table
    trials/seed_NNN/  each trial's episode.json, forecast.png, images, trajectory

Rerunning in the same directory skips the seeds already in ``results.jsonl`` (a trial that
was interrupted before its line was written is run again), so no trial is repeated or lost.
"""

from __future__ import annotations

import hashlib
import json
import os
import statistics
import time
from typing import Any, Iterable

from fgs_core.app.pipeline import build_components, run_episode
from fgs_core.app.runlock import holding
from fgs_core.errors import ConfigError

RESULTS = "results.jsonl"
SUMMARY = "summary.json"
TABLE = "table.md"


def config_digest(cfg_container: dict) -> str:
    """A digest of the parts of the config that decide a trial's result (not seeds/paths)."""
    ignore = {"seed", "trials", "first_seed", "hydra", "save_images", "save_scene"}
    relevant = {k: v for k, v in cfg_container.items() if k not in ignore}
    return hashlib.sha256(json.dumps(relevant, sort_keys=True, default=str).encode()).hexdigest()[:16]


def read_results(path: str) -> list[dict]:
    """The valid trial records of a results.jsonl (``fgs_core.app.records.read_records``): a torn
    last line (killed mid-write) is left out, and a line that is no trial record (a list, a
    string seed, no seed...) is skipped with a warning naming the file and the line."""
    from fgs_core.app.records import read_records

    return read_records(path)


_TAIL = 16 << 20


def repair_results(path: str) -> int:
    """Cut a torn last line (a kill mid-write) off ``path``, so every line of the file is a
    complete record that any JSONL reader takes; returns the number of bytes removed."""
    if not os.path.exists(path) or os.path.getsize(path) == 0:
        return 0
    with open(path, "rb+") as f:
        size = f.seek(0, os.SEEK_END)
        start = max(0, size - _TAIL)
        f.seek(start)
        data = f.read()  # the file's tail: records are far smaller
        keep = len(data)
        if not data.endswith(b"\n"):
            keep = data.rfind(b"\n") + 1
        else:
            last = data[: -1].rsplit(b"\n", 1)[-1]
            try:
                json.loads(last)
            except ValueError:  # a torn line that happens to end at a newline byte
                keep = len(data) - len(last) - 1
        if keep < len(data):
            f.truncate(start + keep)
            f.flush()
            os.fsync(f.fileno())
        return len(data) - keep


def append_result(path: str, record: dict) -> None:
    """Append one record as a line and make it durable before returning (a torn last line
    left by a kill is cut off first: ``repair_results``). A write that fails part way (a full
    disk) is cut off again: the file keeps only complete lines (``fgs_core.app.atomic.append_line``)."""
    from fgs_core.app.atomic import append_line

    line = json.dumps(record)
    repair_results(path)
    append_line(path, line)


def runs_of_successes(successes: Iterable[bool]) -> list[int]:
    """Lengths of the maximal runs of consecutive successes, in trial order."""
    runs, cur = [], 0
    for s in successes:
        if s:
            cur += 1
        elif cur:
            runs.append(cur)
            cur = 0
    if cur:
        runs.append(cur)
    return runs


def summarize(records: list[dict], task: str, variant: str) -> dict[str, Any]:
    """The paper's Table I metrics over ``records`` (ordered by seed).

    ``position_error_cm_*`` is the forecast error (selected candidate's predicted object
    position vs. where the object came to rest) over the trials whose object was placed and
    measured; ``max_consecutive``/``mean_consecutive`` are the longest and the mean length of
    the maximal runs of successes (0 when there is none).
    """
    records = sorted(records, key=lambda r: r["seed"])
    succ = [bool(r.get("success")) for r in records]
    runs = runs_of_successes(succ)
    # an object that was never picked was not placed: its distance to the forecast is no placement error
    errs = [r["forecast_error_cm"] for r in records if r.get("forecast_error_cm") is not None and r.get("failure_reason") != "grasp_failed"]
    terr = [r["target_error_cm"] for r in records if r.get("target_error_cm") is not None]
    stages = sorted({k for r in records for k in (r.get("timings_s") or {})})
    med = {}
    for k in stages:
        vals = [r["timings_s"][k] for r in records if (r.get("timings_s") or {}).get(k) is not None]
        if vals:
            med[k] = statistics.median(vals)
    reasons: dict[str, int] = {}
    for r in records:
        if not r.get("success"):
            key = r.get("failure_reason") or "unknown"
            reasons[key] = reasons.get(key, 0) + 1
    return {
        "task": task,
        "variant": variant,
        "trials": len(records),
        "successes": int(sum(succ)),
        "success_rate": (sum(succ) / len(records)) if records else 0.0,
        "max_consecutive": max(runs) if runs else 0,
        "mean_consecutive": (sum(runs) / len(runs)) if runs else 0.0,
        "position_error_cm_mean": statistics.fmean(errs) if errs else None,
        "position_error_cm_std": statistics.pstdev(errs) if len(errs) > 1 else (0.0 if errs else None),
        "target_error_cm_mean": statistics.fmean(terr) if terr else None,
        "timings_s_median": med,
        "failure_reasons": reasons,
        "seeds": [r["seed"] for r in records],
    }


def _fmt(v: Any, nd: int = 2) -> str:
    if v is None:
        return "—"
    if isinstance(v, float):
        return f"{v:.{nd}f}"
    return str(v)


def write_summary(bench_dir: str, summary: dict) -> None:
    from fgs_core.app.atomic import write_json, write_text

    write_json(os.path.join(bench_dir, SUMMARY), summary, indent=1)
    rows = [
        ("Successful place rate", f"{summary['successes']}/{summary['trials']}"),
        ("Max consecutive", _fmt(summary["max_consecutive"])),
        ("Mean consecutive", _fmt(summary["mean_consecutive"], 1)),
        ("Mean position error (cm)", _fmt(summary["position_error_cm_mean"])),
        ("Std position error (cm)", _fmt(summary["position_error_cm_std"])),
        ("Median trial time (s)", _fmt(summary["timings_s_median"].get("total"), 1)),
    ]
    lines = [f"| {summary['task']} / {summary['variant']} | |", "|---|---|", *[f"| {a} | {b} |" for a, b in rows]]
    if summary["failure_reasons"]:
        lines += ["", "Failures: " + ", ".join(f"{k}: {v}" for k, v in sorted(summary["failure_reasons"].items()))]
    write_text(os.path.join(bench_dir, TABLE), "\n".join(lines) + "\n")


def run_bench(cfg: Any, bench_dir: str, system: Any, plugins: list[dict], progress: bool = True) -> dict:
    """Run the missing trials of ``cfg`` into ``bench_dir`` and return the summary."""
    from omegaconf import OmegaConf

    container = OmegaConf.to_container(cfg, resolve=True)
    digest = config_digest(container)
    task = str(container.get("task", {}).get("name", ""))
    variant = str(container.get("variant", "default"))
    trials = int(container.get("trials", 25))
    first = int(container.get("first_seed", 0))
    if trials < 1:
        raise ConfigError(f"trials={trials}: a benchmark needs at least one trial")
    if first < 0:
        raise ConfigError(f"first_seed={first}: seeds are trial indices, 0 or more")

    with holding(bench_dir, "bench directory") as lock:
        if lock.note:
            import logging

            logging.getLogger(__name__).warning(lock.note)
        return _run_bench_locked(cfg, container, digest, task, variant, trials, first, bench_dir, system, plugins, progress)


def _run_bench_locked(cfg, container, digest, task, variant, trials, first, bench_dir, system, plugins, progress) -> dict:
    results_path = os.path.join(bench_dir, RESULTS)
    torn = repair_results(results_path)
    if torn:
        import logging

        logging.getLogger(__name__).warning("%s: cut off a torn last line (%d bytes) left by an interrupted run; its trial runs again", results_path, torn)
    done = read_results(results_path)
    other = {r.get("config_digest") for r in done} - {digest, None}
    if other:
        raise ConfigError(
            f"{results_path} holds trials of a different configuration (digest {sorted(other)} vs {digest}); "
            "bench into a new directory (hydra.run.dir=...) to compare configurations"
        )
    done_seeds = {int(r["seed"]) for r in done}
    seeds = [s for s in range(first, first + trials) if s not in done_seeds]
    first_of_seed: dict[int, dict] = {}
    for r in done:  # one record per seed, the first written (a file two writers shared has two)
        first_of_seed.setdefault(int(r["seed"]), r)
    records = [r for s, r in sorted(first_of_seed.items()) if first <= s < first + trials]
    bar = None
    if progress and seeds:
        from fgs_core.app.progress import new_bar

        bar = new_bar(total=trials, initial=trials - len(seeds), desc=f"{task}/{variant}", unit="trial")
    components = build_components(cfg) if seeds else None
    try:
        for seed in seeds:
            t0 = time.perf_counter()
            trial_dir = os.path.join(bench_dir, "trials", f"seed_{seed:03d}")
            result = run_episode(cfg, components, seed, trial_dir, system=system, plugins=plugins)
            record = result.to_json()
            record["config_digest"] = digest
            record["trial_dir"] = os.path.relpath(trial_dir, bench_dir)
            try:
                append_result(results_path, record)
            except OSError as exc:
                raise ConfigError(f"cannot append to {results_path}: {exc.strerror or exc}; the {len(records)} trials "
                                  "written before are kept: free space and rerun the same command to resume") from None
            records.append(record)
            if bar is not None:
                ok = sum(bool(r.get("success")) for r in records)
                bar.set_postfix(success=f"{ok}/{len(records)}", s_per_trial=f"{time.perf_counter() - t0:.1f}")
                bar.update(1)
    finally:
        if bar is not None:
            bar.close()
        if components is not None:
            components.close()
    summary = summarize(records, task, variant)
    summary["config_digest"] = digest
    write_summary(bench_dir, summary)
    return summary
