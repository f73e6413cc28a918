"""Configs of the planners (dataclasses only; nothing heavy is imported here).

Every planner is built as ``Planner(robot=<RobotConfig fields>, **fields)``. Distances in
metres, angles in radians unless the name ends in ``_deg``, times in seconds.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from fgs_core.options import finite, in_range, non_negative, positive


@dataclass
class PlacoPlannerConfig:
    """``planner=placo``: suction grasps from the object's points, placo IK for the waypoints
    (pre-grasp, grasp, lift, pre-place, place, retreat), Cartesian lines near the object and
    joint-space lines between; a colliding plan is reported as status ``collision``."""

    _target_: str = "fgs_planners.placo_planner.PlacoPlanner"
    package_dirs: list[str] = field(default_factory=list)  # searched for package:// meshes
    ik_restarts: int = non_negative(4)  # extra IK seeds after the current state (home, home turned, random)
    ik_max_iterations: int = positive(60)
    ik_position_tolerance: float = non_negative(1.0e-4)  # m
    ik_orientation_tolerance: float = non_negative(1.0e-3)  # rad
    unreachable_distance: float = non_negative(0.02)  # m: an IK miss larger than this is "unreachable", else "no_ik"
    pregrasp_height: float = positive(0.10)  # m back along the approach axis
    press_depth: float = non_negative(0.005)  # m the cup is pushed into the surface so it makes contact
    # guarded probe (suction): if the cup has not sealed at the grasp, go on down this far along
    # the approach (at most to the object's mid-height) until it seals, then back; 0 = no probe
    probe_depth: float = non_negative(0.015)
    probe_velocity_scale: float = in_range(0.1, 0.0, 1.0, lo_open=True)  # of the joint limits, for the probe's slow descent
    lift_height: float = positive(0.15)  # m straight up after grasping, and above the place pose
    place_gap: float = non_negative(0.008)  # m above the forecast pose where the object is released
    retreat_height: float = non_negative(0.10)  # m back along the tool axis after release
    grasp_hold_s: float = non_negative(0.3)
    release_hold_s: float = non_negative(0.3)
    tilts_deg: list[float] = in_range(None, 0.0, 90.0, hi_open=True, factory=lambda: [15.0, 30.0])  # tilted grasp alternatives
    tilt_directions: int = positive(4)
    max_grasps: int = positive(9)  # grasps tried, best ranked first
    # grasps in clutter (off in the published presets; experiment=clutter turns them on):
    # spread the suction contacts over the object's top on a grid of its footprint's principal
    # axes (fractions of the half-extent, 5th-95th percentile) and rank them by the xy room
    # around the tool and wrist from the other objects' points that rise above the contact
    # (fgs_planners.grasps.spread_suction_grasps); false: the one contact at the top's centre
    grasp_spread: bool = False
    grasp_along: list[float] = in_range(None, -1.0, 1.0, factory=lambda: [0.0, -0.5, 0.5])  # fractions of the long half-extent
    grasp_across: list[float] = in_range(None, -1.0, 1.0, factory=lambda: [0.0, -0.5, 0.5])  # fractions of the narrow half-extent
    grasp_wrist_radius: float = non_negative(0.06)  # m of room wanted around the approach line above the tool's back end
    grasp_offset_cost: float = non_negative(2.0)  # ranking cost per metre of the contact off the top's centre
    # m: points of the object to move that lie (in xy, within this radius) under points of
    # another object are left out of the carried object's hull (the base of a touching
    # neighbour the reconstruction gave to the object, or its edge against the neighbour), so
    # a straight lift past a touching neighbour is not a collision; 0: the hull of all points
    carried_trim_m: float = non_negative(0.0)
    contact_radius: float = non_negative(0.015)  # m around the object's xy centre used for the contact height
    z_percentile: float = in_range(90.0, 0.0, 100.0)  # of z over those points: the contact height (robust to noise)
    cartesian_step: float = positive(0.01)  # m between IK points on straight lines
    max_joint_step: float = positive(0.3)  # rad: larger jumps between IK points on a line are rejected
    dt: float = positive(0.02)  # s between trajectory samples
    velocity_scale: float = in_range(1.0, 0.0, 1.0, lo_open=True)  # fraction of robot.max_joint_velocity/acceleration, in (0, 1]
    check_collisions: bool = True  # validate the path against the reconstructed scene (python-fcl)
    collision_margin: float = non_negative(0.005)  # m of padding on the scene's obstacles
    voxel_size: float = positive(0.01)  # m: object points become boxes of at most this size (tight to the points)
    tool_radius: float = non_negative(0.02)  # m: the suction tool as a capsule from the tool frame to the TCP
    tool_length: float = finite(-1.0)  # m; <= 0: the TCP offset's length
    contact_tolerance: float = non_negative(0.02)  # m near the grasp/place where tool/object contact is expected
    collision_resolution: float = positive(0.01)  # rad (max joint step) when checking a path densely
    self_filter: float = finite(0.02)  # m: scene points this close to the arm at the start are the arm itself (< 0: off)
    max_opening: float = non_negative(0.08)  # m, parallel gripper (robot.gripper=parallel): the jaws' full opening
    finger_depth: float = non_negative(0.02)  # m below the object's top where the jaws close
    finger_clearance: float = non_negative(0.01)  # m on each side of the object when the jaws open
    max_planning_time_s: float = positive(5.0)  # for one candidate, all grasps together; then status "timeout"
    seed: int = non_negative(0)  # random IK restarts


@dataclass
class OmplPlannerConfig(PlacoPlannerConfig):
    """``planner=ompl``: the placo waypoints, every free move planned by OMPL in joint space
    (collision-checked against the reconstructed scene, the object attached while carried),
    simplified, densely revalidated and time-parameterised."""

    _target_: str = "fgs_planners.ompl_planner.OmplPlanner"
    ompl_planner: str = "RRTConnect"  # RRTConnect, RRT, RRTstar, PRM, KPIECE1, BKPIECE1, LBKPIECE1, EST, SBL, BITstar
    time_limit_s: float = positive(1.0)  # per free move
    simplify_time_s: float = non_negative(0.1)
    ompl_resolution: float = positive(0.03)  # rad between OMPL's motion checks (the result is rechecked at collision_resolution)
    joint_window: float = non_negative(3.14159)  # rad: each joint searched within [min(start, goal) - w, max + w] and its limits
    always_plan: bool = True  # plan every free move with OMPL, even when the straight line is free


@dataclass
class PlacoOmplPlannerConfig(OmplPlannerConfig):
    """``planner=placo_ompl`` (the default): like ``ompl`` but a free move keeps the straight
    joint line when it is collision-free and calls OMPL only when it is not."""

    _target_: str = "fgs_planners.ompl_planner.PlacoOmplPlanner"
    always_plan: bool = False
