"""The planning benchmark runs on a real simulated trial and reports what it measured."""

from __future__ import annotations

import json

import pytest


@pytest.mark.slow
@pytest.mark.sim
def test_benchmark_one_trial(tmp_path, capsys):
    pytest.importorskip("pybullet")
    from fgs_planners.benchmark import main

    assert main(["--tasks", "apple_to_bowl", "--trials", "1", "--candidates", "2", "--planners", "placo_ompl", "--out", str(tmp_path), "representation=pointcloud"]) == 0
    out = json.load(open(tmp_path / "planning_results.json"))
    s = out["summary"]["placo_ompl"]
    assert s["candidates"] == 2 and sum(s["statuses"].values()) == 2
    assert s["median_time_s"] > 0 and s["median_ik_ms"] > 0
    assert len(out["records"]) == 2 and all("collision_free_ik" in r for r in out["records"])
    assert "| placo_ompl | 2 |" in (tmp_path / "planning_table.md").read_text()
