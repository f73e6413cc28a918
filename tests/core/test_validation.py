"""The observation checks every representation runs: frames named, the problem said."""

import dataclasses

import numpy as np
import pytest

from fgs_core.errors import ObservationError
from fgs_core.testing.frames import make_observation
from fgs_core.validation import validate_observation


@pytest.fixture(scope="module")
def obs():
    return make_observation()[0]


def _with_frame(obs, i, **changes):
    frames = list(obs.frames)
    frames[i] = dataclasses.replace(frames[i], **changes)
    return dataclasses.replace(obs, frames=tuple(frames))


def test_a_valid_observation_passes(obs):
    validate_observation(obs)


def test_two_frames_naming_one_camera_are_refused(obs):
    cam = dataclasses.replace(obs.frames[1].camera, name=obs.frames[0].camera.name)
    with pytest.raises(ObservationError, match=rf"frames 0 and 1 both name their camera '{obs.frames[0].camera.name}'"):
        validate_observation(_with_frame(obs, 1, camera=cam))


@pytest.mark.parametrize("value, message", [(np.inf, "infinite values"), (-np.inf, "infinite values"), (-0.5, "negative values")])
def test_infinite_or_negative_depth_is_refused_and_nan_is_missing(obs, value, message):
    depth = np.array(obs.frames[0].depth, dtype=np.float32)
    depth[:5, :5] = value
    with pytest.raises(ObservationError, match=f"frame 0 .*{message}"):
        validate_observation(_with_frame(obs, 0, depth=depth))
    depth[:5, :5] = np.nan
    validate_observation(_with_frame(obs, 0, depth=depth))


def test_a_slightly_scaled_rotation_prints_enough_digits_to_see_it(obs):
    cam = obs.frames[0].camera
    T = np.array(cam.T_world_cam, dtype=float)
    T[:3, :3] *= 1.001
    with pytest.raises(ObservationError, match=r"det 1\.003"):
        validate_observation(_with_frame(obs, 0, camera=dataclasses.replace(cam, T_world_cam=T)))
