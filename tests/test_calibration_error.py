"""bench/calibration_error.py: how far a preset's reported cameras put the scene."""

from __future__ import annotations

import numpy as np
import pytest

from fgs_core.types import make_transform


def test_a_camera_reported_1_cm_off_along_its_axis_places_a_point_1_cm_off(bench_script):
    mod = bench_script("calibration_error")
    T_true = make_transform(np.eye(3), [1.0, 0.0, 0.7])
    T_reported = T_true @ make_transform(np.eye(3), [0.0, 0.0, 0.01])  # 1 cm further along the optical axis
    p = np.array([0.5, 0.0, 0.0])
    assert np.linalg.norm(mod._displacement(T_reported, T_true, p) - p) == pytest.approx(0.01)
    assert np.allclose(mod._displacement(T_true, T_true, p), p)


def test_exact_extrinsics_report_zero_and_sim_hard_more_than_sim_miscalibrated(capsys, bench_script):
    pytest.importorskip("pybullet")
    mod = bench_script("calibration_error")
    medians = {}
    for env in ("sim", "sim_miscalibrated", "sim_hard"):
        assert mod.main(["--env", env, "--seeds", "2"]) == 0
        line = [ln for ln in capsys.readouterr().out.splitlines() if ln.startswith("per camera:")][0]
        medians[env] = float(line.split("median ")[1].split(" mm")[0])
    assert medians["sim"] == 0.0
    assert 0.0 < medians["sim_miscalibrated"] < medians["sim_hard"]


def test_levelling_on_the_table_removes_the_vertical_error(capsys, bench_script):
    pytest.importorskip("pybullet")
    mod = bench_script("calibration_error")

    def vertical(*extra):
        assert mod.main(["--env", "sim_hard", "--seeds", "2", *extra]) == 0
        line = [ln for ln in capsys.readouterr().out.splitlines() if ln.startswith("vertical, per camera:")][0]
        return float(line.split("range ")[1].split(" to ")[1].split(" mm")[0])  # the largest

    assert vertical() > 5.0
    assert vertical("--level") < 1.0
