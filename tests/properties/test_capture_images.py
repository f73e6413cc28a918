"""Property test of a capture's image files (issue 32): a colour, depth or mask PNG with bytes
replaced, inserted or cut anywhere - its header's width and height included - loads or is one
``ObservationError`` line, never another exception and never a decoded giant."""

from __future__ import annotations

import json
import os
import struct
import warnings

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fgs_core.errors import FgsError

EXAMPLES = min(400, int(os.environ.get("FGS_PROPERTY_EXAMPLES", "1500")))  # a whole capture read each
SETTINGS = settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])


@pytest.fixture(scope="module")
def capture(tmp_path_factory):
    from fgs_core.testing.frames import make_observation
    from fgs_recorded.capture import write_capture

    folder = tmp_path_factory.mktemp("cap_images")
    write_capture(make_observation()[0], str(folder), instruction="put the ball on the box")
    m = json.loads((folder / "capture.json").read_text())
    files = [c["rgb"] for c in m["cameras"]] + [c["depth"] for c in m["cameras"]] + [d["mask"] for c in m["cameras"] for d in c.get("detections") or []]
    return folder, {f: (folder / f).read_bytes() for f in files}


@st.composite
def damage(draw, data: bytes):
    op = draw(st.sampled_from(["size", "size", "replace", "insert", "cut"]))
    if op == "size":  # the IHDR's width and height (bytes 16..24 of a PNG)
        w = draw(st.one_of(st.integers(0, 2**31 - 1), st.sampled_from([0, 1, 20000, 65535, 2**31 - 1])))
        h = draw(st.one_of(st.integers(0, 2**31 - 1), st.sampled_from([0, 1, 20000, 65535, 2**31 - 1])))
        return data[:16] + struct.pack(">II", w, h) + data[24:]
    at = draw(st.integers(0, len(data)))
    if op == "cut":
        return data[:at]
    junk = draw(st.binary(min_size=1, max_size=16))
    return data[:at] + junk + data[at + (len(junk) if op == "replace" else 0):]


@SETTINGS
@given(data=st.data())
def test_a_damaged_image_loads_or_is_one_line(capture, data):
    from fgs_recorded.capture import read_capture

    folder, originals = capture
    name = data.draw(st.sampled_from(sorted(originals)))
    path = folder / name
    path.write_bytes(data.draw(damage(originals[name])))
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            obs = read_capture(str(folder))
        assert all(f.rgb.size <= 3 * 50_000_000 for f in obs.frames)
    except FgsError as exc:
        assert str(exc).isprintable(), str(exc)
    finally:
        path.write_bytes(originals[name])
