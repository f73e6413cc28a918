"""``env=ur_rtde``: execute a plan's timed joint trajectory on a Universal Robots arm.

The scene comes from a recorded observation (a capture folder or transforms.json, loaded
through the ``fgs_load_observation`` hook); with a live arm the joint state is read from the
controller. ``execute(plan)``:

1. refuses a plan whose status is not ``ok``;
2. checks it against the joint position and velocity limits at ``speed_scale``
   (``fgs_ur.limits.check_plan``) and prints the report; any violation raises
   ``TrajectoryRejected`` and nothing moves;
3. in a dry run (the default) stops there, having connected to nothing;
4. otherwise asks for confirmation on the terminal (type ``yes``; no terminal means no),
   connects through ur-rtde, checks that the arm is within ``start_tolerance_rad`` of the
   plan's start (closing that gap with a slow ``moveJ``), and streams each segment with
   ``servoJ`` at ``control_hz``, switching the suction output at each segment's start.
   A guarded probe (``PlanSegment.until_contact``) is streamed only with a vacuum switch on
   ``seal_input``: skipped when the cup is sealed already, turned back where it seals. With no
   such input it is skipped and a note printed.

There is no ground truth on a real rig: ``evaluate`` returns ``success=False`` with
``failure_reason=None`` and ``details["measured"] = False``; judge the placement by eye.
"""

from __future__ import annotations

import dataclasses
import sys
import time
from typing import Any, Callable, Mapping

import numpy as np

from fgs_core.app.trajectory import retrace_index
from fgs_core.config import component_options
from fgs_core.errors import ConfigError, FgsError
from fgs_core.types import Candidate, Observation, Outcome, Plan, RobotState
from fgs_ur.config import URRTDEEnvConfig
from fgs_ur.limits import JointLimits, TrajectoryReport, check_plan, format_report, resample

__all__ = ["URRTDEEnv", "TrajectoryRejected", "ConnectionFailed", "MotionDeclined", "import_rtde"]

EXTRA = "pip install forecast-gs[ur]"


class TrajectoryRejected(FgsError):
    """The plan breaks a joint limit (or is malformed); nothing moved. ``report`` says why."""

    def __init__(self, message: str, report: TrajectoryReport | None = None) -> None:
        super().__init__(message)
        self.report = report


class ConnectionFailed(FgsError):
    """The UR controller could not be reached through RTDE."""


class MotionDeclined(FgsError):
    """The operator did not confirm the motion; nothing moved."""


def import_rtde() -> tuple[Any, Any, Any]:
    """The ur-rtde modules ``(rtde_control, rtde_receive, rtde_io)``, or an ImportError naming
    the extra to install."""
    try:
        import rtde_control
        import rtde_io
        import rtde_receive
    except ImportError as exc:
        raise ImportError(f"env=ur_rtde with dry_run=false needs ur-rtde: install it with `{EXTRA}` ({exc})") from exc
    return rtde_control, rtde_receive, rtde_io


class URRTDEEnv:
    """A UR arm through ur-rtde (see the module docstring); options as in ``URRTDEEnvConfig``."""

    can_execute = True

    def __init__(
        self,
        task: Mapping[str, Any] | None = None,
        robot: Mapping[str, Any] | None = None,
        input_fn: Callable[[str], str] | None = None,
        out: Any = None,
        **options: Any,
    ) -> None:
        """``options``: the fields of ``fgs_ur.config.URRTDEEnvConfig``, declared there once;
        ``input_fn``/``out``: the operator's prompt and the printed report (tests pass their own)."""
        opt = self.options = component_options(URRTDEEnvConfig, options, "env=ur_rtde")
        if not 0.0 < opt.speed_scale <= 1.0:
            raise ConfigError(f"env.speed_scale must be in (0, 1], got {opt.speed_scale}")
        if not 0.0 < opt.velocity_margin <= 1.0:
            raise ConfigError(f"env.velocity_margin must be in (0, 1], got {opt.velocity_margin}")
        if not 10.0 <= opt.control_hz <= 1000.0:
            raise ConfigError(f"env.control_hz must be in [10, 1000] Hz (125 for CB3, 500 for e-Series), got {opt.control_hz}")
        if not 0.03 <= opt.servo_lookahead_s <= 0.2:
            raise ConfigError(f"env.servo_lookahead_s must be in [0.03, 0.2] s (ur-rtde's servoJ range), got {opt.servo_lookahead_s}")
        if not 100.0 <= opt.servo_gain <= 2000.0:
            raise ConfigError(f"env.servo_gain must be in [100, 2000], got {opt.servo_gain}")
        if not opt.dry_run and not opt.host:
            raise ConfigError("env=ur_rtde with dry_run=false needs the controller's address: env.host=ROBOT_IP")
        self._instruction = opt.instruction
        self.lookahead = opt.servo_lookahead_s
        self.gain = opt.servo_gain
        self.position_margin = opt.position_margin_rad
        self.start_tolerance = opt.start_tolerance_rad
        self.segment_gap = opt.segment_gap_rad
        self.robot_cfg = dict(robot or {})
        self.task = dict(task or {})
        self._input = input_fn or input
        self._out = out
        self._max_velocity = opt.max_joint_velocity
        self._limits: JointLimits | None = None
        self._obs: Observation | None = None
        self._rtde: tuple[Any, Any, Any] | None = None  # control, receive, io
        self.last_report: TrajectoryReport | None = None
        self.executed = False

    # ------------------------------------------------------------------ helpers
    def _print(self, text: str) -> None:
        print(text, file=self._out or sys.stdout, flush=True)

    @property
    def joint_names(self) -> tuple[str, ...]:
        names = self.robot_cfg.get("arm_joints")
        if not names:
            raise ConfigError("env=ur_rtde needs robot.arm_joints (the robot config's joint names, base to wrist)")
        return tuple(names)

    @property
    def limits(self) -> JointLimits:
        """The arm joints' limits: the robot URDF's, with ``max_joint_velocity`` if given."""
        if self._limits is None:
            from fgs_core.config import resolve_urdf

            urdf = resolve_urdf(str(self.robot_cfg.get("urdf", "airo:ur5e")))
            lim = JointLimits.from_urdf(urdf, self.joint_names)
            if self._max_velocity is not None:
                lim = lim.with_velocity(self._max_velocity)
            self._limits = lim
        return self._limits

    def connect(self) -> None:
        """Open the RTDE control, receive and I/O interfaces to ``host``; ``ConnectionFailed``
        with the address and the controller's message when it cannot."""
        if self._rtde is not None:
            return
        rtde_control, rtde_receive, rtde_io = import_rtde()
        try:
            receive = rtde_receive.RTDEReceiveInterface(self.options.host)
            control = rtde_control.RTDEControlInterface(self.options.host)
            io = rtde_io.RTDEIOInterface(self.options.host) if self.options.suction_output is not None else None
        except RuntimeError as exc:
            raise ConnectionFailed(
                f"could not connect to the UR controller at {self.options.host} through RTDE ({exc}); check the address, the "
                "network cable, that the robot is powered on and in remote control, and that no other RTDE client is connected"
            ) from None
        self._rtde = (control, receive, io)

    def measured_joints(self) -> np.ndarray:
        """The arm's joint positions (rad) read from the controller."""
        self.connect()
        return np.asarray(self._rtde[1].getActualQ(), dtype=float)

    # ------------------------------------------------------------------ Env
    def reset(self, seed: int) -> Observation:
        """The recorded scene observation; with a live arm, its joint state is the measured one."""
        if self._obs is None:
            if not self.options.observation:
                raise ConfigError("env=ur_rtde observes through a recording: add observation=PATH (a capture folder or transforms.json)")
            from fgs_core.registry import load_recorded_observation

            self._obs = load_recorded_observation(self.options.observation)
        obs = self._obs
        if not self.options.dry_run:
            q = self.measured_joints()
            obs = dataclasses.replace(obs, robot=RobotState(joint_names=self.joint_names, positions=q))
        elif obs.robot is None:
            home = np.asarray(self.robot_cfg.get("home", np.zeros(len(self.joint_names))), dtype=float)
            obs = dataclasses.replace(obs, robot=RobotState(joint_names=self.joint_names, positions=home))
        self._current = obs
        return obs

    def instruction(self, seed: int) -> str:
        text = self._instruction or (self._obs or self.reset(seed)).metadata.get("instruction")
        if not text:
            raise ConfigError("no instruction: pass instruction=\"put the X in the Y\"")
        return str(text)

    def check(self, plan: Plan, start: np.ndarray | None = None) -> TrajectoryReport:
        """The limits report of ``plan`` at this env's speed scale (nothing moves)."""
        return check_plan(
            plan,
            self.limits,
            speed_scale=self.options.speed_scale,
            start=start,
            velocity_margin=self.options.velocity_margin,
            position_margin=self.position_margin,
            start_tolerance=self.start_tolerance,
            segment_gap=self.segment_gap,
        )

    def execute(self, plan: Plan) -> Observation:
        """Check, print and (unless a dry run) run ``plan``; see the module docstring."""
        if plan is None or plan.status != "ok" or not plan.segments:
            raise TrajectoryRejected(f"refusing to execute a plan with status {getattr(plan, 'status', None)!r} and no usable segments")
        obs = getattr(self, "_current", None) or self.reset(0)
        start = None if obs.robot is None else np.asarray(obs.robot.positions, dtype=float)
        report = self.check(plan, start=start)
        self.last_report = report
        where = "dry run, nothing moves" if self.options.dry_run else f"UR controller at {self.options.host}"
        self._print(f"[ur_rtde] {where}\n" + format_report(report))
        if not report.ok:
            raise TrajectoryRejected(f"the plan breaks {len(report.violations)} limit(s): " + "; ".join(v.message for v in report.violations[:3]), report)
        if self.options.dry_run:
            self._print("[ur_rtde] dry run: the trajectory is within the limits; set env.dry_run=false to move the arm")
            return obs
        if self.options.confirm:
            try:
                answer = self._input(
                    f"[ur_rtde] move the arm at {self.options.host} through {len(plan.segments)} segments ({report.duration_s:.1f} s "
                    f"at speed scale {self.options.speed_scale:g})? Keep a hand on the emergency stop. Type 'yes': "
                )
            except EOFError:
                answer = ""
            if str(answer).strip().lower() != "yes":
                raise MotionDeclined("motion not confirmed (answer was not 'yes'); nothing moved")
        self.connect()
        q_now = self.measured_joints()
        live = self.check(plan, start=q_now)
        if not live.ok:
            raise TrajectoryRejected("the arm is not where the plan starts: " + live.violations[0].message, live)
        self._run(plan, q_now)
        self.executed = True
        q_end = self.measured_joints()
        self._current = dataclasses.replace(obs, robot=RobotState(joint_names=self.joint_names, positions=q_end))
        return self._current

    def _run(self, plan: Plan, q_now: np.ndarray) -> None:
        control, _, io = self._rtde
        dt = 1.0 / self.options.control_hz
        try:
            q_start = np.asarray(plan.segments[0].trajectory.positions[0], dtype=float)
            if np.abs(q_start - q_now).max() > 1e-3:
                # close the (checked, small) gap to the plan's start slowly rather than with a servo jump
                control.moveJ(q_start.tolist(), 0.1, 0.3)
            for seg in plan.segments:
                if io is not None and self.options.suction_output is not None:
                    on = seg.gripper == "closed"
                    io.setStandardDigitalOut(self.options.suction_output, self.options.suction_on if on else not self.options.suction_on)
                    time.sleep(self.options.gripper_settle_s)
                guarded = bool(seg.until_contact)
                if guarded and self.options.seal_input is None:
                    self._print(f"[ur_rtde] skipping the guarded segment {seg.name!r}: no vacuum switch (set env.seal_input)")
                    continue
                if guarded and self._sealed():
                    continue
                t = np.asarray(seg.trajectory.times, dtype=float) / self.options.speed_scale
                ts, qs = resample(t, np.asarray(seg.trajectory.positions, dtype=float), dt)
                k = 0
                while k < len(qs):
                    t0 = control.initPeriod()
                    # velocity and acceleration arguments are unused by servoJ but must be given
                    control.servoJ(qs[k].tolist(), 0.5, 0.5, dt, self.lookahead, self.gain)
                    control.waitPeriod(t0)
                    if guarded and self._sealed():
                        k, guarded = retrace_index(qs, k), False  # sealed: back along the probe
                    k += 1
                control.servoStop()
        finally:
            try:
                control.servoStop()
            except Exception:  # pragma: no cover - best effort on a real arm
                pass

    def _sealed(self) -> bool:
        """The vacuum switch on ``seal_input`` (False without one)."""
        if self.options.seal_input is None or self._rtde is None:
            return False
        return bool(self._rtde[1].getDigitalInState(self.options.seal_input))

    def evaluate(self, candidate: Candidate | None = None) -> Outcome:
        """No ground truth on a real rig: success False, failure_reason None, not measured."""
        return Outcome(
            success=False,
            failure_reason=None,
            details={
                "executed": bool(self.executed),
                "dry_run": self.options.dry_run,
                "measured": False,
                "note": "a real arm has no ground-truth success test here; judge the placement by eye",
                "limits_ok": None if self.last_report is None else self.last_report.ok,
            },
        )

    def close(self) -> None:
        if self._rtde is not None:
            control, receive, io = self._rtde
            for c in (control, receive, io):
                if c is not None:
                    try:
                        c.disconnect()
                    except Exception:  # pragma: no cover
                        pass
            self._rtde = None
