"""`fgs calibrate --table-fallback` on synthetic captures of a table over a wider floor, with
furniture behind it, seen by a camera looking down 30 degrees and rolled 10: it takes the
table, not the floor, says which plane it chose and why, recovers the height within 5 mm and the
tilt within 0.5 degrees, and refuses in one line two equally likely tables and depth in the
wrong unit. No OpenCV needed."""

from __future__ import annotations

import json
import math
import os

import numpy as np
import pytest

from fgs_core.testing.scenes import look_at_camera
from fgs_core.testing.tables import rolled, room_observation, room_shapes


def _capture(tmp_path, cam, shapes=None, name="cap"):
    from fgs_recorded.capture import write_capture

    obs, _ = room_observation([cam], shapes=shapes)
    folder = tmp_path / name
    write_capture(obs, str(folder), depth_scale=0.0001)
    return folder


def _down(T):
    return math.degrees(math.asin(-T[2, 2]))


def _roll(T):
    return math.degrees(math.asin(T[2, 0]))


CAM = rolled(look_at_camera("cam0", [-0.9, -0.3, 0.8], [0.5, 0.0, 0.0], width=640, height=480, fov_deg=65), 10.0)


def test_the_fallback_takes_the_table_over_the_wider_floor_and_recovers_height_and_tilt(tmp_path, calibrate_cli):
    folder = _capture(tmp_path, CAM)
    truth = CAM.T_world_cam
    code, out, err = calibrate_cli(str(folder), "--table-fallback", "--camera", "cam0", "--base-xy", "-0.9,-0.3",
                                "--heading-deg", "18.4")
    assert code == 0, err
    assert "chosen: plane at 0.8" in out and "other:  plane at 1.5" in out  # the table, the floor beside it
    with open(os.path.join(folder, "capture.json")) as fh:
        T = np.asarray(json.load(fh)["cameras"][0]["T_world_cam"])
    assert abs(T[2, 3] - truth[2, 3]) < 0.005
    assert abs(_down(T) - _down(truth)) < 0.5 and abs(_roll(T) - _roll(truth)) < 0.5
    assert abs(_roll(truth)) > 5.0  # the camera is rolled


def test_two_tables_with_objects_are_refused_in_one_line(tmp_path, calibrate_cli):
    wide = look_at_camera("cam0", [-0.6, -0.6, 0.9], [0.5, -0.6, -0.1], width=320, height=240, fov_deg=75)
    folder = _capture(tmp_path, wide, shapes=room_shapes(second_table_objects=3))
    code, out, err = calibrate_cli(str(folder), "--table-fallback", "--base-xy", "-0.6,-0.6", "--heading-deg", "0", "--dry-run")
    assert code != 0
    first = [line for line in err.splitlines() if "equally likely" in line]
    assert len(first) == 1 and "m from the camera" in first[0] and "m^2" in first[0] and "Traceback" not in err


@pytest.mark.parametrize("scale", [1e-7, 0.1])
def test_depth_in_the_wrong_unit_names_depth_scale(tmp_path, calibrate_cli, scale):
    folder = _capture(tmp_path, CAM)
    manifest = os.path.join(folder, "capture.json")
    with open(manifest) as fh:
        m = json.load(fh)
    m["depth_scale"] = scale  # written at 0.0001 m per unit: the table now at 0.8 mm or 800 m
    for cam in m["cameras"]:
        cam.pop("depth_scale", None)
    with open(manifest, "w") as fh:
        json.dump(m, fh)
    code, out, err = calibrate_cli(str(folder), "--table-fallback", "--base-xy", "0,0", "--heading-deg", "0", "--dry-run")
    assert code != 0 and "depth_scale" in err and "Traceback" not in err
    assert len([line for line in err.splitlines() if "depth_scale" in line]) == 1
