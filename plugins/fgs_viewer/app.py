"""The browser 3D viewer (viser): a run's scene, its forecast candidates, the grasp and the
planned arm motion, and, when asked, a choice among the candidates; or a recorded
observation's cameras and points, or a PLY file (``serve_path``, ``fgs view PATH``).

Scene tree: ``/scene`` (background and the objects at their observed poses), ``/candidates``
(the moved object's primitives at each candidate's forecast pose: one shown at a time,
stepped with the *candidate rank* slider, or all with *show all*), ``/selected`` (the chosen
forecast, in its own colours), ``/grasp`` and ``/place`` (tool-centre-point frames) and
``/motion`` (the tool-centre-point path and the arm's joint-frame skeleton at the *motion
time* slider), ``/cameras/<name>`` (a recorded observation's cameras: a frustum at each pose
with its image). The panel lists the instruction, the grounded task, the number of candidates
and the current candidate's score and terms. ``ask(...)`` adds one *Choose* button per offered
candidate and blocks until one is clicked.

The server listens on 127.0.0.1 unless another host is given; a port already in use is an
error (``ViewerError``), never silently another port. Port 0 picks a free one.
"""

from __future__ import annotations

import json
import os
import socket
import threading
import time
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from fgs_viewer.config import ViewerAddress
from fgs_viewer.data import Primitives, ViewData, ViewerError, from_path, from_run_dir

__all__ = ["ForecastViewer", "serve_path", "summary", "name_run_dir", "rerun_command", "check_port", "import_viser"]

EXTRA = "pip install forecast-gs[viewer]"
_CANDIDATE_RGB = np.array([0.15, 0.55, 1.0])
_SELECTED_RGB = np.array([0.1, 0.9, 0.2])
_KIND_NAMES = {"run": "run directory", "capture": "capture folder", "nerfstudio": "nerfstudio dataset", "ply": "PLY file", "live": "live run"}


def _kind_name(kind: str) -> str:
    return _KIND_NAMES.get(kind, f"recorded observation ({kind})")


def import_viser():
    """The viser module, or an ImportError naming the extra."""
    try:
        import viser
    except ImportError as exc:
        raise ImportError(f"the viewer needs viser: install it with `{EXTRA}` ({exc})") from exc
    return viser


def check_port(host: str, port: int) -> None:
    """``ViewerError`` when ``host:port`` cannot be bound (in use, or not an address here)."""
    if port == 0:
        return
    if not 0 < int(port) < 65536:
        raise ViewerError(f"viewer port {port} is not a TCP port (1-65535, or 0 for any free one)")
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    s = socket.socket(family, socket.SOCK_STREAM)
    try:
        s.bind((host, int(port)))
    except OSError as exc:
        in_use = getattr(exc, "errno", None) in (98, 48, 10048)
        why = "is already in use (another viewer or server?)" if in_use else f"cannot be opened ({exc})"
        raise ViewerError(f"viewer port {port} on {host} {why}; pass another port (--port N, or --port 0 for a free one)") from None
    finally:
        s.close()


def _wxyz(T: np.ndarray) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    x, y, z, w = Rotation.from_matrix(np.asarray(T)[:3, :3]).as_quat()
    return np.array([w, x, y, z])


def _fmt(v: float) -> str:
    return "nan" if not np.isfinite(v) else f"{v:.4f}"


class ForecastViewer:
    """A viser server showing one ``ViewData`` at a time (``show``), thread-safe for the
    pipeline thread and viser's callback threads."""

    def __init__(self, host: str = ViewerAddress.host, port: int = ViewerAddress.port, point_size: float = 0.004, verbose: bool = False) -> None:
        viser = import_viser()
        check_port(host, port)
        self.host = host
        self.server = viser.ViserServer(host=host, port=int(port), verbose=verbose)
        self.port = int(self.server.get_port())
        self.point_size = float(point_size)
        self._lock = threading.RLock()
        self._nodes: list[Any] = []
        self._gui: list[Any] = []
        self._cand_nodes: dict[int, Any] = {}
        self._candidates_shown, self._refresh_candidates = True, None
        self._view: ViewData | None = None
        self._choice: int | None = None
        self._chosen = threading.Event()
        self._choice_buttons: list[Any] = []
        self._arm: Any = None
        self.keep_open_s = 0.0
        # Gaussians drawn in their SH colour: (handle, primitives), recoloured from the last camera
        self._sh_nodes: list[tuple[Any, Primitives]] = []
        self._sh_eye: np.ndarray | None = None
        self._sh_pending: tuple[np.ndarray, float] | None = None
        self._sh_wake = threading.Event()
        self._closed = threading.Event()
        self._sh_thread: threading.Thread | None = None
        self._up = ""
        self._table_view()
        self.server.on_client_connect(self._watch_camera)

    def _table_view(self) -> None:
        """The robot's world frame (+z up), looking at the table in front of the robot from
        behind and above the cameras."""
        if self._up != "+z":
            self.server.scene.set_up_direction("+z")
            self._up = "+z"
        ic = self.server.initial_camera
        ic.position = (1.35, -0.75, 0.85)
        ic.look_at = (0.45, 0.0, 0.05)

    def _frame(self, view: ViewData) -> None:
        """The scene's up axis, and the initial camera on its bounds (``view.framed``) or on
        the table. Cameras of pages already open are not moved."""
        from fgs_viewer.framing import frame, robust_bounds

        if not view.framed:
            self._table_view()
            return
        parts = [p.points for p in [view.background, *view.objects.values()] if p is not None and len(p)]
        parts += [np.asarray(c.T_world_cam)[:3, 3][None] for c in view.cameras]
        pts = np.concatenate(parts) if parts else np.zeros((1, 3))
        lo, hi = robust_bounds(pts)
        ic = self.server.initial_camera
        cam = frame(lo, hi, view.up, fov=float(ic.fov))
        if self._up != view.up:
            self.server.scene.set_up_direction(view.up)
            self._up = view.up
        ic.up = cam["up"]
        ic.near, ic.far = cam["near"], cam["far"]
        ic.position, ic.look_at = cam["position"], cam["look_at"]

    # ------------------------------------------------------------------ SH colour
    def _watch_camera(self, client: Any) -> None:
        client.camera.on_update(lambda cam: self._camera_moved(np.asarray(cam.position, float)))

    def _camera_moved(self, eye: np.ndarray) -> None:
        if not self._sh_nodes or not np.all(np.isfinite(eye)):
            return
        self._sh_pending = (eye, time.monotonic())
        if self._sh_thread is None:
            self._sh_thread = threading.Thread(target=self._sh_loop, name="fgs-viewer-sh", daemon=True)
            self._sh_thread.start()
        self._sh_wake.set()

    def _sh_loop(self) -> None:
        """Recolour the SH Gaussians for the camera once it has rested 0.15 s and moved by more
        than 1 % of its distance to what it looks at."""
        while not self._closed.is_set():
            if not self._sh_wake.wait(0.5):
                continue
            while self._sh_pending is not None and time.monotonic() - self._sh_pending[1] < 0.15 and not self._closed.is_set():
                time.sleep(0.05)
            self._sh_wake.clear()
            if self._sh_pending is None:
                continue
            eye = self._sh_pending[0]
            self.recolor(eye)

    def recolor(self, eye: np.ndarray, force: bool = False) -> bool:
        """Draw the SH Gaussians in their colour seen from ``eye`` (world); False when the
        colours drawn are those of a camera within 1 % of the scene's distance of ``eye``."""
        with self._lock:
            if not self._sh_nodes:
                return False
            eye = np.asarray(eye, float)
            look = np.asarray(self.server.initial_camera.look_at, float)
            last = self._sh_eye
            if not force and last is not None and np.linalg.norm(eye - last) < 0.01 * max(np.linalg.norm(eye - look), 1e-6):
                return False
            for handle, prim in self._sh_nodes:
                colors = prim.view_colors(eye)
                if hasattr(handle, "rgbs"):
                    handle.rgbs = colors.astype(np.float32)
                else:
                    handle.colors = (colors * 255).astype(np.uint8)
            self._sh_eye = eye
            return True

    @property
    def url(self) -> str:
        host = "127.0.0.1" if self.host in ("0.0.0.0", "") else self.host
        return f"http://{host}:{self.port}"

    # ------------------------------------------------------------------ drawing
    def _add_prims(self, name: str, p: Primitives, colors: np.ndarray | None = None, visible: bool = True) -> Any:
        """Gaussians or points; with SH coefficients (and no ``colors`` given) in the colour seen
        from the initial camera, recoloured as cameras move (``recolor``)."""
        scn = self.server.scene
        sh = colors is None and p.sh is not None
        if sh:
            eye = self._sh_eye if self._sh_eye is not None else np.asarray(self.server.initial_camera.position, float)
            col = p.view_colors(eye)
        else:
            col = p.colors if colors is None else np.broadcast_to(colors, p.points.shape)
        if p.covariances is not None and p.opacities is not None:
            node = scn.add_gaussian_splats(name, centers=p.points.astype(np.float32), covariances=p.covariances.astype(np.float32),
                                           rgbs=np.asarray(col, np.float32), opacities=p.opacities.reshape(-1, 1).astype(np.float32),
                                           visible=visible)
        else:
            # float32: the default float16 moves points of a scene a few metres from the origin by millimetres
            node = scn.add_point_cloud(name, points=p.points.astype(np.float32), colors=(np.asarray(col) * 255).astype(np.uint8),
                                       point_size=self.point_size, point_shape="circle", precision="float32", visible=visible)
        if sh:
            self._sh_nodes.append((node, p))
        return node

    def _clear(self) -> None:
        arm = [self._arm] if self._arm is not None else []
        self._arm = None
        self._remove(self._nodes + self._gui + self._choice_buttons + arm)
        self._nodes, self._gui, self._choice_buttons, self._cand_nodes = [], [], [], {}
        self._candidates_shown, self._refresh_candidates = True, None
        self._sh_nodes = []

    def show(self, view: ViewData) -> None:
        """Replace what the viewer shows by ``view``."""
        with self._lock:
            self._clear()
            self._view = view
            self._frame(view)
            scn, gui = self.server.scene, self.server.gui
            if view.background is not None and len(view.background):
                self._nodes.append(self._add_prims("/scene/background", view.background))
            obj_nodes = {}
            for oid, prim in view.objects.items():
                if len(prim):
                    obj_nodes[oid] = self._add_prims(f"/scene/objects/{oid}", prim)
                    self._nodes.append(obj_nodes[oid])
            ranked = view.ranked()
            moved = view.objects.get(view.moved) if view.moved else None
            # a plan of several goals: the candidates are one step's, from where the steps before it left the object
            before = view.poses_after(view.candidate_step).get(view.moved, np.eye(4)) if view.steps else np.eye(4)
            if moved is not None and len(moved):
                for c in ranked:
                    node = self._add_prims(f"/candidates/c{c['index']:03d}", moved.moved(c["T"] @ before), colors=_CANDIDATE_RGB, visible=False)
                    self._cand_nodes[c["index"]] = node
                    self._nodes.append(node)
                if not view.steps and view.selected is not None and 0 <= view.selected < len(view.candidates):  # (the step slider shows a plan's)
                    c = next(c for c in view.candidates if c["index"] == view.selected)
                    self._nodes.append(self._add_prims("/selected/object", moved.moved(c["T"])))
            for name, T in (("grasp", view.grasp_pose), ("place", view.place_pose)):
                if T is not None:
                    self._nodes.append(scn.add_frame(f"/{name}", axes_length=0.06, axes_radius=0.003, wxyz=_wxyz(T), position=np.asarray(T)[:3, 3]))
            for cam in view.cameras:
                self._nodes.append(self._add_camera(cam))
            arm = None
            if view.arm_path is not None and len(view.arm_path) > 1:
                tcp = view.arm_path[:, -1]
                seg = np.stack([tcp[:-1], tcp[1:]], axis=1)
                self._nodes.append(scn.add_line_segments("/motion/tcp_path", seg, colors=(255, 140, 0), thickness=0.004))
                arm = self._arm_node(view.arm_path[0])
            # -- panel
            if view.kind not in ("run", "live"):
                name = _kind_name(view.kind)
                head = f"**{name[0].upper() + name[1:]}:** `{os.path.basename(view.source) or view.source}`"
                lines = [head] + ([f"**Instruction:** {view.instruction}"] if view.instruction else []) + list(view.notes)
                if view.up != "+z":
                    lines.append(f"up axis {view.up}")
                self._gui.append(gui.add_markdown("\n\n".join(lines)))
                return
            spec = view.task_spec or {}
            lines = [f"**Instruction:** {view.instruction or '(none)'}"]
            if spec:
                rel = ", ".join(f"{r['kind']}({r['subject']}, {r.get('reference')})" for r in spec.get("relations", []))
                lines.append(f"**Task:** move `{spec.get('object')}`; {rel}")
            n_feas = sum(1 for c in view.candidates if c["feasible"])
            lines.append(f"**{len(view.candidates)} candidates**, {n_feas} feasible")
            sel = "none yet" if view.selected is None else f"candidate {view.selected}" + (f" (by {view.selector})" if view.selector else "")
            lines.append(f"**Selected:** {sel}")
            if view.plan_status:
                lines.append(f"**Plan:** {view.plan_status}")
            self._gui.append(gui.add_markdown("\n\n".join(lines)))
            if ranked:
                detail = gui.add_markdown("")
                slider = gui.add_slider("candidate rank", min=1, max=max(len(ranked), 2), step=1, initial_value=1, disabled=len(ranked) < 2)
                show_all = gui.add_checkbox("show all candidates", initial_value=False)
                self._gui += [slider, show_all, detail]

                def refresh(_=None) -> None:
                    with self._lock:
                        k = min(int(slider.value), len(ranked)) - 1
                        cur = ranked[k]["index"]
                        at_step = self._candidates_shown  # a plan's candidates show at their own step only
                        for idx, node in self._cand_nodes.items():
                            node.visible = at_step and (bool(show_all.value) or idx == cur)
                        c = ranked[k]
                        terms = "\n".join(f"- {n}: {_fmt(v)}" for n, v in sorted(c["terms"].items()))
                        detail.content = (
                            f"**Rank {c['rank'] + 1}: candidate {c['index']}**, score {_fmt(c['score'])}, "
                            f"{'feasible' if c['feasible'] else 'infeasible: ' + c['reason']}\n\n{terms}"
                        )

                slider.on_update(refresh)
                show_all.on_update(refresh)
                self._refresh_candidates = refresh
                refresh()
            if view.steps:
                self._timeline(view, obj_nodes)
            if arm is not None:
                times = view.arm_times
                t_slider = gui.add_slider("motion time (s)", min=0.0, max=float(max(times[-1], 1e-3)), step=0.02, initial_value=0.0)
                self._gui.append(t_slider)

                def move_arm(_=None) -> None:
                    k = int(np.clip(np.searchsorted(times, float(t_slider.value)), 0, len(times) - 1))
                    with self._lock:
                        self._arm_node(view.arm_path[k])

                t_slider.on_update(move_arm)

    def _timeline(self, view: ViewData, obj_nodes: Mapping[str, Any]) -> None:
        """A plan of several goals: a slider over its steps; at step k the objects stand where
        the first k steps' forecasts (and the corrections measured after them) put them."""
        gui = self.server.gui
        detail = gui.add_markdown("")
        slider = gui.add_slider("step", min=0, max=len(view.steps), step=1, initial_value=len(view.steps))
        self._gui += [slider, detail]

        def refresh(_=None) -> None:
            with self._lock:
                k = int(slider.value)
                poses = view.poses_after(k)
                for oid, node in obj_nodes.items():
                    T = poses.get(oid, np.eye(4))
                    node.wxyz, node.position = _wxyz(T), np.asarray(T)[:3, 3]
                self._candidates_shown = k == view.candidate_step + 1
            if self._refresh_candidates is not None:
                self._refresh_candidates()
            with self._lock:
                if k == 0:
                    detail.content = f"**As observed**, before the {len(view.steps)} steps"
                else:
                    st = view.steps[k - 1]
                    goal = "a buffer spot" if st["goal"] is None else f"goal {st['goal'] + 1}"
                    why = f": {st['why']}" if st["why"] else ""
                    detail.content = f"**Step {k} of {len(view.steps)}:** `{st['object']}` to {goal}{why}; plan {st['plan'] or 'none'}"

        slider.on_update(refresh)
        refresh()

    def _add_camera(self, cam) -> Any:
        """A frustum at the camera's pose (OpenCV frame, as viser's), its image on it."""
        image = None
        if cam.rgb is not None:
            k = max(1, int(np.ceil(cam.width / 320)))  # a thumbnail is enough on a frustum
            image = np.ascontiguousarray(cam.rgb[::k, ::k])
        fov = 2.0 * float(np.arctan2(cam.height / 2.0, float(cam.K[1, 1])))
        T = np.asarray(cam.T_world_cam)
        return self.server.scene.add_camera_frustum(f"/cameras/{cam.name}", fov=fov, aspect=cam.width / cam.height, scale=0.06,
                                                    thickness=0.002, image=image, wxyz=_wxyz(T), position=T[:3, 3])

    def _arm_node(self, frames: np.ndarray) -> Any:
        seg = np.stack([frames[:-1], frames[1:]], axis=1)
        self._arm = self.server.scene.add_line_segments("/motion/arm", seg, colors=(90, 90, 90), thickness=0.012)
        return self._arm

    # ------------------------------------------------------------------ choosing
    def ask(self, offered: Sequence[int], timeout_s: float = 0.0, on_choice: Callable[[int], None] | None = None) -> int | None:
        """Offer candidates ``offered`` (indices, best first) as *Choose* buttons and wait
        for a click; the chosen index, or None after ``timeout_s`` seconds (0: no limit)."""
        view = self._view
        if view is None:
            raise ViewerError("nothing shown yet: call show() before ask()")
        by_index = {c["index"]: c for c in view.candidates}
        with self._lock:
            self._chosen.clear()
            self._choice = None
            gui = self.server.gui
            folder = gui.add_folder("Choose a forecast")
            self._choice_buttons.append(folder)
            with folder:
                self._choice_buttons.append(gui.add_markdown(f"{len(offered)} candidates offered; pick the one to execute."))
                for idx in offered:
                    c = by_index[int(idx)]
                    b = gui.add_button(f"Choose candidate {idx} (#{c['rank'] + 1}, {_fmt(c['score'])})", hint=c["reason"] or None)

                    def clicked(_event, _idx=int(idx)) -> None:
                        self._choose(_idx)
                        if on_choice is not None:
                            on_choice(_idx)

                    b.on_click(clicked)
                    self._choice_buttons.append(b)
        deadline = None if not timeout_s else time.monotonic() + float(timeout_s)
        while not self._chosen.wait(0.1):
            if deadline is not None and time.monotonic() > deadline:
                break
        with self._lock:
            self._remove(self._choice_buttons)
            self._choice_buttons = []
        return self._choice

    @staticmethod
    def _remove(handles: list) -> None:
        """Remove GUI/scene handles, children before their folder."""
        import warnings

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            for h in reversed(handles):
                try:
                    h.remove()
                except Exception:
                    pass

    def _choose(self, idx: int) -> None:
        with self._lock:
            if self._chosen.is_set():
                return
            self._choice = idx
            view = self._view
            if view is not None:
                view.selected, view.selector = idx, "human"
            self._chosen.set()

    def client_count(self) -> int:
        return len(self.server.get_clients())

    def close(self) -> None:
        self._closed.set()
        self.server.stop()


def summary(view: ViewData) -> str:
    """What ``fgs view --once`` prints: the path, its kind, then the view's notes."""
    lines = [f"{view.source}: {_kind_name(view.kind)}" + (f"; instruction {view.instruction!r}" if view.instruction else "")
             + (f"; up axis {view.up}" if view.up != "+z" else "")]
    return "\n".join(lines + [f"  {n}" for n in view.notes])


def serve_path(path: str, host: str = ViewerAddress.host, port: int = ViewerAddress.port, block: bool = True, out=None,
               up: str | None = None) -> ForecastViewer | None:
    """``fgs view PATH``: load what ``path`` is (``fgs_viewer.data.from_path``; ``up``: the
    scene's up axis), print its summary, and unless ``block`` is False serve it until Ctrl-C."""
    import sys

    out = out or sys.stdout
    view = from_path(path, up=up)
    text = summary(view)
    if not block:
        print(text, file=out)
        return None
    viewer = ForecastViewer(host=host, port=port)
    viewer.show(view)
    print(f"{text}\nviewer at {viewer.url} (Ctrl-C to stop)", file=out, flush=True)
    try:
        while True:
            time.sleep(1.0)
    except KeyboardInterrupt:
        pass
    finally:
        viewer.close()
    return viewer


def rerun_command(run_dir: str, names_path: str) -> str:
    """The ``fgs run`` command line that repeats the run of ``run_dir`` (its Hydra overrides)
    with the names of ``names_path`` applied, into a new directory beside it."""
    import shlex

    overrides: list[str] = []
    path = os.path.join(run_dir, ".hydra", "overrides.yaml")
    if os.path.isfile(path):
        from omegaconf import OmegaConf

        try:
            overrides = [str(o) for o in OmegaConf.load(path)]
        except Exception:
            overrides = []
    keep = [o for o in overrides if not o.split("=", 1)[0].lstrip("+~").startswith(("detection.names", "hydra."))]
    target = os.path.abspath(run_dir).rstrip(os.sep) + "-named"
    args = ["fgs", "run", *keep, f"detection.names={os.path.abspath(names_path)}", f"hydra.run.dir={target}"]
    return " ".join(shlex.quote(a) for a in args)


def _observed(run_dir: str) -> tuple[np.ndarray, np.ndarray] | None:
    """The points and colours (in [0,1]) of the run's ``observed.ply`` (written after the
    detection stage), or None without one."""
    path = os.path.join(run_dir, "observed.ply")
    if not os.path.isfile(path):
        return None
    from fgs_core.geometry.ply import read_vertices

    v = read_vertices(path).properties
    P = np.column_stack([v["x"], v["y"], v["z"]]).astype(float)
    C = np.column_stack([v["red"], v["green"], v["blue"]]).astype(float) / 255.0
    return P, C


def _carve_points(points: np.ndarray, limit: int = 3000) -> tuple[np.ndarray, float]:
    """At most ``limit`` of an added instance's points for the names file, and the radius the
    rerun carves the views with around them: 1.5 times their median spacing, 4 mm to 2 cm."""
    from scipy.spatial import cKDTree

    P = np.asarray(points, float).reshape(-1, 3)
    if len(P) > limit:
        P = P[np.random.default_rng(0).choice(len(P), limit, replace=False)]
    if len(P) < 2:
        return P, 0.008
    d = cKDTree(P).query(P, k=2)[0][:, 1]
    return P, float(np.clip(1.5 * np.median(d), 0.004, 0.02))


def session_entries(session: Any, todo: Sequence[dict], detected: Sequence[str] | None = None) -> tuple[list, list, list]:
    """The names file's ``names``, ``added`` and ``merged`` entries of a naming session
    (``fgs_viewer.naming._Session``) over the run's objects ``todo`` (episode.json's, in the
    session's order): see ``fgs_core.app.names_file``. ``detected``: the labels the detection
    stage gave (None: every object came from it); an object of the scene with another label
    (a cluster the representation kept that no detection saw) has no instance for a name to
    go to on the rerun, so once named, split, or merged it is written as an added one, cut
    out of the views by its points."""
    from fgs_core.app.names_file import AddedEntry, MergedEntry, NameEntry

    detected_set = None if detected is None else set(detected)

    def carve(k: int):
        if session.carve[k] is not None:
            return session.carve[k]
        if k < len(todo) and detected_set is not None and str(todo[k].get("label", todo[k]["id"])) not in detected_set:
            used = session.names[k] or session.gone[k] or session.touched[k] or session.parts[k]
            return session.points[k] if used else None
        return None

    names, added, merged = [], [], []
    carves = [carve(k) for k in range(len(session.ids))]
    for k, pts in enumerate(carves):
        if pts is not None:
            name = session.names[k] if not session.gone[k] and not session.parts[k] else None
            pts, radius = _carve_points(pts)
            added.append(AddedEntry(session.ids[k], name, pts, radius, session.source[k]))
    for k in session.live():
        if session.parts[k]:
            merged.append(MergedEntry(tuple(i for i, _ in session.parts[k]), tuple(c for _, c in session.parts[k]), session.names[k]))
        elif carves[k] is None and session.names[k]:
            o = todo[k]
            c = o.get("centroid") if not session.touched[k] and o.get("centroid") is not None else session.points[k].mean(axis=0)
            names.append(NameEntry(session.ids[k], session.names[k], tuple(float(v) for v in c)))
    return names, added, merged


def name_run_dir(run_dir: str, host: str = ViewerAddress.host, port: int = ViewerAddress.port, timeout_s: float = 0.0, all_objects: bool = False,
                 out=None, labeller: Any = None) -> str | None:
    """``fgs view RUN_DIR --name``: a person names the run's unnamed objects (``object_<k>``;
    every object with ``all_objects``) in the browser, and may add the objects the detector
    missed (from ``observed.ply``'s points that no object holds), split one or merge two
    (``fgs_viewer.naming``); all of it goes to ``RUN_DIR/names.json`` (``fgs_core.app.names_file``)
    and the command that reruns with it is printed. Returns the file's path, or None when
    nothing was named or changed (no file is written then)."""
    import sys

    from fgs_core.app.names_file import write_names
    from fgs_core.types import UNNAMED_PREFIX, ObjectInstance
    from fgs_viewer.naming import ViewerLabeller, dimmed

    out = out or sys.stdout
    view = from_run_dir(run_dir)
    with open(os.path.join(run_dir, "episode.json")) as fh:
        ep = json.load(fh)
    scene = ep.get("scene") or {}
    objects = [o for o in scene.get("objects") or [] if o.get("id") in view.objects]
    todo = [o for o in objects if all_objects or str(o.get("label", o["id"])).startswith(UNNAMED_PREFIX)]
    observed = _observed(run_dir)
    if not todo and observed is None:
        from fgs_core.safe_text import printable  # ids come from the run directory's episode.json

        print(f"{run_dir}: every object already has a name ({printable(', '.join(str(o['id']) for o in objects)) or 'none'}); "
              "pass --all to rename them", file=out)
        return None
    instances = [ObjectInstance(k, (), view.objects[o["id"]].points, view.objects[o["id"]].colors) for k, o in enumerate(todo)]
    background = view.background
    rest = [view.objects[o["id"]] for o in objects if o not in todo]
    if observed is not None:
        # free points: those no object of the scene holds (its points within 6 mm); the page draws them itself
        from scipy.spatial import cKDTree

        held = [view.objects[o["id"]].points for o in objects]
        P, C = observed
        free = np.ones(len(P), bool)
        if held and len(np.concatenate(held)):
            free = ~np.isfinite(cKDTree(np.concatenate(held)).query(P, distance_upper_bound=0.006)[0])
        selectable = (P[free], C[free])
        pts, cols = [p.points for p in rest], [p.colors for p in rest]
    else:
        selectable = (background.points, background.colors) if background is not None else None
        pts = [p.points for p in ([background] if background is not None else []) + rest]
        cols = [p.colors for p in ([background] if background is not None else []) + rest]
    bg = dimmed(np.concatenate(pts), np.concatenate(cols)) if pts else None
    vocabulary = list((ep.get("detection") or {}).get("vocabulary") or [])
    lab = labeller or ViewerLabeller(host=host, port=port, timeout_s=timeout_s)
    what = f"{len(todo)} objects to name" if todo else "every object has a name (pass --all to rename them); add the ones missed"
    print(f"{run_dir}: {what}; instruction {view.instruction!r}", file=out, flush=True)
    lab.name(instances, vocabulary, ids=[o["id"] for o in todo], background=bg, editable=True, selectable=selectable,
             table_height=float(scene.get("table_height") or 0.0))
    record = ep.get("detection") or {}
    detected = sorted({lab for f in record.get("frames") or [] for lab in f.get("labels") or []}) if record.get("detector") else None
    names, added, merged = session_entries(lab.last_session, todo, detected)
    announce = getattr(lab, "announce", None) or (lambda *a, **k: None)
    if not (names or added or merged):
        print("nothing was named or changed; no names file written", file=out)
        announce("**Nothing was named or changed**; no names file was written. Run `fgs view RUN_DIR --name` again to name "
                 "the objects.", "Nothing saved")
        _let_the_page_read(lab)
        return None
    path = write_names(os.path.join(run_dir, "names.json"), names, source=os.path.abspath(run_dir), added=added, merged=merged)
    listing = [f"{e.id} = {e.name}" for e in names]
    listing += [f"{a.id} ({'split off ' + a.source if a.source else 'added'}, {len(a.points)} points)" + (f" = {a.name}" if a.name else "")
                for a in added]
    listing += [f"{' + '.join(m.ids)} merged" + (f" = {m.name}" if m.name else "") for m in merged]
    from fgs_core.safe_text import printable

    command = rerun_command(run_dir, path)
    print(f"wrote {path}: {printable(', '.join(listing))}\nrerun with these names:\n  {command}", file=out, flush=True)
    announce(f"**Saved** `{path}`:\n\n" + "\n".join(f"- {x}" for x in listing)
             + f"\n\n**Rerun with these names** (also printed in the terminal):\n\n```\n{_broken(command)}\n```\n\n"
             "This page is done; the viewer has stopped.", "Names saved")
    _let_the_page_read(lab)
    return path


def _broken(command: str) -> str:
    """A shell command with one argument per line (``\\`` continued), to fit a narrow panel."""
    import shlex

    args = shlex.split(command)
    head = " ".join(shlex.quote(a) for a in args[:2])
    return " \\\n  ".join([head] + [shlex.quote(a) for a in args[2:]])


def _let_the_page_read(labeller: Any, seconds: float = 1.0) -> None:
    """Give the open pages a moment to receive the last message before the viewer stops."""
    if getattr(labeller, "viewer", None) is not None and labeller.viewer.client_count():
        time.sleep(seconds)
