"""sampler=free_space: candidates on the free cells of the target region, with real scorers."""


import numpy as np
import pytest

from fgs_core.geometry.placement import object_geometry, polygon_signed_distance
from fgs_core.testing import scenes
from fgs_core.testing.suites import SamplerSuite
from fgs_samplers.free_space import FreeSpaceSampler
from fgs_samplers.samplers import UniformSampler


class TestFreeSpaceSuite(SamplerSuite):
    @pytest.fixture
    def component(self):
        return FreeSpaceSampler()


def _centroids(scene, cands):
    c = scene.object("apple_0").centroid
    return np.array([x.T[:3, :3] @ c + x.T[:3, 3] for x in cands])


@pytest.fixture(scope="module")
def scorer():
    pytest.importorskip("fcl")
    from fgs_scorers.composite import CompositeScorer

    return CompositeScorer()


def test_a_packed_table_with_one_pocket_gets_its_candidates_there(scorer):
    scene, task = scenes.make_packed_scene(pocket_deg=75.0), scenes.next_to_task()
    cands = FreeSpaceSampler().sample(scene, task, 64, np.random.default_rng(0))
    d = _centroids(scene, cands)[:, :2] - scene.object("bowl_0").centroid[:2]
    ang = np.degrees(np.arctan2(d[:, 1], d[:, 0]))
    assert np.all(np.abs(ang - 75.0) < 25.0)  # all in the gap of the ring, on the bowl's left
    assert all(c.provenance["free"] for c in cands)
    feasible = sum(s.feasible for s in scorer.score(scene, task, cands))
    assert feasible == 64
    # the region samplers spread theirs over the whole band: most land in a cube
    spread = UniformSampler().sample(scene, task, 64, np.random.default_rng(0))
    assert sum(s.feasible for s in scorer.score(scene, task, spread)) < 32


def test_the_pocket_moves_with_the_layout():
    task = scenes.next_to_task()
    for pocket in (15.0, 225.0):
        scene = scenes.make_packed_scene(pocket_deg=pocket)
        d = _centroids(scene, FreeSpaceSampler().sample(scene, task, 32, np.random.default_rng(1)))[:, :2] - [0.5, 0.0]
        ang = np.degrees(np.arctan2(d[:, 1], d[:, 0]))
        assert np.all(np.abs((ang - pocket + 180) % 360 - 180) < 25.0)


def test_no_room_still_gives_n_candidates_and_says_none_was_free(scorer):
    scene, task = scenes.make_packed_scene(pocket_deg=None), scenes.next_to_task()
    s = FreeSpaceSampler()
    cands = s.sample(scene, task, 16, np.random.default_rng(0))
    assert len(cands) == 16 and not any(c.provenance["free"] for c in cands)
    assert not any(x.feasible for x in scorer.score(scene, task, cands))
    room = s.describe_room(scene, task)
    assert room["free_m2"] == 0 and room["region_m2"] > 0.02
    assert set(room["occupied_by"]) <= {f"cube_{k}" for k in range(12)} | {"bowl_0"}
    assert sum(v for k, v in room["occupied_by"].items() if k.startswith("cube_")) > 0.5 * room["occupied_m2"]


def test_inside_a_container_the_container_is_no_obstacle():
    scene = scenes.make_tabletop_scene()
    task = scenes.apple_in_bowl_task(scene)
    cands = FreeSpaceSampler().sample(scene, task, 32, np.random.default_rng(0))
    assert all(c.provenance["free"] for c in cands)
    surf = scene.object("bowl_0").supports[0]
    apple = object_geometry(scene.object("apple_0"), 0.0)
    assert np.all(polygon_signed_distance(surf.polygon, _centroids(scene, cands)[:, :2]) <= -0.5 * apple.radius)


def test_candidates_keep_the_clearance_from_neighbours():
    scene, task = scenes.make_packed_scene(pocket_deg=75.0), scenes.next_to_task()
    s = FreeSpaceSampler(clearance_m=0.01)
    cands = s.sample(scene, task, 16, np.random.default_rng(2))
    apple = object_geometry(scene.object("apple_0"), 0.0)
    from fgs_core.geometry.placement import candidate_geometry, footprint_clearance

    g = candidate_geometry(apple, np.stack([c.T for c in cands]))
    for o in scene.objects[2:]:
        gap = footprint_clearance(g.polygon, object_geometry(o, 0.0).polygon)
        wanted = np.array([c.provenance["clearance_m"] for c in cands])
        assert np.all(gap >= wanted - 1e-6), o.id


def test_bad_options_are_refused():
    from fgs_core.errors import ConfigError

    with pytest.raises(ConfigError, match="cell_m=0.0: must be greater than 0"):
        FreeSpaceSampler(cell_m=0.0)
    with pytest.raises(ConfigError, match="yaw_steps=0: must be greater than 0"):
        FreeSpaceSampler(yaw_steps=0)


def test_on_a_finite_table_no_candidate_leaves_its_measured_edge():
    # the bowl's rim is 4 cm from the table's far edge (x 0.62); the workspace goes on to x 0.85
    task = scenes.next_to_task()
    finite = scenes.with_finite_table(scenes.make_tabletop_scene(), x=(0.15, 0.62), y=(-0.3, 0.3))
    unbounded = scenes.make_tabletop_scene()  # no background: the workspace is the table
    radius = object_geometry(finite.object("apple_0"), 0.0).radius

    def far_x(scene):
        cands = FreeSpaceSampler().sample(scene, task, 64, np.random.default_rng(0))
        return _centroids(scene, cands)[:, 0].max()

    assert far_x(unbounded) > 0.62  # the band reaches past where the table ends
    assert far_x(finite) <= 0.62 - radius + 0.011  # the apple stays wholly on the table (one cell of slack)
