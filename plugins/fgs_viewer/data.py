"""What the viewer shows, gathered from a run directory or from a live pipeline.

``ViewData`` holds world-frame numpy data only (metres; colours in [0,1]); the viewer turns it
into viser scene nodes. From a run directory it reads ``episode.json`` (task, candidates with
transforms, scores and terms, selection, plan) and ``scene.ply``: the point-cloud layout
(``x y z red green blue instance``, instance = object index of ``episode.json``'s
``scene.objects``) or the 3DGS layout (``f_dc_*``, ``opacity``, ``scale_*``, ``rot_*``); without
an ``instance`` property the objects' points are cut out by their bounding boxes.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

from fgs_core.interfaces import FgsError

__all__ = ["ViewerError", "Primitives", "ViewData", "read_ply", "from_run_dir", "from_live"]

SH_C0 = 0.28209479177387814


class ViewerError(FgsError):
    """The viewer cannot show what it was given, or cannot listen where it was told."""


@dataclass
class Primitives:
    """Points (N,3) with colours (N,3) in [0,1], and optionally Gaussians: covariances
    (N,3,3) and opacities (N,) in [0,1]."""

    points: np.ndarray
    colors: np.ndarray
    covariances: np.ndarray | None = None
    opacities: np.ndarray | None = None

    def subset(self, mask: np.ndarray) -> "Primitives":
        return Primitives(
            self.points[mask],
            self.colors[mask],
            None if self.covariances is None else self.covariances[mask],
            None if self.opacities is None else self.opacities[mask],
        )

    def moved(self, T: np.ndarray) -> "Primitives":
        """x' = R x + t and covariances R S R^T (world frame)."""
        R, t = np.asarray(T)[:3, :3], np.asarray(T)[:3, 3]
        cov = None if self.covariances is None else np.einsum("ij,njk,lk->nil", R, self.covariances, R)
        return Primitives(self.points @ R.T + t, self.colors, cov, self.opacities)

    def __len__(self) -> int:
        return len(self.points)


@dataclass
class ViewData:
    """Everything one view shows. ``candidates``: dicts with ``index``, ``rank``, ``T``
    (4x4), ``score``, ``terms``, ``feasible``, ``reason``. ``arm_path``: (T, J, 3) joint frame
    positions of the planned motion (the last column the TCP), ``arm_times`` (T,) seconds."""

    instruction: str = ""
    task_spec: Mapping[str, Any] | None = None
    background: Primitives | None = None
    objects: dict[str, Primitives] = field(default_factory=dict)
    moved: str | None = None
    candidates: list[dict] = field(default_factory=list)
    selected: int | None = None
    selector: str = ""
    grasp_pose: np.ndarray | None = None
    place_pose: np.ndarray | None = None
    arm_path: np.ndarray | None = None
    arm_times: np.ndarray | None = None
    plan_status: str | None = None
    source: str = ""

    def ranked(self) -> list[dict]:
        return sorted(self.candidates, key=lambda c: c["rank"])


# --------------------------------------------------------------------------- PLY

def read_ply(path: str) -> tuple[dict[str, np.ndarray], list[str]]:
    """The vertex properties of a PLY (name -> array) and its comments (``fgs_core.ply``)."""
    from fgs_core.ply import PlyError, read_vertices

    try:
        ply = read_vertices(path)
    except (PlyError, OSError) as exc:
        raise ViewerError(str(exc)) from None
    return ply.properties, ply.comments


def _primitives_from_ply(props: Mapping[str, np.ndarray]) -> Primitives:
    if not all(k in props for k in ("x", "y", "z")):
        raise ViewerError("scene.ply has no x, y, z vertex properties")
    pts = np.stack([props["x"], props["y"], props["z"]], axis=1).astype(float)
    if all(k in props for k in ("red", "green", "blue")):
        col = np.stack([props["red"], props["green"], props["blue"]], axis=1).astype(float) / 255.0
    elif all(f"f_dc_{i}" in props for i in range(3)):
        col = np.clip(0.5 + SH_C0 * np.stack([props[f"f_dc_{i}"] for i in range(3)], axis=1).astype(float), 0.0, 1.0)
    else:
        col = np.full((len(pts), 3), 0.6)
    cov = opa = None
    if all(f"scale_{i}" in props for i in range(3)) and all(f"rot_{i}" in props for i in range(4)) and "opacity" in props:
        from scipy.spatial.transform import Rotation

        s = np.exp(np.stack([props[f"scale_{i}"] for i in range(3)], axis=1).astype(float))
        q = np.stack([props[f"rot_{i}"] for i in range(4)], axis=1).astype(float)  # w, x, y, z
        q /= np.maximum(np.linalg.norm(q, axis=1, keepdims=True), 1e-12)
        R = Rotation.from_quat(q[:, [1, 2, 3, 0]]).as_matrix()
        cov = np.einsum("nij,nj,nkj->nik", R, s * s, R)
        opa = 1.0 / (1.0 + np.exp(-props["opacity"].astype(float)))
    return Primitives(pts, col, cov, opa)


# --------------------------------------------------------------------------- builders


def _candidates(cands: list[dict]) -> list[dict]:
    out = []
    for c in cands:
        out.append(
            {
                "index": int(c["index"]),
                "rank": int(c.get("rank", c["index"])),
                "T": np.asarray(c["transform"], dtype=float),
                "score": float(c["score"]) if c.get("score") is not None else float("nan"),
                "terms": {k: float(v) for k, v in (c.get("terms") or {}).items() if v is not None},
                "feasible": bool(c.get("feasible", True)),
                "reason": str(c.get("reason", "")),
            }
        )
    return out


def _arm_path(plan: Mapping[str, Any], robot: Mapping[str, Any] | None) -> tuple[np.ndarray | None, np.ndarray | None]:
    segs = plan.get("segments") or []
    if not segs:
        return None, None
    from fgs_core.config import RobotConfig, resolve_urdf

    from fgs_viewer.kinematics import load_chain

    r = {**RobotConfig().__dict__, **dict(robot or {})}
    try:
        chain = load_chain(resolve_urdf(str(r["urdf"])), r["tool_frame"], r["tcp_offset"], r["base_xyz"], r["base_rpy"])
    except Exception:  # no URDF on this machine: show the scene without the arm
        return None, None
    names, rows, times = None, [], []
    t0 = 0.0
    for s in segs:
        tr = s["trajectory"]
        names = tr["joint_names"]
        t = np.asarray(tr["times"], dtype=float)
        rows.append(np.asarray(tr["positions"], dtype=float))
        times.append(t0 + t)
        t0 += float(t[-1]) if len(t) else 0.0
    pos, ts = np.vstack(rows), np.concatenate(times)
    return chain.path(names, pos), ts


def _robot_from_run_dir(run_dir: str) -> Mapping[str, Any] | None:
    path = os.path.join(run_dir, ".hydra", "config.yaml")
    if not os.path.isfile(path):
        return None
    from omegaconf import OmegaConf

    try:
        cfg = OmegaConf.load(path)
        return OmegaConf.to_container(cfg.robot, resolve=False) if "robot" in cfg else None
    except Exception:
        return None


def from_run_dir(run_dir: str) -> ViewData:
    """The view of a finished run (``episode.json`` and ``scene.ply`` of ``fgs run``)."""
    ep_path = os.path.join(run_dir, "episode.json")
    if not os.path.isfile(ep_path):
        raise ViewerError(f"{run_dir!r} is not a run directory: it has no episode.json (run `fgs run hydra.run.dir={run_dir}` first)")
    with open(ep_path) as fh:
        ep = json.load(fh)
    view = ViewData(instruction=str(ep.get("instruction", "")), task_spec=ep.get("task_spec"), source=os.path.abspath(run_dir))
    view.candidates = _candidates(ep.get("candidates") or [])
    view.selected = ep.get("selected")
    view.selector = str(ep.get("selector", ""))
    if view.task_spec:
        view.moved = view.task_spec.get("object")
    objects = (ep.get("scene") or {}).get("objects") or []
    ply = os.path.join(run_dir, (ep.get("files") or {}).get("scene", "scene.ply"))
    if os.path.isfile(ply):
        props, _ = read_ply(ply)
        prim = _primitives_from_ply(props)
        taken = np.zeros(len(prim), dtype=bool)
        table_z = float((ep.get("scene") or {}).get("table_height", 0.0) or 0.0)
        for k, o in enumerate(objects):
            if "instance" in props:
                m = np.asarray(props["instance"]) == k
            else:
                # the bounding box, grown a little, above the table top (whose points the box also holds)
                lo = np.asarray(o["bounds"]["lower"]) - 0.003
                hi = np.asarray(o["bounds"]["upper"]) + 0.003
                lo[2] = max(lo[2], table_z + 0.003)
                m = np.all((prim.points >= lo) & (prim.points <= hi), axis=1) & ~taken
            taken |= m
            view.objects[o["id"]] = prim.subset(m)
        view.background = prim.subset(~taken)
    plan = ep.get("plan") or {}
    view.plan_status = plan.get("status")
    view.grasp_pose = None if plan.get("grasp_pose") is None else np.asarray(plan["grasp_pose"], dtype=float)
    view.place_pose = None if plan.get("place_pose") is None else np.asarray(plan["place_pose"], dtype=float)
    view.arm_path, view.arm_times = _arm_path(plan, _robot_from_run_dir(run_dir))
    return view


def from_live(scene: Any, forecast: Any = None, task: Any = None, plan: Any = None, robot: Mapping[str, Any] | None = None,
              instruction: str = "") -> ViewData:
    """The view of a pipeline in progress: a ``Scene`` and, when known, the ``Forecast``, the
    ``TaskSpec`` and the ``Plan``."""
    view = ViewData(instruction=instruction or (getattr(task, "instruction", "") or ""), source="live")
    if task is not None:
        view.task_spec = task.to_json()
        view.moved = task.object_id
    for o in scene.objects:
        view.objects[o.id] = Primitives(np.asarray(o.points, float), np.clip(np.asarray(o.colors, float), 0, 1))
    bg = getattr(scene, "background", None)
    if bg is not None and len(getattr(bg, "points", ())):
        view.background = Primitives(np.asarray(bg.points, float), np.clip(np.asarray(bg.colors, float), 0, 1))
    if forecast is not None:
        view.candidates = _candidates(forecast.to_json()["candidates"])
        view.selected = forecast.selected
        view.selector = forecast.selector
    if plan is not None:
        pj = plan.to_json()
        view.plan_status = pj["status"]
        view.grasp_pose = None if plan.grasp_pose is None else np.asarray(plan.grasp_pose, float)
        view.place_pose = None if plan.place_pose is None else np.asarray(plan.place_pose, float)
        view.arm_path, view.arm_times = _arm_path(pj, robot)
    return view
