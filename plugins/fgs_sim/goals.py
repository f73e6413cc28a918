"""``env=sim`` with several goals: task files with a ``goals`` list, re-observation after each
step and the judgement of every goal at the end (``fgs_core.app.sequence``'s ``ReobservesSteps``
and ``JudgesGoals``): one part of ``fgs_sim.env.SimEnv``, a mixin of its methods.

A task file lists its goals as targets (``goals: [{object, relation, reference, params,
region}, ...]``, each checked as ``target`` is; ``target`` defaults to the first). A trial
succeeds when every goal's own success test holds at the end on the true state, after the world
settled, each goal's object stable over the window. Units: metres, seconds.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from typing import Any, Callable, Mapping

import numpy as np
from scipy.spatial.transform import Rotation

from fgs_core.errors import ConfigError
from fgs_core.types import JointTrajectory, Observation, Outcome, Plan, PlanSegment

__all__ = ["parse_goals", "GoalJudging"]


def parse_goals(task: Mapping[str, Any], source: str, task_dir: str | None, ctx, parse_one: Callable) -> Any:
    """A task with a ``goals`` list: each goal validated as the task's ``target`` would be
    (errors name ``goals[i]``); the ``TaskDef`` of the first goal with ``goals`` set."""
    goals = task.get("goals")
    if not isinstance(goals, (list, tuple)) or not goals or not all(isinstance(g, Mapping) for g in goals):
        raise ctx.error("goals", "must be a non-empty list of targets ({object, relation, reference, params, region})")
    base = {k: v for k, v in task.items() if k != "goals"}
    base.setdefault("target", goals[0])
    moved = frozenset(str(g.get("object")) for g in goals)  # every goal's object is manipulated, and only those
    first = parse_one(base, source, task_dir, moved)
    parsed = []
    for i, g in enumerate(goals):
        try:
            with warnings.catch_warnings():  # what the objects' names share was said once, above
                warnings.simplefilter("ignore", UserWarning)
                one = parse_one({**base, "target": dict(g)}, source, task_dir, moved)
        except ConfigError as exc:
            raise ConfigError(str(exc).replace("field 'target", f"field 'goals[{i}]")) from None
        parsed.append({"object": one.target_object, "relation": one.relation, "reference": one.reference,
                       "relation_params": dict(one.relation_params), "region": dict(one.region)})
    start_on = task.get("start_on") or {}
    names = [o.name for o in first.objects]
    if not isinstance(start_on, Mapping) or any(k not in names or v not in names or k == v for k, v in start_on.items()):
        raise ctx.error("start_on", f"must map an active object to another it starts on, got {start_on!r}; objects: {', '.join(names)}")
    objs = [g["object"] for g in parsed]
    dup = sorted({o for o in objs if objs.count(o) > 1})
    if dup:
        raise ctx.error("goals", f"{', '.join(dup)} has more than one goal; give each object one goal")
    return dataclasses.replace(first, goals=tuple(parsed), start_on={str(k): str(v) for k, v in start_on.items()})


class GoalJudging:
    """Re-observation after a step and the judgement of every goal (mixed into ``SimEnv``)."""

    def _goal_bodies(self) -> frozenset:
        """The bodies of the goals' objects, which the cup may touch as it picks them (a buffer
        move of an object with no goal still stops on a hard touch: a limit, docs/sequences.md)."""
        return frozenset(self._objects[g["object"]].body for g in self.task.goals)

    def _start_on_layout(self, layout: dict) -> dict:
        """The layout with each ``start_on`` object moved over the centre of its support."""
        out = dict(layout)
        for name, below in self.task.start_on.items():
            x, y, _ = layout[below]
            out[name] = (x, y, layout[name][2])
        return out

    def _start_height(self, name: str) -> float:
        """How far above the table an object that starts on another rests: its support's height."""
        g = self._objects[self.task.start_on[name]].geom
        return float(g.z_max - g.z_min)

    def observe_after_step(self) -> Observation:
        """Let the world settle for ``release_settle_s``, nudge the object just released with
        ``step_nudge_probability``, drive the arm home with ``reobserve_from_home``, and observe."""
        for _ in range(int(round(self.cfg.release_settle_s / self.dt))):
            self._step()
        if self.cfg.reobserve_from_home and not self._aborted:
            self._drive_home()
        self._steps_done = getattr(self, "_steps_done", 0) + 1
        p = float(self.cfg.step_nudge_probability)
        if p > 0 and self._ever_attached and self._attached is None:
            rng = np.random.default_rng([int(self._seed), 7, self._steps_done])
            if rng.random() < p:
                name = self._ever_attached[-1]
                body = self._objects[name].body
                pos, q = self._p.getBasePositionAndOrientation(body)
                a = rng.uniform(0, 2 * math.pi)
                d = float(self.cfg.step_nudge_m)
                new = [pos[0] + d * math.cos(a), pos[1] + d * math.sin(a), pos[2] + 0.005]
                self._p.resetBasePositionAndOrientation(body, new, q)
                self._p.resetBaseVelocity(body, [0, 0, 0], [0, 0, 0])
                self._events.append({"t": self._sim_time, "event": "nudged", "object": name, "distance_m": d,
                                     "direction_deg": math.degrees(a)})
                for _ in range(int(round(self.cfg.release_settle_s / self.dt))):
                    self._step()
        return self._observe()

    def _drive_home(self) -> None:
        """The arm from where it is to ``robot.home`` along a straight joint-space line, at half
        its joints' speed limits with a cosine speed profile, through ``execute`` (the same
        motors, limits and protective stop as a plan; the suction stays off)."""
        q0, q1 = self.joint_positions(), np.asarray(self._home, float)
        span = np.abs(q1 - q0)
        if float(span.max()) < 1e-3:
            return
        duration = max(0.5, float(np.max(span * math.pi / 2 / (0.5 * self._max_vel))))  # peak speed of the profile: pi/2 * span / T
        t = np.linspace(0.0, duration, max(2, int(math.ceil(duration * 50)) + 1))
        s = 0.5 * (1 - np.cos(math.pi * t / duration))
        ds = 0.5 * math.pi / duration * np.sin(math.pi * t / duration)
        traj = JointTrajectory(tuple(self.robot.arm_joints), t, q0 + np.outer(s, q1 - q0), np.outer(ds, q1 - q0))
        self.execute(Plan(status="ok", segments=(PlanSegment("home", traj, gripper="open"),)))
        self._events.append({"t": self._sim_time, "event": "homed", "seconds": duration})

    def step_failure(self) -> str | None:
        """``collision_during_motion`` once a protective stop halted the arm (nothing more runs)."""
        return "collision_during_motion" if self._aborted else None

    def true_positions(self) -> dict[str, list[float]]:
        """label -> the world position of the task object of that label (labels two share: left out)."""
        labels = [o.label for o in self.task.objects]
        return {o.label: self._pose_record(o.name)["position"] for o in self.task.objects if labels.count(o.label) == 1}

    def _goal_region(self, goal: Mapping[str, Any]) -> dict | None:
        """The goal's target region now (``SuccessJudging._region_of``)."""
        return self._region_of(goal["reference"], goal["region"])

    def _goal_holds(self, goal: Mapping[str, Any], name: str | None = None) -> bool:
        """The goal's relation on the true state (``SuccessJudging._relation_holds``)."""
        return self._relation_holds(name or goal["object"], goal["reference"], self._goal_region(goal), goal["relation"],
                                    goal["relation_params"])

    def evaluate_goals(self) -> Outcome:
        """Settle, then judge every goal (its own success test, its object stable over the
        window); success when all hold. ``details["goals"]``: one record per goal."""
        if self._seed is None:
            raise RuntimeError("call reset(seed) before evaluate_goals()")
        goals = list(self.task.goals) or [{"object": self.task.target_object, "relation": self.task.relation,
                                           "reference": self.task.reference, "relation_params": dict(self.task.relation_params),
                                           "region": dict(self.task.region)}]
        for _ in range(int(round(self.cfg.release_settle_s / self.dt))):
            self._step()
        p = self._p
        bodies = {g["object"]: self._objects[g["object"]].body for g in goals}
        start = {n: p.getBasePositionAndOrientation(b) for n, b in bodies.items()}
        disp = {n: 0.0 for n in bodies}
        rot = {n: 0.0 for n in bodies}
        for _ in range(int(round(self.cfg.settle_time_s / self.dt))):
            self._step()
            for n, b in bodies.items():
                pos, q = p.getBasePositionAndOrientation(b)
                disp[n] = max(disp[n], float(np.linalg.norm(np.asarray(pos) - np.asarray(start[n][0]))))
                rot[n] = max(rot[n], float(np.degrees((Rotation.from_quat(q) * Rotation.from_quat(start[n][1]).inv()).magnitude())))
        s = self.task.success
        records = []
        for g in goals:
            n = g["object"]
            speed = float(np.linalg.norm(p.getBaseVelocity(bodies[n])[0]))
            stable = disp[n] <= s["max_displacement"] and rot[n] <= s["max_rotation_deg"] and speed <= s["max_speed"]
            holds = self._goal_holds(g)
            records.append({"object": n, "relation": g["relation"], "reference": g["reference"], "holds": holds, "stable": bool(stable),
                            "met": bool(holds and stable and self._attached != n), "picked": n in self._ever_attached,
                            "final_position": self._pose_record(n)["position"]})
        # an object of the task that no goal moves but that ends meeting a goal's placement (a
        # distractor that fell in the bowl) is reported, and fails an exclusive task
        intruders = []
        if s.get("exclusive"):
            moved = {g["object"] for g in goals}
            refs = {g["reference"] for g in goals}
            for o in self.task.objects:
                if o.name in moved or o.name in refs:
                    continue
                for g in goals:
                    if g["relation"] in ("inside", "on") and self._goal_holds(g, o.name):
                        intruders.append({"object": o.name, "meets": f"{g['relation']} {g['reference']}"})
                        break
        met = sum(r["met"] for r in records)
        success = met == len(records) and not intruders and not self._aborted
        reason = None
        if not success:
            if self._aborted:
                reason = "collision_during_motion"
            elif any(not r["picked"] for r in records if not r["met"]):
                reason = "grasp_failed"
            elif any(r["holds"] and not r["stable"] for r in records):
                reason = "unstable_placement"
            else:
                reason = "outside_target"
        details = {
            "task": self.task.name,
            "seed": self._seed,
            "goals": records,
            "goals_met": int(met),
            "goals_total": len(records),
            "intruders": intruders,
            "initial_poses": self._initial,
            "final_poses": {n: self._pose_record(n) for n in self._objects},
            "attached_objects": list(self._ever_attached),
            "events": list(self._events),
            "collisions": self._collisions[:20],
            "num_collisions": len(self._collisions),
            "aborted": self._aborted,
            "sim_time_s": self._sim_time,
        }
        return Outcome(success=bool(success), failure_reason=reason, final_position=None, details=details)
