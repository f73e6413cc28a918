"""`fgs calibrate` on the simulator, without hardware.

The loop: `fgs capture env=sim` with the calibration board on the table (1280x960) -> every
camera's `T_world_cam` in capture.json perturbed by centimetres and degrees -> `fgs calibrate
--board-pose` -> the written extrinsics compared with the simulator's true camera poses
(within 2 mm and 0.2 degrees, every camera of the default rig). Hand-eye: the arm holds a board
at ten joint configurations (executed by the simulator's motors, the gripper pose measured
after each move), each written as a capture, then `fgs calibrate --hand-eye`. The one-camera
fallback gets its height and tilt from the table plane and keeps the given x, y and heading.
Every bad input names its camera and leaves the manifest byte for byte as it was.
"""

from __future__ import annotations

import copy
import json
import math
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest
import yaml
from scipy.spatial.transform import Rotation

from fgs_core.testing.presets import preset

pytest.importorskip("cv2")
pytest.importorskip("pybullet")

pytestmark = pytest.mark.sim

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
CONF = os.path.join(REPO, "conf")

# the simulator's default board (fgs_sim.config.CalibrationBoardConfig), as fgs calibrate takes it
TABLE_BOARD = "11,8,0.05,0.035,DICT_4X4_50"
TABLE_BOARD_POSE = "0.165,-0.053,0.001,45"
# a smaller board held by the arm, face up 3 cm below the suction cup, centred on its axis
HELD_BOARD = dict(squares_x=7, squares_y=5, square_length_m=0.05, marker_length_m=0.035, dictionary="DICT_4X4_50")
HELD_TOOL_POSE = [-0.175, -0.125, 0.03, 0.0, 0.0, 0.0]
# ten arm configurations (UR5e, rad) that show the held board to at least two of the three
# default cameras each and turn it about different axes (chosen once by rendering candidates)
ARM_POSES = [
    [0.088, -1.203, 1.569, -2.033, -1.293, -0.149],
    [-0.098, -1.636, 2.057, -1.838, -1.51, 0.634],
    [0.12, -1.589, 2.02, -1.977, -1.117, -0.108],
    [-0.289, -1.299, 1.807, -2.167, -1.526, -0.422],
    [-0.002, -1.39, 1.924, -2.194, -1.553, 1.436],
    [-0.459, -1.572, 1.885, -1.401, -1.579, -0.617],
    [0.037, -1.263, 1.593, -1.844, -1.818, 1.25],
    [-0.355, -1.844, 2.119, -2.223, -1.384, -1.207],
    [-0.502, -1.208, 1.319, -1.384, -1.481, -1.38],
    [0.017, -1.439, 1.823, -1.606, -1.844, 0.526],
]
MAX_MM, MAX_DEG = 2.0, 0.2


def _env() -> dict:
    env = dict(os.environ)
    mods = [m for m in env.get("FGS_PLUGINS", "").split(",") if m]
    env["FGS_PLUGINS"] = ",".join(mods + ["fgs_recorded.plugin", "fgs_sim.plugin"])
    env["PYTHONPATH"] = os.pathsep.join([os.path.join(REPO, "plugins"), REPO, env.get("PYTHONPATH", "")])
    env.setdefault("OMP_NUM_THREADS", "1")
    return env


def _fgs_subprocess(*args: str, cwd: str) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-c", "from fgs_core.app.cli import main; main()", *args]
    return subprocess.run(cmd, cwd=cwd, env=_env(), capture_output=True, text=True, timeout=300)


def _manifest(folder) -> dict:
    with open(os.path.join(folder, "capture.json")) as fh:
        return json.load(fh)


def _poses(folder) -> dict[str, np.ndarray]:
    return {c["name"]: np.asarray(c["T_world_cam"], dtype=float) for c in _manifest(folder)["cameras"]}


def _true_cameras() -> dict[str, np.ndarray]:
    """The default rig's true camera poses, from the simulator's own configuration."""
    from fgs_sim.config import SimEnvConfig
    from fgs_sim.sensing import ring_camera_poses

    cfg = SimEnvConfig()
    poses = ring_camera_poses(cfg.camera_target, cfg.camera_distance_m, cfg.camera_height_m, cfg.camera_azimuths_deg)
    return {f"cam{i}": T for i, T in enumerate(poses[: cfg.num_cameras])}


def _error(T: np.ndarray, T_true: np.ndarray) -> tuple[float, float]:
    mm = float(np.linalg.norm(T[:3, 3] - T_true[:3, 3]) * 1000.0)
    deg = float(np.degrees(Rotation.from_matrix(T[:3, :3].T @ T_true[:3, :3]).magnitude()))
    return mm, deg


def _perturb(folder) -> dict[str, np.ndarray]:
    """Spoil every camera's T_world_cam in the manifest (2-3 cm, 1.5-2.5 deg), as an
    uncalibrated rig would report it; returns the spoiled poses."""
    m = _manifest(folder)
    rng = np.random.default_rng(7)
    out = {}
    for cam in m["cameras"]:
        axis = rng.normal(size=3)
        d = np.eye(4)
        d[:3, :3] = Rotation.from_rotvec(np.radians(rng.uniform(1.5, 2.5)) * axis / np.linalg.norm(axis)).as_matrix()
        d[:3, 3] = rng.uniform(0.015, 0.03, 3) * rng.choice([-1.0, 1.0], 3)
        T = np.asarray(cam["T_world_cam"], dtype=float) @ d
        cam["T_world_cam"] = T.tolist()
        out[cam["name"]] = T
    with open(os.path.join(folder, "capture.json"), "w") as fh:
        json.dump(m, fh, indent=1)
    return out


def _copy(src, dst) -> str:
    shutil.copytree(src, dst)
    return str(dst)


def _assert_untouched(folder, before: bytes, err: str) -> None:
    with open(os.path.join(folder, "capture.json"), "rb") as fh:
        assert fh.read() == before, "a failed calibration changed capture.json"
    assert not os.path.exists(os.path.join(folder, "capture.json.bak"))
    assert "Traceback" not in err
    assert err.strip().splitlines()[-1].startswith("fgs: error: nothing was written")


def _read(folder) -> bytes:
    with open(os.path.join(folder, "capture.json"), "rb") as fh:
        return fh.read()


# --------------------------------------------------------------------------- fixtures


@pytest.fixture(scope="module")
def board_capture(tmp_path_factory) -> str:
    """`fgs capture env=sim` at 1280x960 with the board on the table (seed 0)."""
    root = tmp_path_factory.mktemp("board_capture")
    out = root / "capture"
    proc = _fgs_subprocess("capture", "seed=0", "env.image_width=1280", "env.image_height=960",
                           "env.calibration_board.enabled=true", f"hydra.run.dir={out}", cwd=str(root))
    assert proc.returncode == 0, proc.stderr[-3000:]
    return str(out)


@pytest.fixture(scope="module")
def hand_eye_captures(tmp_path_factory):
    """Ten captures of the arm holding a board (640x480), each with the measured gripper pose,
    and the board's true pose on the gripper."""
    from fgs_core.types import JointTrajectory, Plan, PlanSegment
    from fgs_recorded.capture import write_capture
    from fgs_sim.board import tool_transform
    from fgs_sim.env import SimEnv

    with open(os.path.join(CONF, "task", "apple_to_bowl.yaml")) as fh:
        task = yaml.safe_load(fh)
    robot = preset("robot", "ur5e")
    root = tmp_path_factory.mktemp("hand_eye")
    board = dict(HELD_BOARD, enabled=True, tool_pose=HELD_TOOL_POSE)
    env = SimEnv(task=copy.deepcopy(task), robot=robot, image_width=640, image_height=480, depth_noise=False,
                 detection_noise=False, provide_masks=False, calibration_board=board)
    joints = tuple(robot["arm_joints"])
    dirs = []
    try:
        env.reset(0)
        for k, q in enumerate(ARM_POSES):
            q0 = env.joint_positions()
            duration = max(0.4, float(np.abs(np.asarray(q) - q0).max()) / 1.2)
            s = np.linspace(0.0, 1.0, 12)
            s = 3 * s**2 - 2 * s**3
            path = q0[None] + s[:, None] * (np.asarray(q) - q0)[None]
            obs = env.execute(Plan("ok", (PlanSegment("move", JointTrajectory(joints, np.linspace(0.0, duration, 12), path), "open"),)))
            assert np.allclose(obs.metadata["T_world_gripper"], env.tcp_pose())
            d = str(root / f"pose{k}")
            write_capture(obs, d, depth_format="npy")
            dirs.append(d)
    finally:
        env.close()
    return dirs, tool_transform(HELD_TOOL_POSE)


# --------------------------------------------------------------------------- mode A: the board at a known pose


def test_the_board_at_a_known_pose_recovers_every_camera(board_capture, tmp_path, calibrate_cli):
    cap = _copy(board_capture, tmp_path / "cap")
    spoiled = _perturb(cap)
    truth = _true_cameras()
    assert sorted(_poses(cap)) == sorted(truth) == ["cam0", "cam1", "cam2"]
    for name in truth:
        assert _error(spoiled[name], truth[name])[0] > 10.0  # the loop starts from a bad calibration
    before = _read(cap)

    code, out, err = calibrate_cli(cap, "--board", TABLE_BOARD, "--board-pose", TABLE_BOARD_POSE)
    assert code == 0, err
    got = _poses(cap)
    for name, T_true in truth.items():
        mm, deg = _error(got[name], T_true)
        assert mm <= MAX_MM and deg <= MAX_DEG, f"{name}: {mm:.2f} mm, {deg:.3f} deg from the true pose"
        line = next(x for x in out.splitlines() if x.startswith(f"{name}:"))
        rms = float(line.split("reprojection error ")[1].split(" px RMS")[0])
        assert 0.0 < rms < 0.5, line
    # the previous manifest is kept, and each camera records the pose it had
    with open(os.path.join(cap, "capture.json.bak"), "rb") as fh:
        assert fh.read() == before
    for cam in _manifest(cap)["cameras"]:
        rec = cam["calibration"]
        assert rec["method"] == "board_pose" and rec["corners"] >= 8
        assert np.allclose(rec["previous_T_world_cam"], spoiled[cam["name"]])
    # and the capture still loads
    from fgs_recorded.capture import read_capture

    obs = read_capture(cap, {"check_depth": False})
    assert np.allclose(obs.frames[0].camera.T_world_cam, got["cam0"], atol=1e-6)


def test_a_dry_run_prints_and_writes_nothing(board_capture, tmp_path, calibrate_cli):
    cap = _copy(board_capture, tmp_path / "cap")
    before = _read(cap)
    code, out, err = calibrate_cli(cap, "--board", TABLE_BOARD, "--board-pose", TABLE_BOARD_POSE, "--dry-run")
    assert code == 0, err
    assert _read(cap) == before and not os.path.exists(os.path.join(cap, "capture.json.bak"))
    assert out.strip().splitlines()[-1] == "dry run: nothing written"
    matrices = {x.split(":")[0]: np.asarray(json.loads(x.split("T_world_cam = ")[1])) for x in out.splitlines() if "T_world_cam = " in x}
    truth = _true_cameras()
    assert sorted(matrices) == sorted(truth)
    for name, T in matrices.items():
        assert _error(T, truth[name])[0] <= MAX_MM


# --------------------------------------------------------------------------- bad input


def test_a_board_not_found_names_each_camera_and_writes_nothing(board_capture, tmp_path, calibrate_cli):
    cap = _copy(board_capture, tmp_path / "cap")
    before = _read(cap)
    # the printed board is DICT_4X4_50; told it is DICT_5X5_100, no camera decodes a marker
    code, out, err = calibrate_cli(cap, "--board", "11,8,0.05,0.035,DICT_5X5_100", "--board-pose", TABLE_BOARD_POSE)
    assert code == 2
    lines = err.strip().splitlines()
    for name in ("cam0", "cam1", "cam2"):
        assert any(f"camera '{name}': board not found" in x for x in lines), err
    _assert_untouched(cap, before, err)


def test_too_few_corners_in_one_camera_writes_no_camera_at_all(board_capture, tmp_path, calibrate_cli):
    from fgs_calibrate.board import Board
    from fgs_calibrate.config import BoardSpec
    from fgs_recorded.capture import read_capture

    cap = _copy(board_capture, tmp_path / "cap")
    board = Board(BoardSpec.parse(TABLE_BOARD))
    found = {f.camera.name: board.detect(f.rgb).corners for f in read_capture(cap, {"check_depth": False}).frames}
    need = max(found.values())
    short = sorted(n for n, c in found.items() if c < need)
    assert short, f"every camera found {need} corners; the test needs one camera with fewer"
    before = _read(cap)
    code, out, err = calibrate_cli(cap, "--board", TABLE_BOARD, "--board-pose", TABLE_BOARD_POSE, "--min-corners", str(need))
    assert code == 2
    for name in short:
        assert f"camera '{name}': too few board corners: {found[name]} found, at least {need} needed" in err, err
    for name in set(found) - set(short):
        assert f"camera '{name}'" not in err  # it calibrated, yet nothing was written for it either
    _assert_untouched(cap, before, err)


def test_a_reprojection_error_above_the_limit_names_the_camera_and_writes_nothing(board_capture, tmp_path, calibrate_cli):
    cap = _copy(board_capture, tmp_path / "cap")
    before = _read(cap)
    code, out, err = calibrate_cli(cap, "--board", TABLE_BOARD, "--board-pose", TABLE_BOARD_POSE, "--max-error-px", "0.02")
    assert code == 2
    for name in ("cam0", "cam1", "cam2"):
        assert f"camera '{name}': reprojection error" in err and "above --max-error-px 0.02" in err, err
    _assert_untouched(cap, before, err)


def test_without_opencv_the_error_names_the_extra(monkeypatch, board_capture, calibrate_cli):
    monkeypatch.setitem(sys.modules, "cv2", None)  # import cv2 now raises ImportError
    code, out, err = calibrate_cli(board_capture, "--board", TABLE_BOARD, "--board-pose", TABLE_BOARD_POSE, "--dry-run")
    assert code == 2
    assert err.strip().startswith("fgs: error: fgs calibrate needs OpenCV: pip install 'forecast-gs[calibrate]'"), err
    from fgs_core.errors import ConfigError
    from fgs_sim.board import import_cv2

    with pytest.raises(ConfigError, match=r"env.calibration_board needs OpenCV: pip install 'forecast-gs\[calibrate\]'"):
        import_cv2()


def test_the_sim_board_option_is_checked_before_the_world_is_built():
    from fgs_core.errors import ConfigError
    from fgs_sim.env import SimEnv

    with open(os.path.join(CONF, "task", "apple_to_bowl.yaml")) as fh:
        task = yaml.safe_load(fh)
    with pytest.raises(ConfigError, match=r"env.calibration_board: unknown field\(s\) squares;"):
        SimEnv(task=task, calibration_board={"enabled": True, "squares": 5})
    with pytest.raises(ConfigError, match="a 13x10 board needs 65 markers but DICT_4X4_50 has 50"):
        SimEnv(task=task, calibration_board={"enabled": True, "squares_x": 13, "squares_y": 10})
    with pytest.raises(ConfigError, match=r"tool_pose \(\[x, y, z, roll_deg, pitch_deg, yaw_deg\]\): must be 6"):
        SimEnv(task=task, calibration_board={"enabled": True, "tool_pose": [0.0, 0.0, 0.1]})


def test_the_core_and_a_boardless_sim_never_import_opencv():
    code = (
        "import sys, yaml\n"
        "import fgs_core.app.cli, fgs_calibrate.plugin, fgs_calibrate.config, fgs_calibrate.calibrate\n"
        "from fgs_core.registry import get_plugin_system, register_configs\n"
        "from hydra import compose, initialize_config_module\n"
        "register_configs(get_plugin_system())\n"
        "with initialize_config_module(config_module='fgs_conf', version_base='1.3'):\n"
        "    cfg = compose('config', overrides=['env.calibration_board.squares_x=9'])\n"
        "from fgs_sim.env import SimEnv\n"
        f"task = yaml.safe_load(open({os.path.join(CONF, 'task', 'apple_to_bowl.yaml')!r}))\n"
        "env = SimEnv(task=task, robot=None, image_width=64, image_height=48)\n"
        "env.reset(0); env.close()\n"
        "assert 'cv2' not in sys.modules, 'cv2 was imported'\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], env=_env(), capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]


# --------------------------------------------------------------------------- the one-camera fallback


def test_the_table_fallback_takes_height_and_tilt_from_the_plane_and_keeps_the_given_xy_and_heading(board_capture, tmp_path, calibrate_cli):
    cap = _copy(board_capture, tmp_path / "cap")
    spoiled = _perturb(cap)
    truth = _true_cameras()["cam0"]
    # numbers a person measured with a tape: a few centimetres and a degree and a half off
    x, y, heading = 1.33, 0.02, 178.5
    code, out, err = calibrate_cli(cap, "--table-fallback", "--camera", "cam0", "--base-xy", f"{x},{y}", "--heading-deg", str(heading))
    assert code == 0, err
    assert "only as good as those numbers" in out
    got = _poses(cap)
    T = got["cam0"]
    assert T[0, 3] == pytest.approx(x, abs=1e-9) and T[1, 3] == pytest.approx(y, abs=1e-9)
    axis = T[:3, 2]
    assert math.degrees(math.atan2(axis[1], axis[0])) == pytest.approx(heading, abs=1e-6)
    # height and tilt (the two rotations a plane fixes) from the plane, against the truth
    assert abs(T[2, 3] - truth[2, 3]) * 1000.0 <= MAX_MM
    down = lambda M: math.degrees(math.asin(-M[2, 2]))  # noqa: E731 - optical axis below horizontal
    roll = lambda M: math.degrees(math.asin(M[2, 0]))  # noqa: E731 - image x axis above horizontal
    assert abs(down(T) - down(truth)) <= MAX_DEG and abs(roll(T) - roll(truth)) <= MAX_DEG
    assert abs(down(spoiled["cam0"]) - down(truth)) > 0.5 or abs(roll(spoiled["cam0"]) - roll(truth)) > 0.5
    # the other cameras keep their (spoiled) poses
    for name in ("cam1", "cam2"):
        assert np.allclose(got[name], spoiled[name])
    assert _manifest(cap)["cameras"][0]["calibration"]["method"] == "table_plane"


def test_the_table_fallback_needs_one_named_camera(board_capture, calibrate_cli):
    code, out, err = calibrate_cli(board_capture, "--table-fallback", "--base-xy", "1.35,0", "--heading-deg", "180", "--dry-run")
    assert code == 2 and "name it with --camera" in err and "cam0" in err


# --------------------------------------------------------------------------- mode B: hand-eye


def test_hand_eye_on_simulated_arm_poses_recovers_every_camera(hand_eye_captures, tmp_path, calibrate_cli):
    dirs, T_tcp_board = hand_eye_captures
    target = _copy(dirs[0], tmp_path / "scene")
    _perturb(target)
    code, out, err = calibrate_cli(target, "--board", "7,5,0.05,0.035,DICT_4X4_50", "--hand-eye", *dirs)
    assert code == 0, err
    truth = _true_cameras()
    got = _poses(target)
    cams = {c["name"]: c["calibration"] for c in _manifest(target)["cameras"]}
    for name, T_true in truth.items():
        mm, deg = _error(got[name], T_true)
        assert mm <= MAX_MM and deg <= MAX_DEG, f"{name}: {mm:.2f} mm, {deg:.3f} deg from the true pose"
        rec = cams[name]
        assert rec["method"] == "hand_eye" and 5 <= rec["poses"] <= len(dirs) and rec["rms_px"] < 0.6
        # the board's pose on the gripper comes out too (the mount a person would measure)
        assert _error(np.asarray(rec["T_gripper_board"]), T_tcp_board)[0] <= MAX_MM
    assert all(f"{n}: hand-eye, " in out for n in truth)


def test_hand_eye_bad_input_names_the_capture_or_camera(hand_eye_captures, board_capture, tmp_path, calibrate_cli):
    dirs, _ = hand_eye_captures
    target = _copy(dirs[0], tmp_path / "scene")
    before = _read(target)
    # a capture without the gripper's pose
    code, out, err = calibrate_cli(target, "--board", "7,5,0.05,0.035", "--hand-eye", *dirs[:4], board_capture)
    assert code == 2 and f"hand-eye capture {board_capture}: no gripper pose" in err, err
    _assert_untouched(target, before, err)
    # more poses asked for than any camera saw the board in
    code, out, err = calibrate_cli(target, "--board", "7,5,0.05,0.035", "--hand-eye", *dirs, "--min-poses", str(len(dirs) + 1))
    assert code == 2
    for name in ("cam0", "cam1", "cam2"):
        assert f"camera '{name}': the board was found in" in err and f"at least {len(dirs) + 1} needed" in err, err
    _assert_untouched(target, before, err)
