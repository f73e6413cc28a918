"""Grasps in clutter: contacts spread over the object's top, ranked by the room above it, and
the carried hull without the points under a touching neighbour (planner.grasp_spread,
planner.carried_trim_m)."""

from __future__ import annotations

import numpy as np
import pytest

from fgs_core.errors import ConfigError
from fgs_core.geometry.points import beneath_surface
from fgs_core.testing import scenes
from fgs_core.types import Candidate, Scene, SceneObject, TaskSpec
from fgs_planners.collision import carried_points
from fgs_planners.grasps import rising_clearance, spread_suction_grasps, suction_grasps


def _flat_box(centre, size, step=0.004):
    """Points on the top and sides of a box standing on the table (a camera's view: no bottom)."""
    cx, cy, cz = centre
    sx, sy, sz = size
    xs = np.arange(cx - sx / 2, cx + sx / 2 + 1e-9, step)
    ys = np.arange(cy - sy / 2, cy + sy / 2 + 1e-9, step)
    zs = np.arange(0.0, sz + 1e-9, step)
    top = np.array([[x, y, sz] for x in xs for y in ys])
    sides = [np.array([[x, y0, z] for x in xs for z in zs]) for y0 in (cy - sy / 2, cy + sy / 2)]
    sides += [np.array([[x0, y, z] for y in ys for z in zs]) for x0 in (cx - sx / 2, cx + sx / 2)]
    return np.vstack([top, *sides])


# a thin cutter 20 x 2.5 x 2 cm lying along x, and a box 4 x 6 x 9 cm standing 3 mm from its middle
CUTTER = _flat_box((0.5, 0.15, 0.0), (0.20, 0.025, 0.02))
NEIGHBOUR = _flat_box((0.5, 0.15 + 0.0125 + 0.003 + 0.03, 0.0), (0.04, 0.06, 0.09))


def _obj(oid, pts):
    return SceneObject(id=oid, label=oid.split("_")[0], points=pts, colors=np.full((len(pts), 3), 0.5),
                       indices=np.arange(len(pts)), label_scores={oid.split("_")[0]: 1.0})


def _scene():
    return Scene(objects=[_obj("cutter_0", CUTTER), _obj("box_0", NEIGHBOUR)], background=None,
                 workspace=scenes.WORKSPACE, table_height=0.0)


def test_spread_grasps_go_where_the_neighbour_leaves_room():
    alone = spread_suction_grasps(CUTTER, None, tilts_deg=[], tilt_directions=0)
    assert alone[0].kind == "top@c" and np.allclose(alone[0].contact[:2], [0.5, 0.15], atol=0.005)
    kinds = {g.kind for g in alone}
    # along the cutter at half its half-length; across it the offsets are under 8 mm: left out
    assert kinds == {"top@c", "top@a-0.50c+0.00", "top@a+0.50c+0.00"}
    # every contact lies on the cutter's top
    assert all(abs(g.contact[2] - 0.02) < 0.004 for g in alone)
    near = spread_suction_grasps(CUTTER, NEIGHBOUR, tilts_deg=[], tilt_directions=0, tool_radius=0.025)
    best = near[0]
    assert abs(best.contact[0] - 0.5) > 0.03  # along the cutter, away from the box's side
    centre = next(g for g in near if g.kind == "top@c")
    assert centre.clearance < 0 < best.clearance
    # the one-contact grasps of planner=placo's default sit at the centre, beside the box
    assert np.allclose(suction_grasps(CUTTER, NEIGHBOUR)[0].contact[:2], [0.5, 0.15], atol=0.005)


def test_rising_clearance_ignores_what_is_lower():
    low = np.array([[0.51, 0.0, 0.01]])
    high = np.array([[0.55, 0.0, 0.2]])
    p = np.array([0.5, 0.0, 0.03])
    assert rising_clearance(p, low, 0.03) == np.inf
    assert np.isclose(rising_clearance(p, np.vstack([low, high]), 0.03), 0.05)


def test_carried_points_drop_what_lies_under_a_neighbour():
    keep = carried_points(CUTTER, NEIGHBOUR, 0.01)
    assert keep.sum() < len(CUTTER)
    dropped = CUTTER[~keep]
    # only the cutter's edge facing the box, within 1 cm of it, goes
    assert np.all(dropped[:, 1] > 0.15 + 0.0125 + 0.003 - 0.01 - 1e-9)
    assert np.all(np.abs(dropped[:, 0] - 0.5) < 0.02 + 0.01 + 1e-9)
    assert carried_points(CUTTER, None, 0.01).all()
    # a neighbour lower than the cutter's top takes only the cutter's side points below its own
    low = carried_points(CUTTER, NEIGHBOUR[NEIGHBOUR[:, 2] < 0.011], 0.01)
    assert low.sum() > keep.sum() and np.all(CUTTER[~low][:, 2] < 0.011 - 0.003 + 1e-9)
    assert carried_points(CUTTER, NEIGHBOUR[NEIGHBOUR[:, 2] < 0.011], 0.01, rise=0.02).all()


# a soap 7 x 5 x 3 cm on a coaster 11 x 11 x 1 cm whose mask took some of the soap's top and
# sides (the edge pixels of multi_swap_coasters): the stray points stand on the soap
COASTER = _flat_box((0.5, 0.0, 0.0), (0.11, 0.11, 0.01))
SOAP = _flat_box((0.5, 0.0, 0.0), (0.07, 0.05, 0.03)) + np.array([0.0, 0.0, 0.01])
SOAP = SOAP[SOAP[:, 2] > 0.0101]  # the soap's sides from the coaster's top up
STRAYS = SOAP[(SOAP[:, 0] > 0.53) | (SOAP[:, 1] > 0.02)][::3]


def test_neighbour_points_beneath_an_objects_surface_are_its_own():
    coaster = np.vstack([COASTER, STRAYS])
    mine = beneath_surface(coaster, SOAP, 0.01)
    assert mine[len(COASTER):].all()  # the strays on the soap's top and sides
    body = COASTER[mine[: len(COASTER)]]
    assert len(body) and np.all(np.abs(body[:, 0] - 0.5) < 0.035 + 0.01 + 1e-9)  # the coaster's top under and beside the soap
    assert not mine[: len(COASTER)].all()  # the coaster's rim away from the soap stays an obstacle
    # a block standing on the soap, and a neighbour's wall above the soap's top, are no part of it
    on_top = _flat_box((0.5, 0.0, 0.0), (0.04, 0.04, 0.03)) + np.array([0.0, 0.0, 0.04])
    assert not beneath_surface(on_top[on_top[:, 2] > 0.04 + 0.003 + 1e-9], SOAP, 0.01).any()
    wall = NEIGHBOUR[NEIGHBOUR[:, 2] > 0.02 + 0.003 + 1e-9]
    assert not beneath_surface(wall, CUTTER, 0.01).any()
    assert not beneath_surface(np.zeros((0, 3)), SOAP, 0.01).any()


def test_a_soap_whose_coaster_holds_its_edge_points_is_picked(planners, home):
    default, _ = planners
    scene = Scene(objects=[_obj("soap_0", SOAP), _obj("coaster_0", np.vstack([COASTER, STRAYS]))], background=None,
                  workspace=scenes.WORKSPACE, table_height=0.0)
    task = TaskSpec(instruction="move the soap", object_id="soap_0", reference_ids=(), relations=())
    T = np.eye(4)
    T[:3, 3] = [0.0, -0.3, -0.01]
    plan = default.plan(scene, task, Candidate(object_id="soap_0", T=T), home)
    assert plan.status == "ok", plan.diagnostics.get("message")
    assert plan.diagnostics["neighbour_points_given"] >= len(STRAYS)


@pytest.fixture(scope="module")
def planners(ur5e):
    from fgs_planners.placo_planner import PlacoPlanner

    robot = vars(ur5e).copy()
    return PlacoPlanner(robot=robot), PlacoPlanner(robot=robot, grasp_spread=True, max_grasps=24, carried_trim_m=0.01)


def test_a_cutter_beside_a_box_plans_only_with_the_clutter_grasps(planners, home):
    default, clutter = planners
    scene = _scene()
    task = TaskSpec(instruction="move the cutter", object_id="cutter_0", reference_ids=("box_0",), relations=())
    T = np.eye(4)
    T[1, 3] = -0.3
    cand = Candidate(object_id="cutter_0", T=T)
    before = default.plan(scene, task, cand, home)
    assert before.status == "collision", before.diagnostics.get("message")
    after = clutter.plan(scene, task, cand, home)
    assert after.status == "ok", after.diagnostics.get("message")
    g = after.diagnostics["grasp"]
    assert abs(g["contact"][0] - 0.5) > 0.03 and g["kind"].startswith("top@")
    assert after.diagnostics["carried_points_trimmed"] > 0


def test_bad_clutter_options_are_config_errors(ur5e):
    from fgs_planners.placo_planner import PlacoPlanner

    with pytest.raises(ConfigError, match="carried_trim_m"):
        PlacoPlanner(robot=vars(ur5e).copy(), carried_trim_m=-0.01)
    with pytest.raises(ConfigError, match="grasp_along"):
        PlacoPlanner(robot=vars(ur5e).copy(), grasp_spread=True, grasp_along=[])
