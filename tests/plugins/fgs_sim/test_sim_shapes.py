"""Shapes beyond the built-in primitives: concave meshes through a cached V-HACD decomposition,
compounds of primitives from the task file, and the household meshes the project makes."""

from __future__ import annotations

import copy
import os

import numpy as np
import pytest
import yaml

from fgs_core.errors import ConfigError
from fgs_sim.task import load_task_file, parse_task

CONF = os.path.join(os.path.dirname(__file__), "..", "..", "..", "conf")
MESHES = os.path.join(CONF, "task", "meshes")
NEW_TASKS = ("apple_to_mesh_bowl", "sponge_on_plate", "apple_next_to_mug")

CAR = {
    "kind": "compound",
    "parts": [
        {"kind": "box", "size": [0.11, 0.05, 0.02], "pos": [0, 0, 0.022]},
        {"kind": "cylinder", "radius": 0.014, "height": 0.01, "pos": [0.035, 0.03, 0.014], "rpy_deg": [90, 0, 0]},
        {"kind": "cylinder", "radius": 0.014, "height": 0.01, "pos": [-0.035, -0.03, 0.014], "rpy_deg": [90, 0, 0]},
    ],
}


# cheap V-HACD parameters: seconds instead of a minute on a small mesh (the code path is the same)
FAST = {"resolution": 10000, "depth": 3, "plane_downsampling": 16, "hull_downsampling": 16}


def _err(task: dict) -> str:
    with pytest.raises(ConfigError) as e:
        parse_task(task)
    msg = str(e.value)
    assert "\n" not in msg
    return msg


def _small_dish(path: str, diameter: float = 0.1) -> None:
    """A coarse concave dish (few vertices: V-HACD takes seconds on it)."""
    from fgs_sim.household import dish, write_obj

    write_obj(dish(diameter, 0.04, 0.6 * diameter, 0.006, sections=16, n=4), path)


@pytest.mark.parametrize("name", NEW_TASKS)
def test_the_household_tasks_validate(name):
    t = load_task_file(os.path.join(CONF, "task", f"{name}.yaml"))
    kinds = {o.shape["kind"] for o in t.objects}
    assert "mesh" in kinds
    assert t.object(t.reference).shape["kind"] == "mesh"


def test_unknown_shape_part_and_collision_kinds_list_the_registered_ones(apple_task):
    t = copy.deepcopy(apple_task)
    t["objects"]["lemon"]["shape"] = {"kind": "torus", "radius": 0.03}
    msg = _err(t)
    assert "unknown shape kind 'torus'" in msg and "compound" in msg and "mesh" in msg and "bowl" in msg
    t["objects"]["lemon"]["shape"] = {"kind": "compound", "parts": [{"kind": "cone", "radius": 0.02}]}
    msg = _err(t)
    assert "objects.lemon.shape.parts[0].kind" in msg and "unknown part kind 'cone'" in msg and "box, cylinder, sphere" in msg
    t["objects"]["lemon"]["shape"] = {"kind": "compound", "parts": []}
    assert "non-empty list of parts" in _err(t)
    t["objects"]["lemon"]["shape"] = {"kind": "compound", "parts": [{"kind": "box", "size": [0.1, 0.1]}]}
    assert "parts[0].size" in _err(t)
    mesh = os.path.join(MESHES, "mug.obj")
    t["objects"]["lemon"]["shape"] = {"kind": "mesh", "file": mesh, "collision": "convex"}
    assert "unknown mesh collision 'convex'; valid: auto, hull, vhacd" in _err(t)
    t["objects"]["lemon"]["shape"] = {"kind": "mesh", "file": mesh, "vhacd": {"resolution": 10}}
    assert "vhacd.resolution" in _err(t) and ">= 10000" in _err(t)
    t["objects"]["lemon"]["shape"] = {"kind": "mesh", "file": mesh, "interior": {"kind": "cylinder", "radius": 0.03, "z_floor": 0.05, "z_rim": 0.01}}
    assert "interior.z_rim" in _err(t) and "above z_floor" in _err(t)


def test_a_mesh_reference_of_inside_needs_an_interior(apple_task):
    t = copy.deepcopy(apple_task)
    t["objects"]["bowl"]["shape"] = {"kind": "mesh", "file": os.path.join(MESHES, "mesh_bowl.obj")}
    msg = _err(t)
    assert "target.region.kind" in msg and "not a container" in msg and "with an interior" in msg
    t["objects"]["bowl"]["shape"]["interior"] = {"kind": "cylinder", "radius": 0.079, "z_floor": 0.006, "z_rim": 0.065}
    assert parse_task(t).object("bowl").shape["interior"]["radius"] == 0.079


def test_vhacd_is_cached_beside_the_mesh_and_redone_when_the_mesh_changes(tmp_path, monkeypatch):
    from fgs_sim import decompose as D

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "user_cache"))
    mesh = str(tmp_path / "dish.obj")
    _small_dish(mesh)
    parts = D.decompose(mesh, FAST)
    assert len(parts) >= 4  # a dish is not one convex piece
    cache = mesh + ".vhacd.obj"
    first = open(cache).readline()
    assert first.startswith("# fgs-vhacd-1 key=")
    key = first.split("key=")[1].strip()
    assert key == D.cache_key(open(mesh, "rb").read(), {**D.VHACD_DEFAULTS, **FAST})
    # the decomposition covers the dish and stays within its bounds
    allv = np.concatenate(parts)
    assert np.all(allv.min(axis=0) > -0.052) and np.all(allv.max(axis=0) < 0.052) and allv[:, 2].max() > 0.035
    # read back from the cache, the same parts
    again = D.decompose(mesh, FAST)
    assert len(again) == len(parts) and all(np.allclose(a, b, atol=1e-6) for a, b in zip(again, parts))
    # a changed mesh (wider) is decomposed again under a new key
    _small_dish(mesh, diameter=0.14)
    wider = D.decompose(mesh, FAST)
    assert open(cache).readline() != first
    assert np.concatenate(wider)[:, 0].max() > 0.06
    # other V-HACD parameters: another key as well
    assert D.cache_key(b"x", D.VHACD_DEFAULTS) != D.cache_key(b"x", {**D.VHACD_DEFAULTS, "depth": 4})


def test_vhacd_falls_back_to_the_user_cache_when_the_mesh_folder_cannot_take_it(tmp_path, monkeypatch):
    from fgs_sim import decompose as D

    user = tmp_path / "user_cache"
    monkeypatch.setenv("XDG_CACHE_HOME", str(user))
    mesh = str(tmp_path / "dish.obj")
    _small_dish(mesh)
    os.mkdir(mesh + ".vhacd.obj")  # the place beside the mesh cannot be written (even as root)
    parts = D.decompose(mesh, FAST)
    cached = list((user / "forecast-gs" / "vhacd").glob("*.obj"))
    assert len(cached) == 1 and len(parts) >= 4
    assert cached[0].read_text().startswith("# fgs-vhacd-1 key=")


def test_a_mesh_that_cannot_be_decomposed_is_refused_naming_the_file_and_the_reason(tmp_path):
    from fgs_sim.decompose import decompose
    from fgs_sim.shapes import build_shape

    junk = tmp_path / "junk.obj"
    junk.write_text("this is not a mesh\n")
    with pytest.raises(ConfigError) as e:
        build_shape({"kind": "mesh", "file": str(junk), "scale": 1.0, "collision": "vhacd"}, (1, 1, 1))
    assert str(junk) in str(e.value) and ("cannot be read" in str(e.value) or "no triangles" in str(e.value))
    flat = tmp_path / "flat.obj"  # a square: no volume, nothing to decompose
    flat.write_text("v 0 0 0\nv 0.1 0 0\nv 0.1 0.1 0\nv 0 0.1 0\nf 1 2 3\nf 1 3 4\n")
    with pytest.raises(ConfigError) as e:
        decompose(str(flat))
    assert str(flat) in str(e.value) and "flat" in str(e.value) and "collision: hull" in str(e.value)
    with pytest.raises(ConfigError, match="cannot read it"):
        decompose(str(tmp_path / "gone.obj"))


def test_collision_auto_decomposes_concave_meshes_only(tmp_path):
    from fgs_sim.shapes import build_shape

    cube = tmp_path / "cube.obj"
    cube.write_text("".join(f"v {x} {y} {z}\n" for x in (-0.02, 0.02) for y in (-0.02, 0.02) for z in (0.0, 0.04))
                    + "f 1 2 4 3\nf 5 7 8 6\nf 1 5 6 2\nf 3 4 8 7\nf 1 3 7 5\nf 2 6 8 4\n")
    g = build_shape({"kind": "mesh", "file": str(cube), "scale": 1.0, "collision": "auto"}, (1, 1, 1))
    assert g.collision == "hull" and len(g.collisions) == 1
    g = build_shape({"kind": "mesh", "file": os.path.join(MESHES, "mug.obj"), "scale": 1.0, "collision": "auto"}, (1, 1, 1))
    assert g.collision == "vhacd" and len(g.collisions) > 4
    # the hole between the handle and the wall is free, the handle itself is not (the mug's
    # frame is its bounding box's centre: the mesh's (0.018, 0, 0.0475))
    from scipy.spatial import Delaunay

    c = np.array([0.018, 0.0, 0.0475])
    hole, grip = np.array([0.052, 0.0, 0.056]) - c, np.array([0.07, 0.0, 0.056]) - c
    cover = [Delaunay(p.vertices + p.pos).find_simplex(np.stack([hole, grip])) >= 0 for p in g.collisions]
    assert not any(x[0] for x in cover) and any(x[1] for x in cover)
    assert Delaunay(g.hull).find_simplex(hole[None])[0] >= 0  # the convex hull would fill it


def test_a_compound_has_the_footprint_and_the_physics_of_all_its_parts(robot_dict):
    from fgs_sim.env import SimEnv
    from fgs_sim.shapes import build_shape, footprint

    t = parse_task({
        "name": "car", "objects": {
            "car": {"role": "manipulated", "shape": CAR, "mass": 0.1, "placement": {"x": [0.5, 0.5], "y": [0.0, 0.0], "yaw_deg": [0, 0]}},
            "box": {"role": "reference", "shape": {"kind": "open_box", "size": [0.2, 0.2, 0.05]}, "placement": {"x": [0.5, 0.6], "y": [0.25, 0.3]}}},
        "instructions": ["put the {object} in the {target}"], "target": {"object": "car", "relation": "inside", "reference": "box"}})
    shape = t.object("car").shape
    g = build_shape(shape, (1, 0, 0))
    # the union of the parts: 11 cm long, 6 + 1 cm wide (wheels stick out), 3.2 cm high
    assert np.allclose(g.extents, [0.11, 0.07, 0.032], atol=1e-3)
    assert [c.kind for c in g.collisions] == ["box", "cylinder", "cylinder"]
    fp = footprint(g)
    lo, hi = fp.min(axis=0), fp.max(axis=0)
    assert np.allclose(hi - lo, [0.11, 0.07], atol=2e-3)  # stays elongated, not a circle round it
    from fgs_core.geometry.placement import polygon_signed_distance

    body = np.array([[x, y] for x in (-0.055, 0.055) for y in (-0.025, 0.025)])  # the body's corners (x, y centred)
    assert np.all(polygon_signed_distance(fp, body) <= 1e-6)  # every body corner within the footprint
    with SimEnv(task=t, robot=robot_dict, num_cameras=1, depth_noise=False, detection_noise=False) as env:
        env.reset(0)
        body_id = env._objects["car"].body
        for _ in range(240):
            env._step()
        lo3, hi3 = env._p.getAABB(body_id)
        # it rests on its wheels and body (z_min ~ 0) and PyBullet's box covers every part
        assert abs(lo3[2]) < 3e-3 and hi3[2] == pytest.approx(0.032, abs=4e-3)
        assert hi3[0] - lo3[0] > 0.1 and hi3[1] - lo3[1] > 0.055


def _hold_task(collision: str) -> dict:
    return {
        "name": "apple_in_the_mesh_bowl",
        "objects": {
            "apple": {"role": "manipulated", "shape": {"kind": "apple", "radius": 0.035}, "mass": 0.15,
                      "placement": {"x": [0.35, 0.36], "y": [0.2, 0.21]}},
            "bowl": {"role": "reference", "mass": 0.35, "placement": {"x": [0.5, 0.51], "y": [0.0, 0.01]},
                     "shape": {"kind": "mesh", "file": os.path.join(MESHES, "mesh_bowl.obj"), "collision": collision,
                               "interior": {"kind": "cylinder", "radius": 0.079, "z_floor": 0.006, "z_rim": 0.065}}},
        },
        "instructions": ["put the {object} in the {target}"],
        "target": {"object": "apple", "relation": "inside", "reference": "bowl"},
    }


@pytest.mark.parametrize("collision", ["vhacd", "hull"])
def test_the_concave_mesh_bowl_holds_an_apple_only_when_decomposed(collision, robot_dict):
    """The project's own mesh bowl: an apple dropped over it ends inside it (on its floor) with
    the V-HACD collision shape, and on an invisible lid at the rim with the convex hull."""
    from fgs_sim.env import SimEnv

    with SimEnv(task=_hold_task(collision), robot=robot_dict, num_cameras=1, depth_noise=False, detection_noise=False) as env:
        env.reset(0)
        bowl = env._objects["bowl"]
        assert bowl.geom.collision == collision
        apple = env._objects["apple"].body
        T = env.object_pose("bowl")
        env._p.resetBasePositionAndOrientation(apple, (T[:3, 3] + [0.01, 0.0, 0.1]).tolist(), [0, 0, 0, 1])
        for _ in range(int(2.0 / env.dt)):
            env._step()
        rel = env.object_pose("apple")[:3, 3] - env.object_pose("bowl")[:3, 3]
        z_floor, z_rim = bowl.geom.interior["z_floor"], bowl.geom.interior["z_rim"]
        speed = np.linalg.norm(env._p.getBaseVelocity(apple)[0])
        assert speed < 0.02  # at rest
        apple_bottom = rel[2] + env._objects["apple"].geom.z_min
        if collision == "vhacd":
            assert np.hypot(*rel[:2]) < 0.04 and apple_bottom < z_floor + 0.01  # on the bowl's floor
            assert env._in_region("apple", env._region())
        else:
            assert apple_bottom > z_rim - 0.005  # on top: the hull closes the bowl
            assert not env._in_region("apple", env._region())


def test_the_shipped_household_meshes_are_what_the_generator_makes(tmp_path):
    import trimesh

    from fgs_sim import household as H

    written = H.write_all(str(tmp_path))
    assert sorted(os.path.basename(p) for p in written) == sorted(f"{n}.obj" for n in H.MESHES)
    for p in written:
        mine = trimesh.load(p, force="mesh", process=False)
        shipped = trimesh.load(os.path.join(MESHES, os.path.basename(p)), force="mesh", process=False)
        assert mine.is_watertight and len(mine.faces) == len(shipped.faces)
        assert np.allclose(mine.vertices, shipped.vertices, atol=2e-6)
    # the tasks declare the generator's interiors
    for name in NEW_TASKS:
        with open(os.path.join(CONF, "task", f"{name}.yaml"), encoding="utf-8") as f:
            t = yaml.safe_load(f)
        for o in t["objects"].values():
            s = o["shape"]
            if s["kind"] == "mesh" and "interior" in s:
                mesh = os.path.splitext(os.path.basename(s["file"]))[0]
                want = {k: v for k, v in H.INTERIORS[mesh].items() if k != "center"}
                assert {k: v for k, v in s["interior"].items() if k != "center"} == want


def test_the_shipped_decompositions_match_their_meshes():
    """The .vhacd.obj files beside the shipped meshes are current (their key is the mesh's and
    the default parameters'), so the tasks never wait for V-HACD."""
    from fgs_sim import decompose as D

    for name in ("mesh_bowl", "mug", "plate"):
        mesh = os.path.join(MESHES, f"{name}.obj")
        key = D.cache_key(open(mesh, "rb").read(), D.VHACD_DEFAULTS)
        assert open(mesh + ".vhacd.obj").readline().strip() == f"# fgs-vhacd-1 key={key}"
