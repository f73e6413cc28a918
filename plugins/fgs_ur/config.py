"""Config of ``env=ur_rtde`` (a dataclass only; nothing heavy is imported here)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import List, Optional

from fgs_core.options import in_range, non_negative, positive


@dataclass
class URRTDEEnvConfig:
    """``env=ur_rtde``: a Universal Robots arm driven through ur-rtde (``pip install
    forecast-gs[ur]``), observing the scene through a recorded observation.

    ``dry_run`` (the default) prints the plan and checks it against the joint limits without
    connecting; ``dry_run=false`` connects to ``host``, asks for confirmation (unless
    ``confirm=false``) and streams the timed trajectory with servoJ at ``control_hz``, slowed
    by ``speed_scale`` in (0, 1] (times divided, velocities multiplied by it). Limits: the
    URDF's position and velocity limits of ``robot.arm_joints`` (``max_joint_velocity``, rad/s
    per joint, overrides them), shrunk by ``position_margin_rad`` and ``velocity_margin``
    (a fraction). ``suction_output``: the standard digital output that switches the suction
    (null: no tool I/O); ``suction_on``: its level for "closed". ``seal_input``: the standard
    digital input wired to the suction's vacuum switch, high while the cup is sealed (null: no
    sensor, and the plan's guarded probes are skipped, never played blind). ``observation`` is a capture
    folder or transforms.json as for ``env=recorded`` (defaults to the top-level key).
    """

    _target_: str = "fgs_ur.env.URRTDEEnv"
    host: Optional[str] = None
    observation: Optional[str] = "${oc.select:observation,null}"
    instruction: Optional[str] = None
    dry_run: bool = True
    confirm: bool = True
    speed_scale: float = in_range(0.25, 0.0, 1.0, lo_open=True)
    control_hz: float = positive(125.0)  # servoJ rate: 125 Hz (CB3) or 500 Hz (e-Series)
    servo_lookahead_s: float = in_range(0.1, 0.03, 0.2)  # servoJ lookahead_time, in [0.03, 0.2]
    servo_gain: float = in_range(300.0, 100.0, 2000.0)  # servoJ gain, in [100, 2000]
    max_joint_velocity: Optional[List[float]] = positive(None)  # rad/s per arm joint; null: the URDF's
    velocity_margin: float = in_range(0.9, 0.0, 1.0, lo_open=True)  # use at most this fraction of the velocity limits
    position_margin_rad: float = non_negative(0.02)  # stay this far inside the position limits
    start_tolerance_rad: float = non_negative(0.05)  # the plan must start this close to the measured joints
    segment_gap_rad: float = non_negative(0.01)  # consecutive segments must join within this
    suction_output: Optional[int] = non_negative(0)
    suction_on: bool = True
    gripper_settle_s: float = non_negative(0.3)  # wait after switching the suction
    seal_input: Optional[int] = non_negative(None)  # standard digital input of the vacuum switch (null: none)
