"""Structured configs the core owns: the root config and the robot description.

Component configs (one per plugin component) are registered by the plugins themselves; see
``fgs_core.registry``. Nothing here imports a heavy library.
"""

from __future__ import annotations

import dataclasses
from dataclasses import asdict, dataclass, field
from typing import Any, Dict, Optional

from fgs_core.errors import ConfigError
from fgs_core.options import at_least, check_instance, check_values, finite, non_negative, positive


@dataclass
class RobotConfig:
    """A robot arm as the env and the planner both see it.

    ``urdf`` is a file path, ``airo:NAME`` (a URDF shipped by airo-models, e.g. ``airo:ur5e``)
    or ``pybullet_data:RELPATH`` (e.g. ``pybullet_data:franka_panda/panda.urdf``).
    ``base_xyz``/``base_rpy`` place the base link in the world (metres, radians, extrinsic
    xyz). ``tool_frame`` is the URDF frame the tool is mounted on and ``tcp_offset`` the tool
    centre point in that frame (metres): for the default suction tool, the cup's tip.
    ``arm_joints`` are the joints the planner moves, ``home`` their start configuration.
    """

    name: str = "ur5e"
    urdf: str = "airo:ur5e"
    base_xyz: list[float] = finite(factory=lambda: [0.0, 0.0, 0.0], length=3)
    base_rpy: list[float] = finite(factory=lambda: [0.0, 0.0, 0.0], length=3)
    tool_frame: str = "tool0"
    tcp_offset: list[float] = finite(factory=lambda: [0.0, 0.0, 0.10], length=3)
    arm_joints: list[str] = field(
        default_factory=lambda: [
            "shoulder_pan_joint",
            "shoulder_lift_joint",
            "elbow_joint",
            "wrist_1_joint",
            "wrist_2_joint",
            "wrist_3_joint",
        ]
    )
    home: list[float] = finite(factory=lambda: [0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0])
    gripper: str = "suction"  # "suction" (contact-activated) or "parallel"
    max_joint_velocity: float = positive(1.0)  # rad/s used for time parameterisation (<= the URDF's limits)
    max_joint_acceleration: float = positive(2.0)  # rad/s^2


def resolve_urdf(spec: str) -> str:
    """Turn a ``RobotConfig.urdf`` value into a file path (imports airo_models/pybullet_data lazily)."""
    import os

    if spec.startswith("airo:"):
        try:
            import airo_models
        except ImportError as exc:  # pragma: no cover
            raise ConfigError("robot.urdf uses airo-models: install the extra with `pip install forecast-gs[sim]`") from exc
        try:
            return str(airo_models.get_urdf_path(spec[len("airo:"):]))
        except Exception as exc:
            raise ConfigError(f"robot.urdf={spec!r}: airo-models has no such robot ({exc})") from exc
    if spec.startswith("pybullet_data:"):
        try:
            import pybullet_data
        except ImportError as exc:  # pragma: no cover
            raise ConfigError("robot.urdf uses pybullet_data: install `pip install forecast-gs[sim]`") from exc
        path = os.path.join(pybullet_data.getDataPath(), spec[len("pybullet_data:"):])
    else:
        path = os.path.expanduser(spec)
    if not os.path.isfile(path):
        raise ConfigError(f"robot.urdf={spec!r}: no such file {path!r}")
    return path


@dataclass
class DetectionSettings:
    """``detection``: the detector stage (``fgs_core/app/detection.py``, docs/perception.md)."""

    labels: list[str] = field(default_factory=list)  # extra names the detector may give, beside the instruction's nouns and the task's names
    replace_existing: bool = False  # true: detect on every frame, replacing masks that came with it
    names: Optional[str] = None  # a names file of `fgs view RUN_DIR --name` (RUN_DIR/names.json): a person's names for the instances
    name_match_m: float = positive(0.04)  # m: an entry names the instance whose centroid is nearest, within this many metres


@dataclass
class LevelCamerasSettings:
    """``level_cameras``: re-level each camera's reported pose on the table plane before the
    scene is built (its tilt and height; ``fgs_core/geometry/extrinsics.py``, docs/real-robot.md).
    ``level_cameras=true`` on the command line is ``enabled`` with these limits."""

    enabled: bool = False
    max_tilt_deg: float = non_negative(3.0)  # deg: a larger correction is refused: the camera keeps its pose, the record says why
    max_shift_m: float = non_negative(0.03)  # m


@dataclass
class RefineCamerasSettings:
    """``refine_cameras``: then move each camera in x, y and yaw (``fgs_core/geometry/alignment.py``,
    docs/real-robot.md). ``refine_cameras=true`` on the command line is ``enabled``."""

    enabled: bool = False
    robot: bool = True  # first against the arm it sees (the URDF at the captured joint state)
    views: bool = True  # then the cameras the arm did not place, so that the views of the objects agree
    robot_geometry: Optional[str] = None  # the URDF's geometry the cameras see: visual, collision; null: the env's (visual)
    robot_spacing_m: float = positive(0.005)  # m: the arm's surface sampled about this finely
    max_shift_m: float = non_negative(0.03)  # m: a larger correction is refused: the camera keeps its pose, the record says why
    max_yaw_deg: float = non_negative(3.0)  # deg


@dataclass
class SequenceSettings:
    """``sequence``: instructions with several goals, forecast and executed step by step
    (``fgs_core/app/sequence.py``, docs/sequences.md). Single-goal episodes never read it."""

    replan_threshold_m: float = non_negative(0.03)  # an object more than this (m) from its forecast after a step: the rest is ordered again
    max_retries: int = non_negative(2)  # times a goal whose object ended away from its forecast is tried again
    lookahead: int = at_least(6, 1, what="candidates judged ahead")  # a step's best N feasible candidates (2 cm apart), each judged with the next step's best score (the sequence's); 1: the selector's alone
    buffer_gap_m: float = non_negative(0.06)  # least clearance (m) of a buffer spot from every reference and moved object of the plan
    compare_rebuild: bool = False  # after each step also rebuild the scene from the new observation (time and centroid gap recorded)
    # after each step's update, fit the scene this many steps more to the new views (a representation
    # that can: representation=gaussian's refit, the same Gaussians); 0 (the default): the update alone
    refit_iterations: int = non_negative(0)
    max_steps: int = at_least(12, 1, what="steps")  # most steps one sequence runs (buffer moves and retries included)


@dataclass
class NoLogSettings:
    """``log=none`` (the default): the episode leaves only its own files (``episode.json``,
    ``scene.ply``, the images and trajectories). Other options of the ``log`` group come from
    plugins (``log=rerun``: ``fgs_viewer``), each a settings dataclass of its own."""


@dataclass
class RootConfig:
    """The root config (``conf/config.yaml`` selects the groups; the values are declared here,
    once): the pipeline's own settings, typed (so ``seed=abc`` or ``num_candidates=many`` is
    refused when the config is composed, naming the key) with their domains
    (``fgs_core.options``), and one untyped slot per component group and plugin settings group
    (their own dataclasses type them). ``level_cameras`` and ``refine_cameras`` take a mapping
    or a bare ``true``/``false``; their fields are ``LevelCamerasSettings`` and
    ``RefineCamerasSettings``."""

    seed: int = at_least(0, 0, what="the trial index")  # trial k of a task is seeded by k
    instruction: Optional[str] = None  # null: the task's template chosen by the seed
    num_candidates: int = at_least(64, 1, what="candidates to forecast")  # K, the number of forecast candidates
    # when none of the K is feasible, draw as many again (doubling) up to this many in all; null: K only
    max_candidates: Optional[int] = at_least(None, 1, what="candidates in all")
    max_plan_attempts: int = at_least(5, 1, what="candidates to try planning for")  # walk down the ranking until a candidate plans, at most this many
    variant: str = "default"  # a label for this pipeline configuration in summaries and reports
    save_images: bool = True  # forecast.png and the evaluation camera's before/after images
    save_scene: bool = True  # scene.ply
    save_detections: bool = True  # detections.png (with save_images), when the detection stage ran (fgs_core/app/detection_image.py)
    trials: int = at_least(25, 1, what="trials")  # fgs bench: number of trials (seeds first_seed .. first_seed+trials-1)
    first_seed: int = at_least(0, 0, what="the first trial index")
    observation: Optional[str] = None  # env=recorded: the capture folder or transforms.json to load
    detection: DetectionSettings = field(default_factory=DetectionSettings)  # the detector stage
    sequence: SequenceSettings = field(default_factory=SequenceSettings)  # instructions with several goals (docs/sequences.md)
    # kind -> parameters for every grounded relation of that kind: what "next to" means here, e.g.
    # +relations.next_to.max_gap=0.06; the energy, the samplers' region and the record share them (a
    # relation's own parameters, as an LLM may give, win; fgs_core.relations.with_configured_params, docs/relations.md)
    relations: Dict[str, Any] = field(default_factory=dict)
    level_cameras: Any = field(default_factory=lambda: asdict(LevelCamerasSettings()))
    refine_cameras: Any = field(default_factory=lambda: asdict(RefineCamerasSettings()))
    labeller: Any = None
    env: Any = None
    detector: Any = None
    features: Any = None
    representation: Any = None
    grounder: Any = None
    sampler: Any = None
    scorer: Any = None
    selector: Any = None
    planner: Any = None
    robot: Any = None
    task: Any = None
    viewer: Any = None
    log: Any = None


def check_config(cfg: Any) -> None:
    """Check every numeric value of a composed config against the domain its option declares
    (``fgs_core.options``): the root's own settings, ``level_cameras``/``refine_cameras``, the
    robot, and each group whose node is typed by a dataclass (every component and settings
    group). The first value outside its domain is a ``ConfigError`` naming the option with its
    group (``planner.collision_margin=-0.01: must be at least 0``); run before anything is built."""
    from omegaconf import OmegaConf

    def plain(node: Any) -> Any:
        return OmegaConf.to_container(node, resolve=True) if OmegaConf.is_config(node) else node

    own = {f.name for f in dataclasses.fields(RootConfig) if f.name not in _GROUPS}
    check_values(RootConfig, {k: plain(cfg.get(k)) for k in own if k in cfg})
    for key, schema in (("level_cameras", LevelCamerasSettings), ("refine_cameras", RefineCamerasSettings), ("robot", RobotConfig)):
        check_values(schema, plain(cfg.get(key)), f"{key}.")
    for key in _GROUPS:
        node = cfg.get(key)
        if not OmegaConf.is_config(node):
            continue
        schema = OmegaConf.get_type(node)
        if dataclasses.is_dataclass(schema):
            check_values(schema, plain(node), f"{key}.")


_GROUPS = ("labeller", "env", "detector", "features", "representation", "grounder", "sampler", "scorer", "selector",
           "planner", "robot", "task", "viewer", "log")


def component_options(config_class: type, options: Any, where: str) -> Any:
    """A component's options as an instance of its config dataclass, the one place they are
    declared: ``options`` (keyword arguments, a mapping or an OmegaConf node; ``_target_``
    ignored) over the dataclass's defaults, each value checked and converted to its field's
    type by OmegaConf. An unknown option or a value of the wrong type is a ``ConfigError``
    that starts with ``where`` (``"planner=placo"``) and names the valid options."""

    from omegaconf import OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    given = {k: v for k, v in dict(options or {}).items() if k != "_target_"}
    fields = {f.name: f for f in dataclasses.fields(config_class) if f.name != "_target_"}
    unknown = sorted(set(given) - set(fields))
    if unknown:
        raise ConfigError(f"{where}: unknown option(s) {unknown}; valid options: {', '.join(fields)}")
    # a field typed Any may hold an object (a component built already): it is passed as it is
    raw = {k: given.pop(k) for k in list(given) if str(fields[k].type).replace("Optional[Any]", "Any") == "Any"}
    try:
        node = OmegaConf.merge(OmegaConf.structured(config_class), given)
        out = OmegaConf.to_object(node)
        for k, v in raw.items():
            setattr(out, k, OmegaConf.to_container(v, resolve=True) if OmegaConf.is_config(v) else v)
    except OmegaConfBaseException as exc:
        key = getattr(exc, "full_key", None) or getattr(exc, "key", None)
        raise ConfigError(f"{where}: option {key!r}: {str(exc).splitlines()[0]}") from None
    try:
        check_instance(out)
    except ConfigError as exc:  # a value outside its option's domain (fgs_core.options)
        raise ConfigError(f"{where}: {exc}") from None
    return out
