"""``env=sim``, the ground-truth what-ifs of diagnostics and the oracle selector, in a
synchronised copy of the world: one part of ``fgs_sim.env.SimEnv``, a mixin of its methods that
uses the state ``SimEnv.__init__`` sets.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from fgs_core.types import Candidate


class WhatIfs:
    """The ground-truth what-ifs of diagnostics and the oracle selector, in a synchronised copy of
    the world (mixed into ``SimEnv``)."""

    def check_candidate(self, candidate: Candidate) -> dict:
        """Ground-truth what-if (diagnostic only, e.g. for an oracle selector): place the task
        object at ``candidate.T`` applied to its current pose (raised by its release height,
        ``Candidate.release_transform``), let it settle and apply the
        success test. It runs in a separate copy of the world synchronised to this one, so this
        world's state is left exactly as it was. Returns ``success``, ``failure_reason``,
        ``final_position``, ``target_error_cm``, ``penetration_m``, ``in_region``, ``stable``."""
        if self._seed is None:
            raise RuntimeError("call reset(seed) before check_candidate()")
        if self._constraint is not None:
            raise RuntimeError("check_candidate needs the object free (it is held by the suction)")
        if self._shadow is None:
            opts = dict(self._options, gui=False)
            self._shadow = type(self)(task=self.task, robot=self.robot, **opts)
            self._shadow._is_shadow = True
        sh = self._shadow
        sh._sync_from(self)
        return sh._what_if(candidate.release_transform())  # let go where the planner would

    def _sync_from(self, other: "WhatIfs") -> None:
        p, q = self._p, other._p
        if other.cfg.clutter.enabled and list(self._objects) != list(other._objects):  # the trial's clutter
            p.resetSimulation()
            self._configure_physics()
            self._build_world()
            self._clutter_specs = list(other._clutter_specs)
            self._add_clutter(other._clutter_specs)
        if other.cfg.clutter.enabled:
            self._cameras = list(other._cameras)
        for n, o in self._objects.items():
            ob = other._objects[n].body
            pos, orn = q.getBasePositionAndOrientation(ob)
            lin, ang = q.getBaseVelocity(ob)
            p.resetBasePositionAndOrientation(o.body, pos, orn)
            p.resetBaseVelocity(o.body, lin, ang)
        self._set_arm(other.joint_positions())
        self._clear_episode()
        self._seed = other._seed

    def _what_if(self, T_delta: np.ndarray) -> dict:
        p = self._p
        name = self.task.target_object
        o = self._objects[name]
        T = T_delta @ self.object_pose(name)
        q = Rotation.from_matrix(T[:3, :3]).as_quat()
        p.resetBasePositionAndOrientation(o.body, (T[:3, 3] + [0, 0, 0.002]).tolist(), q.tolist())
        p.resetBaseVelocity(o.body, [0, 0, 0], [0, 0, 0])
        pen = 0.0
        for other in [self.table, self.robot_id, *[x.body for x in self._objects.values() if x.body != o.body]]:
            for c in p.getClosestPoints(o.body, other, 0.0):
                pen = max(pen, -float(c[8]))
        m = self._settle_and_measure(name)
        ok = m["in_region"] and m["stable"] and pen <= self.cfg.max_penetration_m
        if ok:
            reason = None
        elif pen > self.cfg.max_penetration_m or (m["in_region"] and not m["stable"]):
            reason = "unstable_placement"
        else:
            reason = "outside_target"
        return {
            "success": bool(ok),
            "failure_reason": reason,
            "final_position": m["final_position"],
            "target_error_cm": m["target_error_cm"],
            "penetration_m": pen,
            "in_region": m["in_region"],
            "stable": m["stable"],
            "displacement_m": m["displacement_m"],
        }
