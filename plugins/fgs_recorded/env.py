"""``env=recorded``: an env over a recorded observation; it plans but never executes.

``reset(seed)`` returns the recorded observation (the same one for every seed; the seed
still seeds the sampler). The robot state is the capture's, or ``robot.home`` when the capture
has none. ``can_execute`` is False: a pipeline should stop after planning. Called anyway,
``execute`` raises ``ExecutionRefused``; ``evaluate`` returns an ``Outcome`` with
``success=False``, ``failure_reason=None`` (nothing failed: nothing was tried) and
``details["executed"] = False``, since nothing can be measured on a recording.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Mapping

import numpy as np

from fgs_core.config import component_options
from fgs_core.errors import ConfigError, FgsError
from fgs_core.types import Candidate, Observation, Outcome, Plan, RobotState
from fgs_recorded.config import RecordedEnvConfig

__all__ = ["RecordedEnv", "ExecutionRefused"]

NOT_EXECUTED = "a recorded observation cannot execute a plan; use env=ur_rtde (a real arm) or env=sim"


class ExecutionRefused(FgsError):
    """An env that cannot move anything was asked to execute a plan."""


class RecordedEnv:
    """A recorded RGB-D observation as an env (see the module docstring for the contract)."""

    can_execute = False

    def __init__(self, task: Mapping[str, Any] | None = None, robot: Mapping[str, Any] | None = None, **options: Any) -> None:
        """``options``: the fields of ``fgs_recorded.config.RecordedEnvConfig``, declared there once."""
        opt = component_options(RecordedEnvConfig, options, "env=recorded")
        if not opt.observation:
            raise ConfigError(
                "env=recorded needs a recorded observation: add observation=PATH (a capture folder or a "
                "nerfstudio transforms.json), e.g. fgs run env=recorded observation=docs/examples/sample_capture"
            )
        self.path = str(opt.observation)
        self._instruction = opt.instruction
        self.options = {"depth_scale": opt.depth_scale, "check_depth": opt.check_depth}
        self.robot_cfg = dict(robot or {})
        self.task = dict(task or {})
        self._obs: Observation | None = None
        self.eval_camera = None

    # -- observation
    def _load(self) -> Observation:
        if self._obs is None:
            from fgs_recorded.loaders import load_observation

            obs = load_observation(self.path, self.options)
            if obs.robot is not None and self.robot_cfg.get("arm_joints"):  # the capture's joint state must be the configured arm's
                from fgs_core.errors import ObservationError
                from fgs_core.validation import validate_observation

                try:
                    validate_observation(obs, need_depth=False, known_joints=[str(j) for j in self.robot_cfg["arm_joints"]])
                except ObservationError as exc:
                    raise ObservationError(f"{self.path}: {exc}") from None
            if obs.robot is None and self.robot_cfg.get("home") is not None:
                names = tuple(self.robot_cfg.get("arm_joints") or ())
                home = np.asarray(self.robot_cfg["home"], dtype=float)
                if len(names) != len(home):
                    names = tuple(f"joint_{i}" for i in range(len(home)))
                meta = dict(obs.metadata)
                meta["robot_state"] = "robot.home (the capture has no joint state)"
                obs = dataclasses.replace(obs, robot=RobotState(joint_names=names, positions=home), metadata=meta)
            self._obs = obs
        return self._obs

    def reset(self, seed: int) -> Observation:
        """The recorded observation (identical for every seed)."""
        return self._load()

    def instruction(self, seed: int) -> str:
        """The configured instruction, else the one recorded in the capture."""
        text = self._instruction or self._load().metadata.get("instruction")
        if not text:
            raise ConfigError(f"the recording {self.path!r} stores no instruction: pass instruction=\"put the X in the Y\"")
        return str(text)

    # -- acting
    def execute(self, plan: Plan) -> Observation:
        """Always refuses: a recording cannot move the world."""
        status = getattr(plan, "status", None)
        raise ExecutionRefused(f"{NOT_EXECUTED} (plan status {status!r}; the plan is in episode.json and trajectory files)")

    def evaluate(self, candidate: Candidate | None = None) -> Outcome:
        """Nothing to measure: success False, failure_reason None, details say why."""
        details = {"executed": False, "measured": False, "reason": NOT_EXECUTED, "source": self.path}
        return Outcome(success=False, failure_reason=None, details=details)

    def close(self) -> None:
        self._obs = None
