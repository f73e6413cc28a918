"""``fgs merge``: pool the trials of benchmark runs that were split by seed into one run each.

A benchmark can be sharded by seed (``first_seed=0 trials=50`` on one machine,
``first_seed=50 trials=50`` on another) or extended later (``first_seed=25 trials=75`` after a
25-trial grid). ``merge_runs`` gathers every ``results.jsonl`` under the given directories,
groups the records by (task, variant, config digest), so that only trials of the same
configuration are pooled, and writes one bench directory per group: ``results.jsonl`` (sorted
by seed), ``summary.json`` and ``table.md`` with the Table I metrics over all its trials, and
the first shard's ``overrides.yaml`` and ``plugins.json``, so ``fgs report OUT`` labels the
columns as it would the shards. A seed found in two shards is an error, never a silent choice.
"""

from __future__ import annotations

import glob
import json
import os

from fgs_core.app.atomic import ensure_folder, write_bytes, write_text
from fgs_core.app.bench import RESULTS, read_results, summarize, write_summary


def _results_files(dirs: list[str], out_dir: str) -> list[str]:
    """Every results.jsonl under ``dirs`` (a bench dir or a multirun), not those under ``out_dir``."""
    out = os.path.abspath(out_dir) + os.sep
    found: list[str] = []
    for d in dirs:
        if not os.path.isdir(d):
            raise FileNotFoundError(f"{d}: no such directory; give bench or multirun directories")
        for p in sorted(glob.glob(os.path.join(d, "**", RESULTS), recursive=True)):
            if not os.path.abspath(p).startswith(out) and p not in found:
                found.append(p)
    return found


def _first_existing(*paths: str) -> str | None:
    return next((p for p in paths if os.path.isfile(p)), None)


def _contiguity_note(seeds: list[int]) -> str | None:
    missing = sorted(set(range(seeds[0], seeds[-1] + 1)) - set(seeds))
    if not missing:
        return None
    shown = ", ".join(map(str, missing[:10])) + (" ..." if len(missing) > 10 else "")
    return f"seeds {seeds[0]}..{seeds[-1]} miss {len(missing)} ({shown}); consecutive runs span the gaps"


def merge_runs(dirs: list[str], out_dir: str) -> list[dict]:
    """Pool the records under ``dirs`` into ``out_dir/<task>_<variant>/`` and return the summaries.

    Raises ``FileNotFoundError`` when no results are found and ``ValueError`` when one seed of a
    configuration is in two shards. Records of one task and variant with different config
    digests (e.g. ``env=sim`` and ``env=sim_miscalibrated``) stay apart, in directories named
    ``<task>_<variant>_<digest>``.
    """
    groups: dict[tuple[str, str, str | None], dict] = {}
    for path in _results_files(dirs, out_dir):
        src = os.path.dirname(path)
        for rec in read_results(path):
            key = (str(rec.get("task", "")), str(rec.get("variant", "default")), rec.get("config_digest"))
            g = groups.setdefault(key, {"records": {}, "sources": []})
            seed = int(rec["seed"])
            if seed in g["records"]:
                raise ValueError(
                    f"seed {seed} of {key[0]}/{key[1]} is in both {g['records'][seed][1]} and {src}; "
                    "merge shards with disjoint seeds (first_seed=..., trials=...)"
                )
            g["records"][seed] = (rec, src)
            if src not in g["sources"]:
                g["sources"].append(src)
    if not groups:
        raise FileNotFoundError(f"no {RESULTS} under {', '.join(dirs)}; give the directories `fgs bench` wrote")
    per_name: dict[tuple[str, str], int] = {}
    for task, variant, _ in groups:
        per_name[(task, variant)] = per_name.get((task, variant), 0) + 1
    summaries = []
    for (task, variant, digest), g in sorted(groups.items(), key=lambda kv: (kv[0][0], kv[0][1], str(kv[0][2]))):
        name = f"{task}_{variant}" + (f"_{digest}" if per_name[(task, variant)] > 1 else "")
        dest = ensure_folder(os.path.join(out_dir, name), "merge output folder")
        records = []
        for seed in sorted(g["records"]):
            rec, src = g["records"][seed]
            rec = dict(rec)
            if rec.get("trial_dir"):  # keep the path to the trial's files valid from the new place
                rec["trial_dir"] = os.path.relpath(os.path.join(src, rec["trial_dir"]), dest)
            records.append(rec)
        write_text(os.path.join(dest, RESULTS), "".join(json.dumps(r) + "\n" for r in records))
        first = g["sources"][0]
        for target, candidates in (
            ("overrides.yaml", (os.path.join(first, ".hydra", "overrides.yaml"), os.path.join(first, "overrides.yaml"))),
            ("plugins.json", (os.path.join(first, ".hydra", "plugins.json"), os.path.join(first, "plugins.json"))),
        ):
            found = _first_existing(*candidates)
            if found:
                with open(found, "rb") as f:
                    write_bytes(os.path.join(dest, target), f.read())
        summary = summarize(records, task, variant)
        summary["config_digest"] = digest
        summary["merged_from"] = [os.path.relpath(s, dest) for s in g["sources"]]
        note = _contiguity_note(summary["seeds"])
        if note:
            summary["notes"] = [note]
        write_summary(dest, summary)
        summary["dir"] = dest
        summaries.append(summary)
    return summaries
