"""detector=geometric on a finite table over a wider floor, with furniture behind and beside it:
the table is found without an exact table_height, what stands beyond its edge is dropped (and
exposed for the detections picture), a camera rolled 10 degrees keeps its tabletop out of the
objects, and the bad inputs end in one line."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from fgs_core.errors import ObservationError
from fgs_core.geometry.support_plane import SupportPlaneError
from fgs_core.testing.scenes import look_at_camera
from fgs_core.testing.tables import TABLE_XY, oblique_cameras, rolled, room_observation
from fgs_detectors.geometric import GeometricDetector


def _owner(inst, truth, n=12):
    votes = np.zeros(n)
    for m, t in zip(inst.masks, truth):
        if m is not None:
            votes += np.bincount(t[m] + 2, minlength=n)
    return int(votes.argmax()) - 2


def test_the_table_is_found_and_what_stands_beyond_its_edge_is_dropped():
    obs, truth = room_observation(oblique_cameras(640, 480), table_height=0.04)  # the prior 4 cm off
    seg = GeometricDetector().segment(obs)
    assert abs(seg.table_height) < 0.003
    assert set(seg.support_planes) == {0, 1} and all(abs(sp.height) < 0.003 for sp in seg.support_planes.values())
    poly = seg.table_polygon
    assert poly.ndim == 2 and poly.shape[1] == 2 and len(poly) >= 4
    (x0, x1), (y0, y1) = TABLE_XY
    assert poly[:, 0].min() > x0 - 0.03 and poly[:, 0].max() < x1 + 0.03 and poly[:, 1].max() < y1 + 0.03
    # the cabinet behind the far edge, standing above the table, is dropped, not an object
    d = seg.dropped_points
    assert d.shape[1] == 3 and len(d) == len(seg.dropped_frames) and np.isin(seg.dropped_frames, [0, 1]).all()
    assert np.count_nonzero((d[:, 0] > 1.15) & (d[:, 2] > 0.05)) > 500
    owners = [_owner(inst, truth) for inst in seg.instances]
    assert sorted(o for o in owners if o >= 0)[:3] == [0, 1, 2], owners
    assert all(o in (0, 1, 2) for o in owners), owners  # nothing of the cabinet, chair, floor or table
    assert all(np.asarray(inst.points)[:, 0].max() < x1 + 0.02 for inst in seg.instances)


@pytest.mark.parametrize("roll", [10.0, -10.0])
def test_a_camera_rolled_ten_degrees_does_not_make_its_tabletop_an_object(roll):
    cam = look_at_camera("cam0", [-0.35, -0.25, 0.6], [0.5, 0.0, 0.0], width=640, height=480, fov_deg=60)
    obs, truth = room_observation([rolled(cam, roll)], reported=[cam])  # the pose misses the roll
    seg = GeometricDetector().segment(obs)
    sp = seg.support_planes[0]
    assert sp.chosen.tilt_deg > 5.0
    owners = [_owner(inst, truth) for inst in seg.instances]
    assert -1 not in owners and owners, owners  # no piece of the table is an object
    assert set(owners) == {0, 1, 2}, owners  # the objects, and nothing of the cabinet beyond the edge
    assert all(len(inst.points) < 20000 for inst in seg.instances)


def test_no_plane_that_could_be_the_table_lists_the_candidates():
    cam = look_at_camera("cam0", [-0.35, -0.25, 0.6], [0.5, 0.0, 0.0], width=320, height=240, fov_deg=60)
    obs, _ = room_observation([rolled(cam, 0.0)], reported=[rolled(cam, 0.0)])
    tilted = cam.T_world_cam.copy()
    from scipy.spatial.transform import Rotation

    tilted[:3, :3] = Rotation.from_euler("x", 35, degrees=True).as_matrix() @ tilted[:3, :3]
    bad = dataclasses.replace(obs, frames=(dataclasses.replace(obs.frames[0], camera=dataclasses.replace(cam, T_world_cam=tilted)),))
    with pytest.raises(SupportPlaneError, match=r"no plane could be the table; candidates: plane at z .* m \(") as e:
        GeometricDetector().segment(bad)
    assert "tilted" in str(e.value) and "m^2" in str(e.value) and "\n" not in str(e.value)


def test_a_pose_that_puts_the_table_above_the_camera_is_refused():
    obs, _ = room_observation(oblique_cameras()[:1])
    f = obs.frames[0]
    flip = np.diag([1.0, -1.0, -1.0, 1.0]) @ f.camera.T_world_cam
    bad = dataclasses.replace(obs, frames=(dataclasses.replace(f, camera=dataclasses.replace(f.camera, T_world_cam=flip)),))
    with pytest.raises(SupportPlaneError, match="puts the table above the camera"):
        GeometricDetector().segment(bad)


@pytest.mark.parametrize("scale", [1e-3, 1e3])
def test_depth_in_the_wrong_unit_names_depth_scale(scale):
    obs, _ = room_observation(oblique_cameras()[:1])
    f = obs.frames[0]
    bad = dataclasses.replace(obs, frames=(dataclasses.replace(f, depth=f.depth * scale),))
    with pytest.raises(ObservationError, match="depth_scale") as e:
        GeometricDetector().segment(bad)
    assert "\n" not in str(e.value)


def test_support_options_are_checked():
    from fgs_core.errors import ConfigError

    with pytest.raises(ConfigError, match="detector.support has no option tilt"):
        GeometricDetector(support={"tilt": 3})
    assert GeometricDetector(support={"max_tilt_deg": 20}).support_options.max_tilt_deg == 20
