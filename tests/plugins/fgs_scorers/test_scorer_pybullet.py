"""scorer=pybullet: a physics check in a private world built from the reconstructed points."""

import pytest

pytest.importorskip("pybullet")

from scorer_helpers import place

from fgs_core.testing import scenes
from fgs_core.testing.suites import ScorerSuite
from fgs_scorers.physics import PyBulletScorer

pytestmark = pytest.mark.sim


class TestPyBulletSuite(ScorerSuite):
    @pytest.fixture
    def component(self):
        s = PyBulletScorer()
        yield s
        s.close()


def test_stable_placements_stay_and_unstable_ones_move():
    scene = scenes.make_tabletop_scene()
    task = scenes.apple_in_bowl_task(scene)
    cube = scene.object("cube_0").centroid
    pb = PyBulletScorer()
    try:
        s = pb.score(scene, task, [
            place(scene, "apple_0", [0.5, -0.12], z_bottom=0.013),  # in the bowl
            place(scene, "apple_0", [0.7, 0.3], z_bottom=0.003),  # on the table
            place(scene, "apple_0", [0.5, -0.12 + 0.08 + 0.02], z_bottom=0.062),  # half off the rim
            place(scene, "apple_0", [cube[0], cube[1] + 0.025 + 0.01], z_bottom=0.052),  # off the cube's edge
        ])
    finally:
        pb.close()
    assert s[0].feasible and s[0].terms["Phi_physics"] < 0.01
    assert s[1].feasible and s[1].terms["Phi_physics"] < 0.01
    assert not s[2].feasible and s[2].terms["Phi_physics"] > 0.05 and "unstable in physics" in s[2].reason
    assert not s[3].feasible and s[3].terms["physics_shift_m"] > 0.02


def test_the_private_world_is_not_the_default_client():
    import pybullet as p

    scene = scenes.make_tabletop_scene()
    task = scenes.apple_in_bowl_task(scene)
    pb = PyBulletScorer()
    pb.score(scene, task, [place(scene, "apple_0", [0.5, -0.12], z_bottom=0.013)])
    try:
        assert pb._cid is not None and p.isConnected(physicsClientId=pb._cid)
        n_bodies = p.getNumBodies(physicsClientId=pb._cid)
        assert n_bodies >= 3  # the table, the moved object and the reconstructed others
    finally:
        pb.close()
    assert pb._cid is None
