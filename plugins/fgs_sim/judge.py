"""``env=sim``, the success test: settling, the stability window, the task relation's test (its
registered kind's ``holds``) and the outcome: one part of ``fgs_sim.env.SimEnv``, a mixin of
its methods that uses the state ``SimEnv.__init__`` sets.
"""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np
from scipy.spatial.transform import Rotation

from fgs_core.relations import FinalState, relation_kind
from fgs_core.types import Candidate, Outcome
from fgs_sim.world import _quat_wxyz


def _is_cube(spec: Any) -> bool:
    shape = dict(getattr(spec, "shape", None) or {})
    size = shape.get("size")
    return shape.get("kind") == "box" and size is not None and len(size) == 3 and max(size) - min(size) < 1e-9


def face_up_frame(T_world_obj) -> np.ndarray:
    """The object's pose turned by the quarter turns that bring the body axis now nearest the
    world's up onto its own z: for a cube, the frame in which the face now on top is its top
    (a region declared on a cube's top follows the block when it falls onto a side)."""
    T = np.asarray(T_world_obj, dtype=float)
    R = T[:3, :3]
    k = int(np.argmax(np.abs(R[2, :])))  # the body axis nearest world z
    sign = float(np.sign(R[2, k])) or 1.0
    if k == 2 and sign > 0:
        return T
    # a proper rotation P (body -> body) with P @ e_z = sign * e_k
    cols = {0: np.array([[0, 0, 1], [0, 1, 0], [-1, 0, 0]], float),   # e_z -> e_x
            1: np.array([[1, 0, 0], [0, 0, 1], [0, -1, 0]], float),   # e_z -> e_y
            2: np.array([[1, 0, 0], [0, -1, 0], [0, 0, -1]], float)}  # e_z -> -e_z
    P = cols[k] if sign > 0 or k == 2 else cols[k] @ np.diag([1.0, -1.0, -1.0])
    out = T.copy()
    out[:3, :3] = R @ P
    return out


def off_the_table(T_world_obj) -> bool:
    """Whether an object's true pose lies below the table top (the world's z = 0): it fell to
    the floor. A relation to the table's objects never holds there: on ``env=sim_clutter``'s
    finite table "away from the box" was met by cutters lying on the floor."""
    return float(np.asarray(T_world_obj)[2, 3]) < 0.0


class SuccessJudging:
    """The success test: settling, the stability window, the task relation's test (its registered
    kind's ``holds``) and the outcome (mixed into ``SimEnv``)."""

    def evaluate(self, candidate: Candidate | None = None) -> Outcome:
        """Let the world settle and measure the outcome from ground truth (see the module doc).

        Success: the task object rests inside the target region and stays (displacement and
        rotation over ``settle_time_s`` below the task's thresholds). ``forecast_error_cm``: the
        distance between ``candidate.T`` applied to the object's true initial position and its
        resting position, None when the object was never picked (nothing was placed);
        ``target_error_cm``: xy distance to the target region's centre.
        """
        if self._seed is None:
            raise RuntimeError("call reset(seed) before evaluate()")
        name = self.task.target_object
        if self._settled is None:
            self._settled = self._settle_and_measure(name)
        m = self._settled
        reason: str | None
        success = False
        notes: list[str] = list(m.get("notes", ()))  # what the goal's own test found (tilted, not alone)
        if not self._executed:
            reason = "grasp_failed"
            notes.append("no plan was executed")
        elif self._aborted:
            reason = "collision_during_motion"
            notes.append(self._aborted)
        elif name not in self._ever_attached:
            reason = "grasp_failed"
            if self._ever_attached:
                notes.append(f"the suction picked {', '.join(self._ever_attached)} instead of {name}")
        elif m["in_region"] and m["stable"] and self._attached is None:
            success, reason = True, None
        elif self._slipped:
            reason = "grasp_slipped"
        elif self._attached == name:
            reason = "outside_target" if not m["in_region"] else "unstable_placement"
            notes.append("the object was still held by the suction at evaluation (never released)")
        elif not m["in_region"]:
            reason = "outside_target"
        else:
            reason = "unstable_placement"
        final = np.asarray(m["final_position"])
        fc_err = None
        predicted = None
        if candidate is not None:
            T = np.asarray(candidate.T, float)
            p0 = np.asarray(self._initial[name]["position"])
            predicted = T[:3, :3] @ p0 + T[:3, 3]
            if name in self._ever_attached:  # an object never picked was not placed: no error
                fc_err = float(np.linalg.norm(predicted - final) * 100.0)
        details = {
            "task": self.task.name,
            "seed": self._seed,
            "object": name,
            "reference": self.task.reference,
            "relation": self.task.relation,
            "initial_poses": self._initial,
            "final_poses": {n: self._pose_record(n) for n in self._objects},
            "predicted_position": None if predicted is None else predicted.tolist(),
            "moved_cm": {
                n: float(np.linalg.norm(np.asarray(self._pose_record(n)["position"]) - np.asarray(self._initial[n]["position"])) * 100)
                for n in self._objects
            },
            "attached_objects": list(self._ever_attached),
            "held_at_evaluation": self._attached,
            "events": list(self._events),
            "collisions": self._collisions[:20],
            "num_collisions": len(self._collisions),
            "aborted": self._aborted,
            "in_region": m["in_region"],
            "stable": m["stable"],
            "displacement_m": m["displacement_m"],
            "rotation_deg": m["rotation_deg"],
            "final_speed_mps": m["final_speed_mps"],
            "region": m["region"],
            "sim_time_s": self._sim_time,
            "max_tracking_error_rad": self._tracking_error,
            "notes": notes,
        }
        return Outcome(
            success=success,
            failure_reason=reason,
            final_position=final,
            target_error_cm=m["target_error_cm"],
            forecast_error_cm=fc_err,
            details=details,
        )

    def _region(self) -> dict | None:
        """The task's target region now (``_region_of`` its reference and region)."""
        return self._region_of(self.task.reference, self.task.region)

    def _region_of(self, reference: str, region: Mapping[str, Any]) -> dict | None:
        """A goal's target region now (in the frame of ``reference``, which moves with it, and
        its centre in the world): ``region`` as the task file declares it, else the reference's
        interior; None when there is neither."""
        ref = self._objects[reference]
        if not region.get("kind") and not ref.geom.interior:
            return None
        T_ref = self.object_pose(reference)
        if _is_cube(ref.spec):
            T_ref = face_up_frame(T_ref)  # a cube turned over offers its top region on the face now up
        reg = dict(region)
        margin = float(reg.get("margin", 0.0))
        if reg.get("kind"):
            out = {"kind": reg["kind"], "center": list(reg["center"]), "z_floor": reg["z_range"][0], "z_rim": reg["z_range"][1]}
            if reg["kind"] == "cylinder":
                out["radius"] = reg["radius"]
            else:
                out["half_extents"] = list(reg["half_extents"])
        else:
            it = ref.geom.interior or {}
            out = {"kind": it["kind"], "center": list(it.get("center", [0, 0])), "z_floor": it["z_floor"], "z_rim": it["z_rim"]}
            if it["kind"] == "cylinder":
                out["radius"] = max(it["radius"] - margin, 1e-3)
            else:
                out["half_extents"] = [max(h - margin, 1e-3) for h in it["half_extents"]]
        c_world = T_ref[:3, :3] @ np.array([*out["center"], out["z_floor"]]) + T_ref[:3, 3]
        out["center_world"] = c_world.tolist()
        out["T_world_ref"] = T_ref
        return out

    def _in_region(self, name: str, reg: dict | None) -> bool:
        """The task relation's success test on the true state of object ``name``
        (``_relation_holds``)."""
        return self._relation_holds(name, self.task.reference, reg, self.task.relation, self.task.relation_params)

    def _relation_holds(self, name: str, reference: str, reg: dict | None, relation: str, params: Mapping[str, Any]) -> bool:
        """Whether ``relation`` (its registered kind's ``holds``, with ``params``) holds between
        object ``name`` and ``reference`` in their true state, against the target region ``reg``
        (``_region_of``; None for a kind judged by footprints); never for an object that fell off
        the table (``off_the_table``)."""
        T_obj = self.object_pose(name)
        if off_the_table(T_obj):
            return False
        state = FinalState(
            object_pose=T_obj,
            object_hull=self._objects[name].geom.hull,
            reference_pose=reg["T_world_ref"] if reg is not None else self.object_pose(reference),
            reference_hull=self._objects[reference].geom.hull,
            region=None if reg is None else {k: v for k, v in reg.items() if k not in ("T_world_ref", "center_world")},
            tolerances=dict(self.task.success),
            table_height=0.0,  # the table top is the world's z = 0
            base_yaw=0.0,
            cameras={c.name: c.T_world_cam for c in self._cameras},
        )
        return bool(relation_kind(relation).holds(state, dict(params)))

    def _settle_and_measure(self, name: str) -> dict:
        """Free settling, then the stability window; returns the measurements of the success test."""
        p = self._p
        body = self._objects[name].body
        for _ in range(int(round(self.cfg.release_settle_s / self.dt))):
            self._step()
        p0, q0 = p.getBasePositionAndOrientation(body)
        p0 = np.asarray(p0)
        r0 = Rotation.from_quat(q0)
        disp = rot = 0.0
        for _ in range(int(round(self.cfg.settle_time_s / self.dt))):
            self._step()
            pos, q = p.getBasePositionAndOrientation(body)
            disp = max(disp, float(np.linalg.norm(np.asarray(pos) - p0)))
            rot = max(rot, float(np.degrees((Rotation.from_quat(q) * r0.inv()).magnitude())))
        v, _ = p.getBaseVelocity(body)
        speed = float(np.linalg.norm(v))
        s = self.task.success
        stable = disp <= s["max_displacement"] and rot <= s["max_rotation_deg"] and speed <= s["max_speed"]
        reg = self._region()
        final = np.asarray(p.getBasePositionAndOrientation(body)[0])
        in_region = self._in_region(name, reg)
        extra_notes = []
        if off_the_table(self.object_pose(name)):
            extra_notes.append(f"{name} fell off the table (its centre at z = {final[2]:.2f} m)")
        if in_region and s.get("max_tilt_deg") is not None:  # upright
            z = self.object_pose(name)[:3, 2]
            tilt = float(np.degrees(np.arccos(np.clip(z[2] / np.linalg.norm(z), -1.0, 1.0))))
            if tilt > float(s["max_tilt_deg"]):
                in_region = False
                extra_notes.append(f"{name} came to rest tilted {tilt:.0f} deg, above success.max_tilt_deg {s['max_tilt_deg']:g}")
        if in_region and s.get("exclusive"):  # only this object
            also = [n for n in self._objects if n not in (name, self.task.reference) and self._in_region(n, reg)]
            if also:
                in_region = False
                extra_notes.append(f"{', '.join(also)} also ended meeting the goal, and success.exclusive asks for {name} only")
        cw = np.asarray(reg["center_world"]) if reg is not None else self.object_pose(self.task.reference)[:3, 3]
        region_json = None if reg is None else {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in reg.items() if k != "T_world_ref"}
        return {
            "in_region": bool(in_region),
            "stable": bool(stable),
            "displacement_m": disp,
            "rotation_deg": rot,
            "final_speed_mps": speed,
            "final_position": final.tolist(),
            "target_error_cm": float(np.hypot(*(final[:2] - cw[:2])) * 100.0),
            "region": region_json,
            "notes": extra_notes,
        }

    def _pose_record(self, name: str) -> dict:
        pos, q = self._p.getBasePositionAndOrientation(self._objects[name].body)
        return {"position": [float(v) for v in pos], "quat_wxyz": _quat_wxyz(q)}
