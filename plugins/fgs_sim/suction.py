"""``env=sim``, the suction tool: commands, attaching an object its tip touches, letting go,
slipping: one part of ``fgs_sim.env.SimEnv``, a mixin of its methods that uses the state
``SimEnv.__init__`` sets.
"""

from __future__ import annotations

import math

import numpy as np

try:
    import pybullet as pb
except ImportError as exc:  # pragma: no cover
    raise ImportError("env=sim needs PyBullet: install it with `pip install forecast-gs[sim]`") from exc


class SuctionGripper:
    """The suction tool: commands, attaching an object its tip touches, letting go, slipping (mixed
    into ``SimEnv``)."""

    def _command_gripper(self, cmd: str) -> None:
        if cmd == "closed":
            if not self._suction_on:
                self._events.append({"t": self._sim_time, "segment": self._segment, "event": "suction_on"})
            self._suction_on = True
            if self._constraint is None:
                self._try_attach()
        else:
            if self._suction_on:
                self._events.append({"t": self._sim_time, "segment": self._segment, "event": "suction_off"})
            self._suction_on = False
            if self._constraint is not None:
                self._detach("released")

    def _try_attach(self) -> None:
        """Attach the first object the cup seals on: its lip touches the object (within
        ``suction_contact_distance_m`` of the tip's face), the surface on the cup's axis is
        within ``suction_seal_gap_m`` of the tip (the bellows' give) and square to the axis
        within ``suction_max_angle_deg``."""
        p = self._p
        T = self.tcp_pose()
        tip = T[:3, 3]
        axis = T[:3, :3] @ (self._tcp_offset / np.linalg.norm(self._tcp_offset))  # out of the cup
        cos_max = math.cos(math.radians(self.cfg.suction_max_angle_deg))
        reach = self.cfg.suction_cup_radius_m + 0.003
        for name, o in self._objects.items():
            touching = any(
                np.linalg.norm(np.asarray(c[5]) - tip) <= reach
                for c in p.getClosestPoints(self.robot_id, o.body, self.cfg.suction_contact_distance_m, linkIndexA=self.cup_link)
            )
            if not touching:
                continue
            # the surface on the cup's axis: at the tip itself (touching or pressed in), else
            # a ray from the cup's face along its axis
            at_tip = p.getClosestPoints(bodyA=o.body, bodyB=-1, distance=0.001, collisionShapeB=self._probe, collisionShapePositionB=tip.tolist())
            if at_tip:
                n_out = -np.asarray(at_tip[0][7], float)
            else:
                hit = p.rayTest((tip + axis * 0.0005).tolist(), (tip + axis * self.cfg.suction_seal_gap_m).tolist())[0]
                if hit[0] != o.body:
                    continue
                n_out = np.asarray(hit[4], float)
            if float(np.dot(n_out, -axis)) >= cos_max * max(float(np.linalg.norm(n_out)), 1e-9):
                self._attach(name)
                return

    def _attach(self, name: str) -> None:
        p = self._p
        o = self._objects[name]
        p.changeDynamics(o.body, -1, activationState=pb.ACTIVATION_STATE_WAKE_UP)
        cup = p.getLinkState(self.robot_id, self.cup_link, computeForwardKinematics=True)
        obj_pos, obj_q = p.getBasePositionAndOrientation(o.body)
        inv_pos, inv_q = p.invertTransform(cup[0], cup[1])
        rel_pos, rel_q = p.multiplyTransforms(inv_pos, inv_q, obj_pos, obj_q)
        cid = p.createConstraint(
            self.robot_id,
            self.cup_link,
            o.body,
            -1,
            pb.JOINT_FIXED,
            [0, 0, 0],
            parentFramePosition=rel_pos,
            childFramePosition=[0, 0, 0],
            parentFrameOrientation=rel_q,
            childFrameOrientation=[0, 0, 0, 1],
        )
        p.changeConstraint(cid, maxForce=self.cfg.suction_max_force_n)
        self._constraint, self._attached, self._attach_rel = cid, name, (np.asarray(rel_pos), rel_q)
        if name not in self._ever_attached:
            self._ever_attached.append(name)
        self._events.append({"t": self._sim_time, "segment": self._segment, "event": "attached", "object": name})

    def _detach(self, why: str) -> None:
        if self._constraint is not None:
            self._p.removeConstraint(self._constraint)
        self._events.append({"t": self._sim_time, "segment": self._segment, "event": why, "object": self._attached})
        if why == "slipped":
            self._slipped = True
        self._constraint, self._attached, self._attach_rel = None, None, None

    def _check_slip(self) -> None:
        p = self._p
        o = self._objects[self._attached]  # type: ignore[index]
        cup = p.getLinkState(self.robot_id, self.cup_link, computeForwardKinematics=True)
        obj_pos, obj_q = p.getBasePositionAndOrientation(o.body)
        inv_pos, inv_q = p.invertTransform(cup[0], cup[1])
        rel_pos, _ = p.multiplyTransforms(inv_pos, inv_q, obj_pos, obj_q)
        if np.linalg.norm(np.asarray(rel_pos) - self._attach_rel[0]) > self.cfg.slip_distance_m:  # type: ignore[index]
            self._detach("slipped")
