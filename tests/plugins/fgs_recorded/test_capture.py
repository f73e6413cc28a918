"""The capture-folder and nerfstudio formats: lossless round trips and clear errors on bad input."""

from __future__ import annotations

import json
import os
import shutil
import sys
import warnings

import numpy as np
import pytest
from PIL import Image

sys.path.insert(0, os.path.dirname(__file__))
from synth import make_observation  # noqa: E402

from fgs_core.errors import ObservationError  # noqa: E402
from fgs_recorded.capture import ObservationWarning, read_capture, write_capture  # noqa: E402
from fgs_recorded.nerfstudio import read_nerfstudio, write_nerfstudio  # noqa: E402


@pytest.fixture(scope="module")
def obs():
    return make_observation()


@pytest.fixture
def capture(obs, tmp_path):
    write_capture(obs, str(tmp_path / "cap"), instruction="put the ball on the box", task="synthetic", seed=3, depth_scale=0.0001)
    return tmp_path / "cap"


def _manifest(folder):
    with open(folder / "capture.json") as fh:
        return json.load(fh)


def _save_manifest(folder, m):
    with open(folder / "capture.json", "w") as fh:
        json.dump(m, fh)


def test_round_trip_keeps_everything(obs, capture):
    with warnings.catch_warnings():
        warnings.simplefilter("error", ObservationWarning)  # a good capture raises no warning
        back = read_capture(str(capture))
    assert len(back.frames) == len(obs.frames)
    for a, b in zip(obs.frames, back.frames):
        assert b.camera.name == a.camera.name
        assert np.array_equal(a.rgb, b.rgb)
        assert np.allclose(a.camera.K, b.camera.K)
        assert np.allclose(a.camera.T_world_cam, b.camera.T_world_cam, atol=1e-9)
        valid = a.depth > 0
        assert np.array_equal(valid, b.depth > 0)
        assert np.abs(a.depth[valid] - b.depth[valid]).max() <= 0.5e-4 + 1e-6  # half a depth unit
        assert [d.label for d in a.detections] == [d.label for d in b.detections]
        for da, db in zip(a.detections, b.detections):
            assert np.array_equal(da.mask, db.mask)
            assert db.confidence == pytest.approx(da.confidence)
    assert back.robot.joint_names == obs.robot.joint_names
    assert np.allclose(back.robot.positions, obs.robot.positions)
    assert np.allclose(back.workspace.lower, obs.workspace.lower) and np.allclose(back.workspace.upper, obs.workspace.upper)
    assert back.timestamp == pytest.approx(12.5)
    assert back.metadata["instruction"] == "put the ball on the box"
    assert back.metadata["task"] == "synthetic" and back.metadata["seed"] == 3
    assert back.metadata["note"] == "synthetic"


def test_millimetre_depth_is_quantised_to_a_millimetre(obs, tmp_path):
    write_capture(obs, str(tmp_path / "mm"), depth_scale=0.001)
    back = read_capture(str(tmp_path / "mm"))
    a, b = obs.frames[0].depth, back.frames[0].depth
    v = a > 0
    err = np.abs(a[v] - b[v])
    assert err.max() <= 0.0005 + 1e-6 and err.max() > 1e-5


def test_intrinsics_as_fx_fy_cx_cy(capture, obs):
    m = _manifest(capture)
    K = m["cameras"][0].pop("K")
    m["cameras"][0]["intrinsics"] = {"fx": K[0][0], "fy": K[1][1], "cx": K[0][2], "cy": K[1][2]}
    _save_manifest(capture, m)
    assert np.allclose(read_capture(str(capture)).frames[0].camera.K, obs.frames[0].camera.K)


def test_missing_depth_file_names_it(capture):
    os.remove(capture / "depth" / "cam1.png")
    with pytest.raises(ObservationError, match=r"cam1.*depth image .*depth/cam1\.png.* does not exist"):
        read_capture(str(capture))


def test_mismatched_image_sizes(capture):
    Image.open(capture / "rgb" / "cam0.png").resize((80, 60)).save(capture / "rgb" / "cam0.png")
    with pytest.raises(ObservationError, match=r"rgb/cam0\.png' is 80x60 but the depth image 'depth/cam0\.png' is 160x120"):
        read_capture(str(capture))


def test_declared_size_must_match(capture):
    m = _manifest(capture)
    m["cameras"][2]["width"] = 640
    _save_manifest(capture, m)
    with pytest.raises(ObservationError, match=r"width/height say 640x120 but the images are 160x120"):
        read_capture(str(capture))


def test_eight_bit_depth_is_rejected(capture):
    d = np.asarray(Image.open(capture / "depth" / "cam0.png"))
    Image.fromarray((d // 256).astype(np.uint8)).save(capture / "depth" / "cam0.png")
    with pytest.raises(ObservationError, match="16-bit PNG"):
        read_capture(str(capture))


def test_non_rigid_extrinsics(capture):
    m = _manifest(capture)
    T = np.asarray(m["cameras"][1]["T_world_cam"])
    T[:3, :3] *= 1.05  # a scaled rotation
    m["cameras"][1]["T_world_cam"] = T.tolist()
    _save_manifest(capture, m)
    with pytest.raises(ObservationError, match=r"cameras\[1\] \('cam1'\)\.T_world_cam: not a rigid transform"):
        read_capture(str(capture))


def test_mirrored_extrinsics(capture):
    m = _manifest(capture)
    T = np.asarray(m["cameras"][0]["T_world_cam"])
    T[:3, 0] *= -1
    m["cameras"][0]["T_world_cam"] = T.tolist()
    _save_manifest(capture, m)
    with pytest.raises(ObservationError, match="determinant -1"):
        read_capture(str(capture))


def test_depth_in_the_wrong_unit_warns(capture):
    m = _manifest(capture)
    m["depth_scale"] = 0.001  # the PNG holds 0.1 mm units: every depth reads 10x too far
    _save_manifest(capture, m)
    with pytest.warns(ObservationWarning, match=r"median depth of 8\.\d+ m.*millimetres"):
        obs = read_capture(str(capture))
    assert obs.metadata["warnings"]


def test_extrinsics_far_from_the_workspace_warn(capture):
    m = _manifest(capture)
    for cam in m["cameras"]:
        T = np.asarray(cam["T_world_cam"])
        T[:3, 3] += [3.0, 0.0, 0.0]  # translation in the wrong frame (or unit)
        cam["T_world_cam"] = T.tolist()
    _save_manifest(capture, m)
    with pytest.warns(ObservationWarning, match="fall near the workspace"):
        read_capture(str(capture))


def test_bad_manifest_fields(capture):
    m = _manifest(capture)
    del m["cameras"][0]["T_world_cam"]
    _save_manifest(capture, m)
    with pytest.raises(ObservationError, match=r"missing \"T_world_cam\""):
        read_capture(str(capture))
    (capture / "capture.json").write_text("{not json")
    with pytest.raises(ObservationError, match="not valid JSON"):
        read_capture(str(capture))


def test_missing_mask(capture):
    shutil.rmtree(capture / "masks" / "cam2")
    with pytest.raises(ObservationError, match=r"detections\[0\].*mask .*does not exist"):
        read_capture(str(capture))


def test_nerfstudio_round_trip(obs, tmp_path):
    write_nerfstudio(obs, str(tmp_path / "ns"), depth_scale=0.001, instruction="put the ball on the box")
    back = read_nerfstudio(str(tmp_path / "ns"))
    assert len(back.frames) == 3
    for a, b in zip(obs.frames, back.frames):
        assert np.array_equal(a.rgb, b.rgb)
        assert np.allclose(a.camera.T_world_cam, b.camera.T_world_cam, atol=1e-9)
        assert np.allclose(a.camera.K, b.camera.K)
        v = a.depth > 0
        assert np.abs(a.depth[v] - b.depth[v]).max() <= 0.0005 + 1e-6
    assert back.metadata["instruction"] == "put the ball on the box"
    assert np.allclose(back.robot.positions, obs.robot.positions)


def test_nerfstudio_pose_convention(obs, tmp_path):
    """transform_matrix is OpenGL camera-to-world: its -z axis is the viewing direction."""
    write_nerfstudio(obs, str(tmp_path / "ns"))
    data = json.loads((tmp_path / "ns" / "transforms.json").read_text())
    T_gl = np.asarray(data["frames"][0]["transform_matrix"])
    view_dir = -T_gl[:3, 2]
    assert np.allclose(view_dir, obs.frames[0].camera.T_world_cam[:3, 2])
    # the first camera looks from +x towards the table: down and towards -x
    assert view_dir[0] < 0 and view_dir[2] < 0


def test_nerfstudio_alignment_and_missing_depth(obs, tmp_path):
    write_nerfstudio(obs, str(tmp_path / "ns"))
    p = tmp_path / "ns" / "transforms.json"
    data = json.loads(p.read_text())
    shift = np.eye(4)
    shift[:3, 3] = [0.0, 0.0, 0.25]
    data["fgs"]["T_world_transforms"] = shift.tolist()
    del data["frames"][2]["depth_file_path"]
    p.write_text(json.dumps(data))
    with pytest.warns(ObservationWarning, match="without depth_file_path were skipped"):
        back = read_nerfstudio(str(p))
    assert len(back.frames) == 2
    assert np.allclose(back.frames[0].camera.T_world_cam[:3, 3], obs.frames[0].camera.T_world_cam[:3, 3] + [0, 0, 0.25])
    os.remove(tmp_path / "ns" / "depth" / "frame_00000.png")
    with pytest.raises(ObservationError, match=r"frame_00000\.png' does not exist"):
        read_nerfstudio(str(p))


def test_lossless_float_depth(obs, tmp_path):
    write_capture(obs, str(tmp_path / "f"), depth_format="npy")
    back = read_capture(str(tmp_path / "f"))
    for a, b in zip(obs.frames, back.frames):
        assert np.array_equal(a.depth, b.depth)
    with pytest.raises(ValueError, match="depth_format must be 'png'"):
        write_capture(obs, str(tmp_path / "g"), depth_format="exr")


@pytest.mark.parametrize("key, value, message", [
    ("rgb", "../outside.png", "leads out of the capture folder"),
    ("depth", "rgb/../../outside.png", "leads out of the capture folder"),
    ("rgb", "/etc/hostname", "is an absolute path"),
    ("rgb", 7, "must be a non-empty string"),
])
def test_a_capture_reads_only_files_inside_its_folder(capture, tmp_path, key, value, message):
    outside = tmp_path / "outside.png"
    shutil.copy(os.path.join(capture, "rgb", os.listdir(os.path.join(capture, "rgb"))[0]), outside)
    m = _manifest(capture)
    m["cameras"][0][key] = value
    _save_manifest(capture, m)
    with pytest.raises(ObservationError, match=rf"cameras\[0\].*{message}"):
        read_capture(capture)


def test_a_link_out_of_the_folder_is_refused_too(capture, tmp_path):
    target = tmp_path / "secret.png"
    shutil.copy(os.path.join(capture, "rgb", os.listdir(os.path.join(capture, "rgb"))[0]), target)
    os.symlink(target, os.path.join(capture, "rgb", "link.png"))
    m = _manifest(capture)
    m["cameras"][0]["rgb"] = "rgb/link.png"
    _save_manifest(capture, m)
    with pytest.raises(ObservationError, match="leads out of the capture folder"):
        read_capture(capture)


def test_a_mask_outside_or_not_an_image_is_one_clear_error(capture):
    m = _manifest(capture)
    m["cameras"][0]["detections"] = [{"label": "apple", "mask": "../../mask.png"}]
    _save_manifest(capture, m)
    with pytest.raises(ObservationError, match="leads out of the capture folder"):
        read_capture(capture)
    with open(os.path.join(capture, "notes.png"), "w") as f:
        f.write("not a picture")
    m["cameras"][0]["detections"] = [{"label": "apple", "mask": "notes.png"}]
    _save_manifest(capture, m)
    with pytest.raises(ObservationError, match="cannot read the mask .* as an image"):
        read_capture(capture)


def test_npy_depth_nan_is_missing_with_a_word_and_inf_is_refused(obs, tmp_path):
    write_capture(obs, str(tmp_path / "c"), depth_format="npy")
    m = _manifest(tmp_path / "c")
    path = tmp_path / "c" / m["cameras"][0]["depth"]
    d = np.load(path)
    d[:4, :4] = np.nan
    np.save(path, d)
    with pytest.warns(ObservationWarning, match="16 NaN pixels .* read as missing depth"):
        read_capture(tmp_path / "c")
    d[:2, :2] = np.inf
    np.save(path, d)
    with pytest.raises(ObservationError, match="4 infinite and 0 negative values"):
        read_capture(tmp_path / "c")
