"""Structured configs the core owns: the root config and the robot description.

Component configs (one per plugin component) are registered by the plugins themselves; see
``fgs_core.registry``. Nothing here imports a heavy library.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Dict, Optional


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
    base_xyz: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    base_rpy: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    tool_frame: str = "tool0"
    tcp_offset: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.10])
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
    home: list[float] = field(default_factory=lambda: [0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0])
    gripper: str = "suction"  # "suction" (contact-activated) or "parallel"
    max_joint_velocity: float = 1.0  # rad/s used for time parameterisation (<= the URDF's limits)
    max_joint_acceleration: float = 2.0  # rad/s^2


def resolve_urdf(spec: str) -> str:
    """Turn a ``RobotConfig.urdf`` value into a file path (imports airo_models/pybullet_data lazily)."""
    import os

    from fgs_core.interfaces import ConfigError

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
    """``detection``: the detector stage (``fgs_core/detection.py``, docs/perception.md)."""

    labels: list[str] = field(default_factory=list)
    replace_existing: bool = False
    names: Optional[str] = None
    name_match_m: float = 0.04


@dataclass
class SequenceSettings:
    """``sequence``: instructions with several goals, forecast and executed step by step
    (``fgs_core/sequence.py``, docs/sequences.md). Single-goal episodes never read it."""

    replan_threshold_m: float = 0.03  # an object more than this (m) from its forecast after a step: the rest is ordered again
    max_retries: int = 1  # times a goal whose object ended away from its forecast is tried again
    lookahead: int = 6  # a step's best N feasible candidates (2 cm apart), each judged with the next step's best score (the sequence's); 1: the selector's alone
    buffer_gap_m: float = 0.06  # least clearance (m) of a buffer spot from every reference and moved object of the plan
    compare_rebuild: bool = False  # after each step also rebuild the scene from the new observation (time and centroid gap recorded)
    max_steps: int = 12  # most steps one sequence runs (buffer moves and retries included)


@dataclass
class NoLogSettings:
    """``log=none`` (the default): the episode leaves only its own files (``episode.json``,
    ``scene.ply``, the images and trajectories). Other options of the ``log`` group come from
    plugins (``log=rerun``: ``fgs_viewer``), each a settings dataclass of its own."""


@dataclass
class RootConfig:
    """The schema of ``conf/config.yaml``: the pipeline's own settings, typed (so ``seed=abc``
    or ``num_candidates=many`` is refused when the config is composed, naming the key), and one
    untyped slot per component group and plugin settings group (their own dataclasses type
    them). ``level_cameras`` and ``refine_cameras`` take a mapping or a bare ``true``/``false``.
    The values are in ``conf/config.yaml``, which documents each one."""

    seed: int = 0
    instruction: Optional[str] = None
    num_candidates: int = 64
    max_candidates: Optional[int] = None
    max_plan_attempts: int = 5
    variant: str = "default"
    save_images: bool = True
    save_scene: bool = True
    save_detections: bool = True
    trials: int = 25
    first_seed: int = 0
    observation: Optional[str] = None
    detection: DetectionSettings = field(default_factory=DetectionSettings)
    sequence: SequenceSettings = field(default_factory=SequenceSettings)
    relations: Dict[str, Any] = field(default_factory=dict)  # kind -> parameters: what the instruction's words mean here (fgs_core.relations.with_configured_params)
    level_cameras: Any = None
    refine_cameras: Any = None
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


def component_options(config_class: type, options: Any, where: str) -> Any:
    """A component's options as an instance of its config dataclass, the one place they are
    declared: ``options`` (keyword arguments, a mapping or an OmegaConf node; ``_target_``
    ignored) over the dataclass's defaults, each value checked and converted to its field's
    type by OmegaConf. An unknown option or a value of the wrong type is a ``ConfigError``
    that starts with ``where`` (``"planner=placo"``) and names the valid options."""
    import dataclasses

    from omegaconf import OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    from fgs_core.interfaces import ConfigError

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
        return out
    except OmegaConfBaseException as exc:
        key = getattr(exc, "full_key", None) or getattr(exc, "key", None)
        raise ConfigError(f"{where}: option {key!r}: {str(exc).splitlines()[0]}") from None
