"""Pooling seed shards of a benchmark (fgs_core.app.merge) and reporting the pooled runs."""

import json
import os

import pytest
import yaml

from fgs_core.app.bench import append_result, read_results
from fgs_core.app.merge import merge_runs
from fgs_core.app.report import write_report


def _shard(root, name, task, variant, seeds, fails=(), digest="d1", overrides=("experiment=auto",)):
    """A bench directory as `fgs bench` writes it: results.jsonl, one trial dir, Hydra's overrides."""
    d = root / name
    os.makedirs(d / ".hydra")
    (d / ".hydra" / "overrides.yaml").write_text(yaml.safe_dump([*overrides, f"task={task}", f"first_seed={seeds[0]}"]))
    (d / ".hydra" / "plugins.json").write_text(json.dumps([{"kind": "sampler", "name": "uniform"}]))
    for s in seeds:
        ok = s not in fails
        os.makedirs(d / "trials" / f"seed_{s:03d}")
        append_result(str(d / "results.jsonl"), {
            "task": task, "variant": variant, "seed": s, "success": ok, "config_digest": digest,
            "forecast_error_cm": 0.1 * (s + 1), "target_error_cm": 1.0, "failure_reason": None if ok else "outside_target",
            "timings_s": {"total": 1.0}, "trial_dir": f"trials/seed_{s:03d}",
        })
    return d


def test_shards_pool_into_one_run_whose_metrics_span_them(tmp_path):
    _shard(tmp_path / "grid_b", "0", "apple_to_bowl", "auto", range(3, 6), fails={5})
    _shard(tmp_path / "grid_a", "0", "apple_to_bowl", "auto", range(0, 3))
    (summary,) = merge_runs([str(tmp_path / "grid_a"), str(tmp_path / "grid_b")], str(tmp_path / "pooled"))
    dest = tmp_path / "pooled" / "apple_to_bowl_auto"
    assert summary["dir"] == str(dest)
    assert (summary["trials"], summary["successes"], summary["max_consecutive"]) == (6, 5, 5)  # seeds 0..4 in a row
    assert summary["seeds"] == [0, 1, 2, 3, 4, 5] and "notes" not in summary
    assert summary["position_error_cm_mean"] == pytest.approx(0.35)
    on_disk = json.loads((dest / "summary.json").read_text())
    assert on_disk["successes"] == 5 and len(on_disk["merged_from"]) == 2
    records = read_results(str(dest / "results.jsonl"))
    assert [r["seed"] for r in records] == [0, 1, 2, 3, 4, 5]
    assert all(os.path.isdir(dest / r["trial_dir"]) for r in records)  # trial files still reachable
    assert (dest / "overrides.yaml").is_file() and (dest / "plugins.json").is_file()
    assert "5/6" in (dest / "table.md").read_text()
    # the report reads the pooled run as it reads a bench directory
    paths = write_report([str(tmp_path / "pooled")], str(tmp_path / "report"), with_paper=False)
    assert "5/6" in open(paths["markdown"]).read()


def test_a_seed_in_two_shards_is_refused(tmp_path):
    _shard(tmp_path, "a", "apple_to_bowl", "auto", range(0, 3))
    _shard(tmp_path, "b", "apple_to_bowl", "auto", range(2, 4))
    with pytest.raises(ValueError, match="seed 2 of apple_to_bowl/auto is in both"):
        merge_runs([str(tmp_path)], str(tmp_path / "pooled"))
    assert not (tmp_path / "pooled").exists()


def test_different_configurations_are_never_pooled(tmp_path):
    _shard(tmp_path, "exact", "apple_to_bowl", "auto", range(0, 2), digest="d1")
    _shard(tmp_path, "miscal", "apple_to_bowl", "auto", range(0, 2), digest="d2", overrides=("experiment=auto", "env=sim_miscalibrated"))
    _shard(tmp_path, "rekep", "apple_to_bowl", "rekep", range(0, 2), digest="d3")
    out = merge_runs([str(tmp_path)], str(tmp_path / "pooled"))
    assert sorted(os.path.basename(s["dir"]) for s in out) == ["apple_to_bowl_auto_d1", "apple_to_bowl_auto_d2", "apple_to_bowl_rekep"]
    assert all(s["trials"] == 2 for s in out)
    # a second merge into the same place ignores its own earlier output
    again = merge_runs([str(tmp_path)], str(tmp_path / "pooled"))
    assert [s["trials"] for s in again] == [2, 2, 2]


def test_a_gap_in_the_seeds_is_noted(tmp_path):
    _shard(tmp_path, "a", "apple_to_bowl", "auto", [0, 1])
    _shard(tmp_path, "b", "apple_to_bowl", "auto", [4])
    (summary,) = merge_runs([str(tmp_path)], str(tmp_path / "pooled"))
    assert summary["notes"] == ["seeds 0..4 miss 2 (2, 3); consecutive runs span the gaps"]


@pytest.mark.parametrize("task, variant", [("../../escape", "auto"), ("apple_to_bowl", "../up"), ("ok\x1b[31m", "auto"), (".hidden", "auto"),
                                           ("apple_to_bowl", "a/b")])
def test_a_record_whose_names_are_no_folder_names_is_skipped_and_nothing_is_made_outside_out(tmp_path, caplog, task, variant):
    """A record's task and variant become ``<task>_<variant>/`` under --out: a path in them (or a
    terminal escape) would make a folder elsewhere, so such a line is skipped, named by line."""
    _shard(tmp_path / "grid", "0", "apple_to_bowl", "auto", range(0, 2))
    bad = {"task": task, "variant": variant, "seed": 7, "success": True}
    with open(tmp_path / "grid" / "0" / "results.jsonl", "a") as f:
        f.write(json.dumps(bad) + "\n")
    before = set(os.listdir(tmp_path))
    (summary,) = merge_runs([str(tmp_path / "grid")], str(tmp_path / "out" / "pooled"))
    assert summary["seeds"] == [0, 1] and summary["task"] == "apple_to_bowl"
    assert set(os.listdir(tmp_path)) == before | {"out"} and os.listdir(tmp_path / "out") == ["pooled"]
    assert os.listdir(tmp_path / "out" / "pooled") == ["apple_to_bowl_auto"]
    warned = [r.getMessage() for r in caplog.records if "results.jsonl:3" in r.getMessage()]
    assert len(warned) == 1 and "\x1b" not in warned[0] and "not a name" in warned[0], warned
