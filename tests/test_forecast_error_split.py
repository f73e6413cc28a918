"""bench/forecast_error_split.py: the vertical and horizontal parts of the forecast error."""

from __future__ import annotations

import json

import numpy as np
import pytest


def _record(seed, moved, rest_offset, failure=None):
    """The object at (0.5, 0, 0.04) moved by ``moved``; it came to rest ``rest_offset`` (m) from there."""
    T = np.eye(4)
    T[:3, 3] = moved
    p0 = np.array([0.5, 0.0, 0.04])
    pf = p0 + np.asarray(moved) + np.asarray(rest_offset)
    return {"seed": seed, "task": "apple_to_bowl", "variant": "auto", "selected": 3, "failure_reason": failure,
            "forecast_error_cm": float(100 * np.linalg.norm(rest_offset)),
            "candidates": [{"index": 3, "transform": T.tolist()}],
            "outcome_details": {"object": "apple", "initial_poses": {"apple": {"position": p0.tolist()}},
                                "final_poses": {"apple": {"position": pf.tolist()}}}}


def test_split_into_vertical_and_horizontal(tmp_path, capsys, bench_script):
    mod = bench_script("forecast_error_split")
    recs = [_record(0, [0.1, 0.0, 0.0], [0.0, 0.001, -0.003]), _record(1, [0.0, 0.1, 0.01], [0.002, 0.0, -0.005]),
            _record(2, [0.1, 0.1, 0.0], [0.3, 0.0, 0.0], failure="grasp_failed")]  # never picked: left out
    s = mod.split(recs)
    assert s["trials"] == 2
    assert s["vertical_mm_mean"] == pytest.approx(-4.0) and s["vertical_mm_std"] == pytest.approx(1.0)
    assert s["horizontal_mm_mean"] == pytest.approx(1.5) and s["horizontal_mm_max"] == pytest.approx(2.0)
    job = tmp_path / "0"
    job.mkdir()
    (job / "results.jsonl").write_text("".join(json.dumps(r) + "\n" for r in recs))
    assert mod.main([str(tmp_path)]) == 0
    assert "| apple_to_bowl / auto | 2 | -4.00 | 1.00 | 1.50 | 2.00 |" in capsys.readouterr().out
    assert mod.main([str(tmp_path / "nothing")]) == 1
