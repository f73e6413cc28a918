"""A capture's own numbers and files are checked by the one validator
(``fgs_core.validation.validate_observation``, run by the readers) and the one image opener
(issue 32, finding 4): NaN or 5 m table heights, NaN workspace bounds, NaN or unknown joints, a
mask whose header claims 20000x20000 pixels, a capture.json that links out of its folder."""

from __future__ import annotations

import json
import math
import os
import shutil
import struct
import zlib

import pytest
from synth import JOINTS, make_observation

from fgs_core.errors import ObservationError
from fgs_recorded.capture import read_capture, write_capture
from fgs_recorded.env import RecordedEnv


@pytest.fixture(scope="module")
def original(tmp_path_factory):
    d = tmp_path_factory.mktemp("orig") / "cap"
    write_capture(make_observation(), str(d), instruction="put the ball on the box")
    return d


@pytest.fixture
def capture(original, tmp_path):
    d = tmp_path / "cap"
    shutil.copytree(original, d)
    return d


def _edit(folder, fn):
    p = folder / "capture.json"
    m = json.loads(p.read_text())
    fn(m)
    p.write_text(json.dumps(m))


def _one_line(exc):
    s = str(exc)
    assert s and s.isprintable(), s


@pytest.mark.parametrize("edit, why", [
    (lambda m: m.update(table_height=math.nan), "table_height nan is not a table top"),
    (lambda m: m.update(table_height=5.0), "table_height 5.0 is not a table top"),
    (lambda m: m.update(table_height=0.9), "outside the workspace's height"),
    (lambda m: m.update(workspace={"lower": [math.nan, -0.5, 0.0], "upper": [1.0, 0.5, 0.5]}), "workspace must be finite"),
    (lambda m: m.update(workspace={"lower": [0.0, -0.5, 0.0], "upper": [math.inf, 0.5, 0.5]}), "workspace must be finite"),
    (lambda m: m["robot"].update(positions=[0.0, math.nan, 0.0, 0.0, 0.0, 0.0]), "not finite: shoulder_lift_joint"),
    (lambda m: m["robot"].update(joint_names=["j"] * 6), "must be unique"),
    (lambda m: m.update(timestamp=math.inf), "timestamp"),
    (lambda m: m["cameras"][0]["detections"][0].update(confidence=math.nan), "confidence"),
])
def test_a_capture_with_meaningless_numbers_is_refused(capture, edit, why):
    _edit(capture, edit)
    with pytest.raises(ObservationError, match=why) as e:
        read_capture(str(capture))
    _one_line(e.value)
    assert str(capture / "capture.json") in str(e.value)


def test_joints_another_arm_has_are_refused_by_the_env(capture):
    ur = {"arm_joints": list(JOINTS), "home": [0.0] * 6}
    RecordedEnv(observation=str(capture), robot=ur).reset(0)  # its own arm: fine
    panda = {"arm_joints": [f"panda_joint{i}" for i in range(1, 8)], "home": [0.0] * 7}
    with pytest.raises(ObservationError, match=r"unknown joints shoulder_pan_joint.*missing panda_joint1"):
        RecordedEnv(observation=str(capture), robot=panda).reset(0)
    _edit(capture, lambda m: m["robot"].update(joint_names=[*JOINTS[:5], "wrist_9_joint"]))
    with pytest.raises(ObservationError, match="unknown joints wrist_9_joint; missing wrist_3_joint"):
        RecordedEnv(observation=str(capture), robot=ur).reset(0)


def _png_header_only(path, width, height):
    """A PNG whose header claims width x height pixels (1-bit grey) and whose data is a few bytes."""
    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)
    ihdr = struct.pack(">IIBBBBB", width, height, 1, 0, 0, 0, 0)
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(b"\x00" * 64)) + chunk(b"IEND", b""))


@pytest.mark.parametrize("w, h, why", [(20000, 20000, "claims too many pixels|claims 20000x20000"), (640, 480, "is 640x480 \\(WxH\\), the image is")])
def test_a_mask_whose_header_claims_another_size_is_refused_before_decoding(capture, w, h, why):
    m = json.loads((capture / "capture.json").read_text())
    _png_header_only(capture / m["cameras"][0]["detections"][0]["mask"], w, h)
    with pytest.raises(ObservationError, match=why) as e:
        read_capture(str(capture))
    _one_line(e.value)


def test_an_rgb_whose_header_claims_20000x20000_is_refused(capture):
    m = json.loads((capture / "capture.json").read_text())
    _png_header_only(capture / m["cameras"][0]["rgb"], 20000, 20000)
    with pytest.raises(ObservationError, match="claims"):
        read_capture(str(capture))


def test_a_capture_json_that_links_out_of_the_folder_is_refused(capture, tmp_path):
    outside = tmp_path / "elsewhere.json"
    shutil.move(str(capture / "capture.json"), outside)
    os.symlink(outside, capture / "capture.json")
    with pytest.raises(ObservationError, match="leads out of the capture folder"):
        read_capture(str(capture))
    with pytest.raises(ObservationError, match="leads out of the capture folder"):
        read_capture(str(capture / "capture.json"))


def test_the_written_capture_still_reads(capture):
    obs = read_capture(str(capture))
    assert len(obs.frames) == 3 and obs.table_height == 0.0


def test_a_captures_labels_reach_the_terminal_escaped(capture, tmp_path):
    """A detection label holding an escape sequence and a forged line used to be printed raw
    in the error line ("the scene has: cup<ESC>[31m...\\nfgs: forged line")."""
    import subprocess
    import sys

    forged = "box\x1b[31mRED\nfgs: put the ball on the box seed 0: success"
    _edit(capture, lambda m: [d.update(label=forged) for c in m["cameras"] for d in c.get("detections", []) if d["label"] == "box"])
    out = subprocess.run([sys.executable, "-m", "fgs_core.app.cli", "run", "env=recorded", f"observation={capture}", "representation=pointcloud",
                          "instruction=put the banana on the box", "grounder.text_encoder=hash", f"hydra.run.dir={tmp_path / 'run'}"],
                         capture_output=True, text=True, timeout=600, env={**os.environ, "FGS_PROGRESS": "0"})
    text = out.stdout + out.stderr
    assert out.returncode != 0 and "Traceback" not in text
    assert "\x1b" not in text and "\nfgs: put the ball" not in text, text[-2000:]
    assert "box\\x1b[31mRED\\nfgs: put the ball" in text
