"""What the viewer shows, gathered from a path (``from_path``: a run directory, a recorded
observation, a PLY file) or from a live pipeline (``from_live``).

``ViewData`` holds world-frame numpy data only (metres; colours in [0,1]); the viewer turns it
into viser scene nodes. From a run directory it reads ``episode.json`` (task, candidates with
transforms, scores and terms, selection, plan) and ``scene.ply``: the point-cloud layout
(``x y z red green blue instance``, instance = object index of ``episode.json``'s
``scene.objects``) or the 3DGS layout (``f_dc_*``, ``opacity``, ``scale_*``, ``rot_*``); without
an ``instance`` property the objects' points are cut out by their bounding boxes.

A recorded observation (a capture folder, a nerfstudio dataset, or any format a plugin's
``fgs_load_observation`` loader recognises) is read through that hook, never by this package's
own parser: its cameras (pose, intrinsics, image) and the points of every valid depth pixel,
grouped by the detections' labels when the frames carry masks.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

from fgs_core.app.records import episode_problem
from fgs_core.errors import FgsError
from fgs_core.safe_text import printable

__all__ = ["ViewerError", "Primitives", "CameraView", "ViewData", "KINDS", "read_ply_or_viewer_error", "from_path", "from_run_dir",
           "from_observation", "from_ply", "from_live"]

SH_C0 = 0.28209479177387814
#: what ``fgs view PATH`` accepts, for its help and its error
KINDS = (
    "a run directory of `fgs run` (episode.json)",
    "a capture folder (capture.json, as `fgs capture` writes)",
    "a nerfstudio dataset (transforms.json with depth_file_path per frame)",
    "a PLY file (.ply: the 3DGS layout or a point cloud)",
)
#: at most this many points of a recorded observation are shown (every k-th valid pixel)
MAX_OBSERVATION_POINTS = 300_000


class ViewerError(FgsError):
    """The viewer cannot show what it was given, or cannot listen where it was told."""


@dataclass
class Primitives:
    """Points (N,3) with colours (N,3) in [0,1], and optionally Gaussians: covariances
    (N,3,3) and opacities (N,) in [0,1]; ``sh`` (N,K,3): a 3DGS file's spherical-harmonics
    coefficients of degree >= 1 (``fgs_viewer.sh``), with which the viewer draws the colour
    seen from its camera (``colors`` is the degree-0 colour)."""

    points: np.ndarray
    colors: np.ndarray
    covariances: np.ndarray | None = None
    opacities: np.ndarray | None = None
    sh: np.ndarray | None = None

    @property
    def sh_degree(self) -> int:
        return 0 if self.sh is None else int(round(np.sqrt(self.sh.shape[1]))) - 1

    def subset(self, mask: np.ndarray) -> "Primitives":
        return Primitives(
            self.points[mask],
            self.colors[mask],
            None if self.covariances is None else self.covariances[mask],
            None if self.opacities is None else self.opacities[mask],
            None if self.sh is None else self.sh[mask],
        )

    def moved(self, T: np.ndarray) -> "Primitives":
        """x' = R x + t and covariances R S R^T (world frame); drawn in the degree-0 colours
        (the view-dependent part is not rotated)."""
        R, t = np.asarray(T)[:3, :3], np.asarray(T)[:3, 3]
        cov = None if self.covariances is None else np.einsum("ij,njk,lk->nil", R, self.covariances, R)
        return Primitives(self.points @ R.T + t, self.colors, cov, self.opacities)

    def view_colors(self, eye: np.ndarray) -> np.ndarray:
        """(N,3) colours in [0,1] seen from the camera centre ``eye`` (world): the SH colour
        where the primitives have SH coefficients, else ``colors``."""
        if self.sh is None:
            return self.colors
        from fgs_viewer.sh import view_colors

        return view_colors(self.points, self.sh, eye)

    def finite(self) -> np.ndarray:
        """(N,) bool: the primitives whose position, colour and Gaussian values are all finite."""
        ok = np.all(np.isfinite(self.points), axis=1) & np.all(np.isfinite(self.colors), axis=1)
        if self.covariances is not None:
            ok &= np.all(np.isfinite(self.covariances.reshape(len(ok), -1)), axis=1)
        if self.opacities is not None:
            ok &= np.isfinite(self.opacities.reshape(len(ok)))
        if self.sh is not None:
            ok &= np.all(np.isfinite(self.sh.reshape(len(ok), -1)), axis=1)
        return ok

    def __len__(self) -> int:
        return len(self.points)


@dataclass
class CameraView:
    """One camera of a recorded observation: ``K`` (3x3 pixels), ``T_world_cam`` (4x4, OpenCV
    camera frame), its image ``rgb`` (H,W,3 uint8) when known."""

    name: str
    K: np.ndarray
    width: int
    height: int
    T_world_cam: np.ndarray
    rgb: np.ndarray | None = None


@dataclass
class ViewData:
    """Everything one view shows. ``candidates``: dicts with ``index``, ``rank``, ``T``
    (4x4), ``score``, ``terms``, ``feasible``, ``reason``. ``arm_path``: (T, J, 3) joint frame
    positions of the planned motion (the last column the TCP), ``arm_times`` (T,) seconds.
    ``kind`` says what was opened (``run``, ``capture``, ``nerfstudio``, ``ply``, ``live``, or a
    loader's format name); ``notes`` are lines about it for the panel and ``fgs view --once``."""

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
    cameras: list[CameraView] = field(default_factory=list)
    kind: str = ""
    notes: list[str] = field(default_factory=list)
    #: the scene's up axis (``fgs_viewer.framing.UP_AXES``) and whether the camera starts
    #: framing its bounds (else on the robot's table, for the robot's world frame)
    up: str = "+z"
    framed: bool = False
    #: a plan of several goals (``episode.json``'s ``sequence``): each step's ``step``, ``object``,
    #: ``T`` (4x4, the forecast it executed, applied to the object where the steps before left
    #: it), ``residual`` (object id -> (3,) the measured correction applied after the step),
    #: ``why``, ``plan`` (its status) and ``goal`` (None for a buffer move); ``poses_after`` composes them
    steps: list[dict] = field(default_factory=list)
    #: with ``steps``: the index of the step whose forecast ``candidates`` are (``moved`` is its object)
    candidate_step: int = 0

    def ranked(self) -> list[dict]:
        return sorted(self.candidates, key=lambda c: c["rank"])

    def poses_after(self, k: int) -> dict[str, np.ndarray]:
        """World-frame 4x4 motion of every object the first ``k`` steps moved (0: none): each
        step's forecast, then the corrections measured after it, in order."""
        out: dict[str, np.ndarray] = {}
        for st in self.steps[: max(0, int(k))]:
            out[st["object"]] = np.asarray(st["T"], dtype=float) @ out.get(st["object"], np.eye(4))
            for oid, v in st.get("residual", {}).items():
                D = np.eye(4)
                D[:3, 3] = v
                out[oid] = D @ out.get(oid, np.eye(4))
        return out


def _steps(sequence: Mapping[str, Any] | None) -> list[dict]:
    """The executed or forecast steps of ``episode.json``'s ``sequence`` (those with a selected candidate)."""
    out = []
    for st in (sequence or {}).get("steps") or []:
        sel = ((st.get("forecast") or {}).get("selected_candidate")) or {}
        obj = (st.get("task_spec") or {}).get("object")
        if not sel.get("transform") or not obj:
            continue
        residual = {e["object"]: np.asarray(e["residual_m"], dtype=float) for e in ((st.get("update") or {}).get("objects") or [])
                    if e.get("applied") and e.get("residual_m") is not None}
        out.append({"step": int(st.get("step", len(out))), "object": str(obj), "T": np.asarray(sel["transform"], dtype=float),
                    "residual": residual, "why": str(st.get("why") or ""), "plan": str((st.get("plan") or {}).get("status", "")),
                    "goal": st.get("goal")})
    return out


# --------------------------------------------------------------------------- PLY

def read_ply_or_viewer_error(path: str) -> tuple[dict[str, np.ndarray], list[str]]:
    """The vertex properties of a PLY (name -> array) and its comments (``fgs_core.geometry.ply.read_vertices``),
    a file it cannot read being a ``ViewerError``."""
    from fgs_core.geometry.ply import PlyError, read_vertices

    try:
        ply = read_vertices(path)
    except (PlyError, OSError) as exc:
        raise ViewerError(str(exc)) from None
    return ply.properties, ply.comments


def _primitives_from_ply(props: Mapping[str, np.ndarray], path: str = "scene.ply") -> Primitives:
    if not all(k in props for k in ("x", "y", "z")):
        raise ViewerError(f"{path} has no x, y, z vertex properties: not a point cloud or a 3DGS PLY")
    pts = np.stack([props["x"], props["y"], props["z"]], axis=1).astype(float)
    if all(k in props for k in ("red", "green", "blue")):
        col = np.stack([props["red"], props["green"], props["blue"]], axis=1).astype(float) / 255.0
    elif all(f"f_dc_{i}" in props for i in range(3)):
        col = np.clip(0.5 + SH_C0 * np.stack([props[f"f_dc_{i}"] for i in range(3)], axis=1).astype(float), 0.0, 1.0)
    else:
        col = np.full((len(pts), 3), 0.6)
    sh = None
    rest = sorted((k for k in props if k.startswith("f_rest_")), key=lambda k: (len(k), k))
    if rest:
        from fgs_viewer.sh import REST_COUNTS, coefficients, degree_of_rest

        if degree_of_rest(len(rest)) is None:
            valid = ", ".join(f"{k} for degree {d}" for d, k in REST_COUNTS.items())
            raise ViewerError(f"{path}: {len(rest)} f_rest properties match no SH degree (3 x ((d+1)^2 - 1): {valid}); "
                              "the file must hold all the coefficients of one degree")
        if rest != [f"f_rest_{i}" for i in range(len(rest))]:
            raise ViewerError(f"{path}: the {len(rest)} f_rest properties must be f_rest_0 .. f_rest_{len(rest) - 1}, found {rest}")
        if all(f"f_dc_{i}" in props for i in range(3)):
            sh = coefficients(np.stack([props[f"f_dc_{i}"] for i in range(3)], axis=1), np.stack([props[k] for k in rest], axis=1))
    cov = opa = None
    if all(f"scale_{i}" in props for i in range(3)) and all(f"rot_{i}" in props for i in range(4)) and "opacity" in props:
        from scipy.spatial.transform import Rotation

        s = np.exp(np.stack([props[f"scale_{i}"] for i in range(3)], axis=1).astype(float))
        q = np.stack([props[f"rot_{i}"] for i in range(4)], axis=1).astype(float)  # w, x, y, z
        q /= np.maximum(np.linalg.norm(q, axis=1, keepdims=True), 1e-12)
        R = Rotation.from_quat(q[:, [1, 2, 3, 0]]).as_matrix()
        cov = np.einsum("nij,nj,nkj->nik", R, s * s, R)
        opa = 1.0 / (1.0 + np.exp(-props["opacity"].astype(float)))
    return Primitives(pts, col, cov, opa, sh)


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
    try:
        with open(ep_path) as fh:
            ep = json.load(fh)
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ViewerError(f"{ep_path}: cannot be read as JSON ({exc}); the run may not have finished writing it") from None
    problem = episode_problem(ep)
    if problem is not None:
        raise ViewerError(f"{printable(ep_path)}: {problem}; not an episode record fgs run wrote (rerun it)")
    try:
        return _view_of_episode(run_dir, ep)
    except (KeyError, TypeError, ValueError, IndexError, AttributeError) as exc:  # deeper than the top level: one line, not a traceback
        raise ViewerError(f"{printable(ep_path)}: not an episode record fgs run wrote ({type(exc).__name__}: {printable(exc)}); rerun it") from None


def _view_of_episode(run_dir: str, ep: dict) -> ViewData:
    """``from_run_dir``'s view of a read ``episode.json``."""
    view = ViewData(instruction=str(ep.get("instruction", "")), task_spec=ep.get("task_spec"), source=os.path.abspath(run_dir), kind="run")
    view.candidates = _candidates(ep.get("candidates") or [])
    view.selected = ep.get("selected")
    view.selector = str(ep.get("selector", ""))
    if view.task_spec:
        view.moved = view.task_spec.get("object")
    objects = (ep.get("scene") or {}).get("objects") or []
    ply = os.path.join(run_dir, (ep.get("files") or {}).get("scene", "scene.ply"))
    if os.path.isfile(ply):
        props, _ = read_ply_or_viewer_error(ply)
        prim = _primitives_from_ply(props, ply)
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
    view.steps = _steps(ep.get("sequence"))
    if view.steps:  # the episode's candidates are the last step's that was forecast and planned
        chosen = next((c["T"] for c in view.candidates if c["index"] == view.selected), None)
        k = next((i for i in range(len(view.steps) - 1, -1, -1) if chosen is not None and np.allclose(view.steps[i]["T"], chosen)), len(view.steps) - 1)
        view.candidate_step, view.moved = k, view.steps[k]["object"]
    n = sum(len(p) for p in view.objects.values()) + (len(view.background) if view.background is not None else 0)
    view.notes = [f"{len(view.candidates)} candidates, selected {view.selected}, plan {view.plan_status}, {n} primitives"]
    if view.steps:
        view.notes.append(f"{len(view.steps)} steps of a plan of several goals (the step slider shows the scene after each)")
    rrd = (ep.get("files") or {}).get("rerun")
    if rrd and os.path.isfile(os.path.join(run_dir, rrd)):
        view.notes.append(f"rerun recording: {os.path.join(run_dir, rrd)} (open it with `rerun {os.path.join(run_dir, rrd)}`)")
    return view


def _kinds_error(path: str, why: str) -> ViewerError:
    return ViewerError(f"{path!r} {why}; fgs view shows " + "; ".join(KINDS))


def from_path(path: str, system: Any = None, up: str | None = None) -> ViewData:
    """The view of ``path``, whatever of ``KINDS`` it is: a run directory (or its
    ``episode.json``), a PLY file, else a recorded observation that a plugin's
    ``fgs_load_observation`` loader recognises (a capture folder, a nerfstudio dataset, a
    third party's format). ``ViewerError`` listing the kinds for anything else; a loader's
    own ``ObservationError`` for a recording that is its format but malformed. ``up``: the
    scene's up axis (``fgs_viewer.framing.UP_AXES``; checked first); given, the camera
    starts framing the scene's bounds, whatever the kind (a PLY file is always framed)."""
    if up is not None:
        from fgs_viewer.framing import parse_up

        up = parse_up(up)
    view = _from_path(path, system)
    if up is not None:
        view.up, view.framed = up, True
    return view


def _from_path(path: str, system: Any = None) -> ViewData:
    path = os.path.expanduser(str(path))
    if not os.path.exists(path):
        raise _kinds_error(path, "does not exist")
    if os.path.isfile(path) and path.lower().endswith(".ply"):
        return from_ply(path)
    if os.path.isdir(path) and os.path.isfile(os.path.join(path, "episode.json")):
        return from_run_dir(path)
    if os.path.isfile(path) and os.path.basename(path) == "episode.json":
        return from_run_dir(os.path.dirname(os.path.abspath(path)))
    if system is None:
        from fgs_core.registry import get_plugin_system

        system = get_plugin_system()
    from fgs_core.types import Observation

    obs = system.hook.fgs_load_observation(path=path, config={})
    if obs is None:
        if os.path.isdir(path) and os.path.isdir(os.path.join(path, ".hydra")):
            raise ViewerError(f"{path!r} is a run directory without episode.json: the run has not finished (or failed before "
                              "writing it); see its run.log")
        loaders = sorted({system.pm.get_name(i.plugin) for i in system.hook.fgs_load_observation.get_hookimpls()})
        hint = "" if loaders else " (no plugin that loads recorded observations is active: is fgs_recorded disabled?)"
        raise _kinds_error(path, "is none of the kinds fgs view knows" + hint)
    if not isinstance(obs, Observation):
        raise ViewerError(f"the loader for {path!r} returned {type(obs).__name__}, not an Observation")
    return from_observation(obs, source=path)


def from_observation(obs: Any, source: str = "", max_points: int = MAX_OBSERVATION_POINTS) -> ViewData:
    """The view of a recorded ``Observation``: every camera (pose, intrinsics, image) and the
    world points of its valid depth pixels in their colours, at most ``max_points`` in all
    (every k-th pixel). Pixels under a detection's mask form the object named by its label
    (``label``, then ``label_2``... for a second instance in the same frame); the rest is the
    background."""
    from fgs_core.geometry.points import backproject

    meta = dict(getattr(obs, "metadata", None) or {})
    kind = {"fgs-capture": "capture"}.get(str(meta.get("format", "")), str(meta.get("format") or "observation"))
    view = ViewData(instruction=str(meta.get("instruction") or ""), source=os.path.abspath(source) if source else "", kind=kind)
    total = sum(int(np.count_nonzero(f.valid_depth())) for f in obs.frames)
    step = max(1, int(np.ceil(total / max(int(max_points), 1))))
    bg_pts, bg_col, obj_pts, obj_col = [], [], {}, {}
    n_det = 0
    for f in obs.frames:
        cam = f.camera
        view.cameras.append(CameraView(cam.name, np.asarray(cam.K, float), int(cam.width), int(cam.height),
                                       np.asarray(cam.T_world_cam, float), np.asarray(f.rgb, np.uint8)))
        pts, pix = backproject(f.depth, cam)
        pts, pix = pts[::step], pix[::step]
        col = np.asarray(f.rgb, float).reshape(-1, 3)[pix] / 255.0
        taken = np.zeros(len(pix), dtype=bool)
        seen: dict[str, int] = {}
        for det in f.detections:
            n_det += 1
            inside = np.asarray(det.mask, bool).reshape(-1)[pix] & ~taken
            taken |= inside
            seen[det.label] = seen.get(det.label, 0) + 1
            name = det.label if seen[det.label] == 1 else f"{det.label}_{seen[det.label]}"
            obj_pts.setdefault(name, []).append(pts[inside])
            obj_col.setdefault(name, []).append(col[inside])
        bg_pts.append(pts[~taken])
        bg_col.append(col[~taken])
    view.background = Primitives(np.concatenate(bg_pts) if bg_pts else np.zeros((0, 3)), np.concatenate(bg_col) if bg_col else np.zeros((0, 3)))
    view.objects = {k: Primitives(np.concatenate(obj_pts[k]), np.concatenate(obj_col[k])) for k in obj_pts}
    cams = ", ".join(f"{c.name} {c.width}x{c.height}" for c in view.cameras)
    shown = len(view.background) + sum(len(p) for p in view.objects.values())
    view.notes = [f"{len(view.cameras)} cameras ({cams}), {shown} points" + (f" (1 in {step} valid pixels)" if step > 1 else ""),
                  f"{n_det} detections" + (f": {', '.join(sorted(view.objects))}" if view.objects else "")]
    if obs.robot is not None:
        view.notes.append(f"robot joint state: {len(obs.robot.joint_names)} joints")
    for w in meta.get("warnings") or ():
        view.notes.append(f"warning: {w}")
    return view


def from_ply(path: str) -> ViewData:
    """The view of a PLY file: the 3DGS layout as Gaussians (in their SH colour where the file
    has coefficients of degree >= 1), a point cloud as points; with an ``instance`` property
    (the point cloud's ``scene.ply``) each instance >= 0 is an object. Primitives with a
    non-finite value are left out, and the notes say how many."""
    props, _ = read_ply_or_viewer_error(path)
    prim = _primitives_from_ply(props, path)
    ok = prim.finite()
    dropped = int(len(ok) - ok.sum())
    if dropped:
        prim = prim.subset(ok)
    gaussian = prim.covariances is not None
    view = ViewData(source=os.path.abspath(path), kind="ply", framed=True)
    if "instance" in props:
        inst = np.asarray(props["instance"]).astype(int)[ok]
        for k in np.unique(inst[inst >= 0]):
            view.objects[f"instance_{k}"] = prim.subset(inst == k)
        view.background = prim.subset(inst < 0)
    else:
        view.background = prim
    layout = "3DGS layout" if gaussian else "point cloud"
    what = f"{len(prim)} Gaussians" if gaussian else f"{len(prim)} points"
    colour = f", SH degree {prim.sh_degree} (colour follows the view)" if prim.sh_degree else ""
    view.notes = [f"{layout}, {what}{colour}" + (f", {len(view.objects)} instances" if view.objects else "")]
    if dropped:
        view.notes.append(f"{dropped} primitives with non-finite values left out")
    if len(prim):
        from fgs_viewer.framing import robust_bounds

        lo, hi = robust_bounds(prim.points)
        size = lambda v: " x ".join(f"{x:.3g}" for x in v)  # noqa: E731
        view.notes.append(f"extent {size(hi - lo)} (x y z, 1st-99th percentile; all: {size(prim.points.max(0) - prim.points.min(0))})")
    return view


def from_live(scene: Any, forecast: Any = None, task: Any = None, plan: Any = None, robot: Mapping[str, Any] | None = None,
              instruction: str = "") -> ViewData:
    """The view of a pipeline in progress: a ``Scene`` and, when known, the ``Forecast``, the
    ``TaskSpec`` and the ``Plan``."""
    view = ViewData(instruction=instruction or (getattr(task, "instruction", "") or ""), source="live", kind="live")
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
