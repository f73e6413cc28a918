"""Configuration of the simulated world (``env=sim``): dataclasses only, no heavy imports.

Units: metres, seconds, radians unless a field name says ``_deg``; forces in newtons.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar, Optional

from fgs_core.options import finite, in_range, non_negative, positive


@dataclass
class DepthNoiseConfig:
    """A structured-light depth sensor (Kinect/RealSense-like) applied to rendered depth.

    The projector ``baseline_m`` to the right of the camera casts shadows (missing depth)
    beside nearer surfaces. Axial noise has standard deviation ``sigma_base_m + sigma_quad_m * (z - sigma_ref_depth_m)**2``
    (the Nguyen et al. 2012 model); pixels at depth discontinuities larger than
    ``edge_threshold_m`` drop out with ``edge_dropout_prob``; ``hole_rate`` small holes per pixel
    of radius ``hole_radius_px``; independent pixel dropout ``pixel_dropout_prob``; depths outside
    ``[min_range_m, max_range_m]`` are missing. Missing depth is 0.
    """

    sigma_base_m: float = non_negative(0.0012)
    sigma_quad_m: float = non_negative(0.0019)
    sigma_ref_depth_m: float = positive(0.4)
    lateral_sigma_px: float = non_negative(0.4)
    baseline_m: float = non_negative(0.05)  # projector to camera, along the image's +u axis (shadows)
    max_shadow_px: int = non_negative(12)
    edge_threshold_m: float = non_negative(0.025)
    edge_dropout_prob: float = in_range(0.6, 0.0, 1.0)
    hole_rate: float = non_negative(1.5e-4)
    hole_radius_px: list[int] = non_negative(factory=lambda: [1, 3], pair=True)
    pixel_dropout_prob: float = in_range(0.002, 0.0, 1.0)
    min_range_m: float = non_negative(0.15)
    max_range_m: float = positive(3.0)
    option_order: ClassVar[tuple[tuple[str, str], ...]] = (("min_range_m", "max_range_m"),)


@dataclass
class DetectionNoiseConfig:
    """Noise on the simulator's instance masks and labels, per object and camera.

    ``miss_prob``: a visible object is not detected; masks are eroded or dilated by up to
    ``max_mask_morph_px`` pixels; ``wrong_label_prob``: the label is replaced by another label of
    the task's vocabulary; confidences are uniform in ``confidence_range``. Objects with fewer
    than ``min_visible_px`` visible pixels are never detected (noise or not).
    """

    miss_prob: float = in_range(0.03, 0.0, 1.0)
    max_mask_morph_px: int = non_negative(1)
    wrong_label_prob: float = in_range(0.02, 0.0, 1.0)
    confidence_range: list[float] = in_range(None, 0.0, 1.0, factory=lambda: [0.7, 0.99], pair=True)
    min_visible_px: int = non_negative(20)


@dataclass
class CalibrationBoardConfig:
    """A ChArUco calibration board drawn in the world, for ``fgs calibrate``
    (``env.calibration_board.enabled=true``; needs OpenCV: ``pip install 'forecast-gs[calibrate]'``,
    imported only when enabled).

    The board is OpenCV's ``CharucoBoard((squares_x, squares_y), square_length_m,
    marker_length_m, dictionary)`` (``dictionary`` an ArUco name such as ``DICT_4X4_50``). Its
    frame is OpenCV's: the origin at the top-left corner of the board's image, x along the
    image's top edge, y down its left edge, z into the board (away from the printed face).

    ``pose`` = ``[x, y, z, yaw_deg]``: the board lies face up with its origin at (x, y, z) in the
    world (z: the height of the printed face) and its x axis turned ``yaw_deg`` about the
    vertical from the world's +x (counter-clockwise seen from above); its y axis then points at
    yaw - 90 degrees. The default puts a 0.55 m x 0.40 m board (11 x 8 squares of 5 cm) in the
    middle of the workspace (its centre at x 0.5, y 0), turned 45 degrees so that its edges run
    obliquely across the pixel grid of every default camera: the renderer does not
    anti-alias, so an edge along a pixel row lands on a pixel boundary and biased every
    corner of that row by up to half a pixel (measured: 3.8 mm of camera position).

    ``tool_pose`` = ``[x, y, z, roll_deg, pitch_deg, yaw_deg]``: the board is held by the arm
    instead, rigidly at this pose in the tool-centre-point frame (``SimEnv.tcp_pose()``;
    extrinsic x-y-z angles, as a URDF's rpy), and ``pose`` is unused. Every observation then
    carries the measured tool-centre-point pose as ``metadata["T_world_gripper"]`` (4x4, the
    world is the robot base frame), as a real arm's controller reports it, for
    ``fgs calibrate --hand-eye``.

    The board is drawn only (no collision shape: the objects stand as they would without it),
    as a texture of ``texture_px_per_m`` pixels per metre.
    """

    enabled: bool = False
    squares_x: int = positive(11)
    squares_y: int = positive(8)
    square_length_m: float = positive(0.05)
    marker_length_m: float = positive(0.035)
    dictionary: str = "DICT_4X4_50"
    pose: list[float] = finite(factory=lambda: [0.165, -0.053, 0.001, 45.0], length=4)
    tool_pose: Optional[list[float]] = finite(None)
    texture_px_per_m: float = positive(4000.0)


@dataclass
class ClutterConfig:
    """A cluttered real table (``env=sim_clutter``; off unless ``enabled``): the task's objects plus
    seeded clutter on a finite, textured table with its edges in view, a tiled floor below it,
    furniture beside it, and cameras drawn per trial. Every draw is seeded by the trial.

    Scene: ``num_objects`` = [min, max] objects in all (the task's included; clutter fills the
    rest from ``fgs_sim.clutter.CATALOGUE``, leaving out kinds whose label shares a word with the
    task's labels or synonyms); per scene ``stacked`` [min, max] pairs stacked (a can on a tin, a
    box on a box), ``inside`` [min, max] small objects inside a clutter container (never in the
    task's own), ``same_colour`` [min, max] pairs of one plain colour side by side; each other
    clutter object is slid against its nearest neighbour with ``touching_prob`` (to within
    ``touching_gap_m``); ``specials`` (``marker``, ``clear_bottle``, ``black_bag``) each join with
    ``special_prob``. ``textures``: printed labels, two-tone and patterned surfaces (false: plain
    colours). A layout whose goal loses its room (``fgs_sim.goal_room``) sheds the clutter nearest
    the reference until it has room again.

    Table: its top is z = 0 (``obs.table_height`` keeps meaning that), ``table_x`` and
    ``table_y`` its extent (m, world), ``table_height_m`` above the floor; ``furniture``: a chair
    beside the right edge (its back above the table), a cabinet beside the left edge, a low
    cart with a carton beyond the far edge, a second, lower table behind the robot.
    ``workspace_pad_m``: the observation's workspace reaches this far beyond the table's far and
    side edges (a generous user's box, so things beyond the table are inside it) and
    ``workspace_pad_below_m`` below its top. Clutter keeps ``edge_margin_m`` inside the edges
    and out of the robot's base (x < ``min_x``).

    Cameras (replacing the fixed ring): per trial and camera, azimuth = ``camera_azimuths_deg``
    plus a uniform jitter of +-``camera_azimuth_jitter_deg``, looking down at an elevation drawn
    from ``camera_elevation_deg``, from a slant range drawn from ``camera_range_m``, at the
    table point ``camera_target`` moved by up to ``camera_target_jitter_m``, rolled about the
    optical axis by up to +-``camera_roll_deg``.

    Depth on dark objects (the black bag: a low infrared return) drops out with
    ``dark_dropout_prob`` per pixel in blobs, the rest noisier by ``dark_noise_m``; on clear
    ones (the bottle) it drops with ``transparent_dropout_prob`` and the rest reads the surface
    behind it, up to ``transparent_behind_m`` farther.
    """

    enabled: bool = False
    num_objects: list[int] = positive(factory=lambda: [6, 14], pair=True)
    stacked: list[int] = non_negative(factory=lambda: [1, 2], pair=True)
    inside: list[int] = non_negative(factory=lambda: [0, 1], pair=True)
    same_colour: list[int] = non_negative(factory=lambda: [1, 1], pair=True)
    touching_prob: float = in_range(0.75, 0.0, 1.0)
    touching_gap_m: float = non_negative(0.002)
    specials: list[str] = field(default_factory=lambda: ["marker", "clear_bottle", "black_bag"])
    special_prob: float = in_range(0.7, 0.0, 1.0)
    textures: bool = True
    table_x: list[float] = finite(factory=lambda: [-0.12, 0.82], pair=True)
    table_y: list[float] = finite(factory=lambda: [-0.42, 0.42], pair=True)
    table_height_m: float = non_negative(0.75)
    furniture: bool = True
    workspace_pad_m: float = non_negative(0.25)
    workspace_pad_below_m: float = non_negative(0.05)
    edge_margin_m: float = non_negative(0.03)
    min_x: float = finite(0.15)
    camera_azimuth_jitter_deg: float = non_negative(15.0)
    camera_elevation_deg: list[float] = in_range(None, 0.0, 90.0, factory=lambda: [25.0, 50.0], pair=True)
    camera_range_m: list[float] = positive(factory=lambda: [1.15, 1.5], pair=True)
    camera_target: list[float] = finite(factory=lambda: [0.45, 0.0, 0.0], length=3)
    camera_target_jitter_m: float = non_negative(0.05)
    camera_roll_deg: float = non_negative(10.0)
    dark_dropout_prob: float = in_range(0.6, 0.0, 1.0)
    dark_noise_m: float = non_negative(0.01)
    transparent_dropout_prob: float = in_range(0.75, 0.0, 1.0)
    transparent_behind_m: float = non_negative(0.08)


@dataclass
class SimEnvConfig:
    """The PyBullet table-top world with a suction-tool arm, cameras and a task from ``conf/task``.

    Cameras look at ``camera_target`` from ``camera_distance_m`` (horizontal) and
    ``camera_height_m`` at azimuths ``camera_azimuths_deg`` (about the vertical through the
    target, 0 = +x, in front of the robot); the first ``num_cameras`` are used. The evaluation
    camera is separate and never part of an ``Observation``.
    """

    _target_: str = "fgs_sim.env.SimEnv"
    image_width: int = positive(320)
    image_height: int = positive(240)
    num_cameras: int = positive(3)
    camera_fov_deg: float = in_range(50.0, 0.0, 180.0, lo_open=True, hi_open=True)  # vertical field of view
    camera_azimuths_deg: list[float] = finite(factory=lambda: [0.0, 115.0, -115.0, 180.0])
    camera_distance_m: float = non_negative(0.85)
    camera_height_m: float = non_negative(0.7)
    camera_target: list[float] = finite(factory=lambda: [0.5, 0.0, 0.02], length=3)
    near_m: float = positive(0.05)
    far_m: float = positive(4.0)
    option_order: ClassVar[tuple[tuple[str, str], ...]] = (("near_m", "far_m"),)  # the renderer's clipping planes
    # calibration error of the reported extrinsics (the images are rendered from the true poses):
    # per trial and camera, a seeded offset of this standard deviation (0 = perfectly calibrated)
    calibration_noise_m: float = non_negative(0.0)
    calibration_noise_deg: float = non_negative(0.0)
    eval_camera_eye: list[float] = finite(factory=lambda: [1.15, -0.55, 0.75], length=3)
    eval_camera_target: list[float] = finite(factory=lambda: [0.5, 0.0, 0.0], length=3)
    eval_image_width: int = positive(640)
    eval_image_height: int = positive(480)
    robot_visual: str = "collision"  # draw the arm with its collision meshes (fast) or "full" meshes
    depth_noise: bool = True
    depth_noise_model: DepthNoiseConfig = field(default_factory=DepthNoiseConfig)
    detection_noise: bool = True
    detection_noise_model: DetectionNoiseConfig = field(default_factory=DetectionNoiseConfig)
    # false: frames come without instance masks, as from a real camera (env=sim_nomask); the
    # true masks stay inside the env, for labeller=sim (the stand-in for a vision-language model)
    provide_masks: bool = True
    # pairs of objects placed in contact (gap <= touching_gap_m) after the seeded layout, by
    # object name or role (manipulated, reference, distractor: the first object of that role)
    touching_pairs: list[list[str]] = field(default_factory=list)
    touching_gap_m: float = non_negative(0.002)
    # a layout whose goal has no room (no free spot beside the reference passes the goal's
    # test: fgs_sim.goal_room) is drawn again; false keeps every first draw
    require_goal_room: bool = True
    # several goals (fgs_sim.goals): after a step's release, with this probability the object
    # just released is nudged step_nudge_m (m) sideways in a seeded direction, as an apple that
    # rolls; 0 (the default) never nudges. env=sim_nudge sets 0.3
    step_nudge_probability: float = in_range(0.0, 0.0, 1.0)
    step_nudge_m: float = non_negative(0.04)
    # several goals: after a step's release the arm drives back to robot.home (a joint-space
    # move through the motors, collisions checked as for a plan) before the world is observed
    # again, so the new views see the arm where the first ones did; false (the default) observes
    # with the arm where the step's retreat left it
    reobserve_from_home: bool = False
    # physics
    physics_hz: int = positive(240)
    solver_iterations: int = positive(50)
    reset_settle_s: float = non_negative(0.5)  # objects come to rest before the first observation
    release_settle_s: float = non_negative(1.0)  # free settling after execution, before the stability window
    settle_time_s: float = non_negative(1.0)  # the stability window of the success test
    post_segment_hold_s: float = non_negative(0.1)  # the arm converges on each segment's last waypoint
    # arm control (position control through the joint motors)
    position_gain: float = non_negative(0.3)
    velocity_gain: float = non_negative(1.0)
    max_velocity_ratio: float = positive(1.2)  # refuse trajectories faster than this times the URDF limits
    start_tolerance_rad: float = non_negative(0.1)  # a segment must start within this of the measured joints
    # suction tool on robot.tool_frame; the cup's tip is robot.tcp_offset
    suction_cup_radius_m: float = positive(0.018)
    suction_contact_distance_m: float = non_negative(0.004)  # the cup seals within this gap (bellows compliance)
    suction_seal_gap_m: float = non_negative(0.01)  # the surface under the cup's centre must be this close (bellows)
    suction_max_angle_deg: float = in_range(45.0, 0.0, 90.0)  # ... and this square to the cup's axis
    suction_max_force_n: float = non_negative(40.0)
    slip_distance_m: float = non_negative(0.015)  # an attached object this far from its attach pose has slipped
    # collisions of the arm (and the cup) with the table or objects other than the grasped one
    collision_force_threshold_n: float = non_negative(5.0)
    stop_on_collision: bool = True
    max_penetration_m: float = non_negative(0.01)  # check_candidate: deeper initial interpenetration fails
    # a ChArUco board in view of the cameras (off unless enabled), for fgs calibrate
    calibration_board: CalibrationBoardConfig = field(default_factory=CalibrationBoardConfig)
    # a cluttered real table (env=sim_clutter; off unless clutter.enabled)
    clutter: ClutterConfig = field(default_factory=ClutterConfig)
    gui: bool = False


@dataclass
class SimLabellerConfig:
    """``labeller=sim``: the benchmark's stand-in for a vision-language model that names the
    instances a class-agnostic detector found (as ``sim_detector`` stands in for Detic).

    An instance is named after the simulated object that covers most of its mask pixels, over
    all views, when that object covers at least ``min_share`` of them (else it stays unnamed);
    with ``wrong_label_prob`` the name is another label of the task (the confusion noise of
    ``env=sim``'s detector); scores are the share times a confidence drawn from
    ``confidence_range``. Draws are seeded by ``seed`` and the trial. Needs ``env=sim``.
    """

    _target_: str = "fgs_sim.labeller.SimLabeller"
    min_share: float = in_range(0.5, 0.0, 1.0)
    wrong_label_prob: float = in_range(0.02, 0.0, 1.0)
    confidence_range: list[float] = in_range(None, 0.0, 1.0, factory=lambda: [0.7, 0.99], pair=True)
    seed: int = non_negative(0)
