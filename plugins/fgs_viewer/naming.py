"""``labeller=human_viewer``: a person names the instances a class-agnostic detector found
(``detector=geometric``), in the browser viewer.

The page shows every instance's points in its own colour (or its true colours, with *true
colours*), labelled ``object_<k>`` (k: its position in the list, the name the detector gives it
when nothing names it), with the rest of the observation in grey behind them. The panel's
*Name the objects* folder holds:

* the *object* dropdown: the instance being named (also chosen by clicking near its points in
  the 3D view); its points are drawn larger and its label marked with an arrow;
* one button per vocabulary word (the instruction's nouns first, as the pipeline orders them):
  names the current instance with it and moves on to the next one not yet decided;
* the *other name* text box with *Use this name*: any other name (cleaned by ``clean_name``);
* *Skip (leave unnamed)* and *Done naming*: the latter returns; instances not named stay unnamed.

``label`` returns ``{name: 1.0}`` per named instance and ``{}`` for the others, in order. With
``timeout_s`` > 0 it returns what was named when the time is up. The viewer is the process's
live one (``fgs_viewer.select.live_viewer``), so a later ``selector=human_viewer`` on the
same host and port shows its forecast on the same page.
"""

from __future__ import annotations

import re
import sys
import threading
import time
from typing import Any, Sequence

import numpy as np

from fgs_core.config import component_options
from fgs_core.interfaces import ConfigError
from fgs_core.types import UNNAMED_PREFIX, ObjectInstance, Observation

from fgs_viewer.config import ViewerLabellerConfig

__all__ = ["ViewerLabeller", "clean_name", "clean_vocabulary", "dimmed", "pick_instance"]

# distinct colours (tab10 without grey), cycled
_PALETTE = np.array([
    (31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189),
    (140, 86, 75), (227, 119, 194), (188, 189, 34), (23, 190, 207),
], dtype=np.uint8)
_UNNAMED_RE = re.compile(rf"^{re.escape(UNNAMED_PREFIX)}\d+$")
_MAX_SCENE_POINTS = 60_000
_MAX_INSTANCE_POINTS = 20_000


def clean_name(text: Any) -> str:
    """A name as a label: stripped, lower-case, inner white space collapsed to one space.
    ``ValueError`` for an empty name and for one of the unnamed form ``object_<k>``."""
    name = " ".join(str(text if text is not None else "").split()).lower()
    if not name:
        raise ValueError("a name cannot be empty")
    if _UNNAMED_RE.match(name):
        raise ValueError(f"{name!r} is how unnamed objects are called; give it a real name or skip it")
    return name


def clean_vocabulary(vocabulary: Sequence[str], limit: int | None = None) -> list[str]:
    """The vocabulary's words cleaned, without duplicates and unusable ones, in order (the
    first ``limit`` of them when given)."""
    out: list[str] = []
    for w in vocabulary:
        try:
            name = clean_name(w)
        except ValueError:
            continue
        if name not in out:
            out.append(name)
    return out if limit is None else out[: max(0, int(limit))]


def pick_instance(instances: Sequence[ObjectInstance], origin: Sequence[float], direction: Sequence[float],
                  max_distance: float = 0.02) -> int | None:
    """The index of the instance a click ray hits: the one owning the point nearest the camera
    among those within ``max_distance`` metres of the ray (in front of its origin); None if
    no point is that close."""
    o = np.asarray(origin, float)
    d = np.asarray(direction, float)
    n = float(np.linalg.norm(d))
    if n == 0 or not np.all(np.isfinite(d)) or not np.all(np.isfinite(o)):
        return None
    d = d / n
    best, best_t = None, np.inf
    for k, inst in enumerate(instances):
        p = np.asarray(inst.points, float).reshape(-1, 3)
        if not len(p):
            continue
        v = p - o
        t = v @ d
        perp = np.linalg.norm(v - t[:, None] * d, axis=1)
        ok = (t > 0) & (perp <= max_distance)
        if ok.any():
            tk = float(t[ok].min())
            if tk < best_t:
                best, best_t = k, tk
    return best


def _subsample(points: np.ndarray, colors: np.ndarray, limit: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    if len(points) <= limit:
        return points, colors
    idx = np.random.default_rng(seed).choice(len(points), size=limit, replace=False)
    return points[idx], colors[idx]


def _scene_points(obs: Observation, instances: Sequence[ObjectInstance]) -> tuple[np.ndarray, np.ndarray]:
    """The observation's points outside every instance's masks (the table, the rest), in their
    own colours dimmed towards grey."""
    from fgs_core.geometry import backproject

    P, C = [], []
    for fi, frame in enumerate(obs.frames):
        keep = np.ones(np.asarray(frame.depth).shape, bool)
        for inst in instances:
            m = inst.masks[fi] if fi < len(inst.masks) else None
            if m is not None:
                keep &= ~np.asarray(m, bool)
        pts, pix = backproject(frame.depth, frame.camera, keep)
        P.append(pts)
        C.append(np.asarray(frame.rgb).reshape(-1, 3)[pix] / 255.0)
    if not P:
        return np.zeros((0, 3)), np.zeros((0, 3))
    P, C = np.concatenate(P), np.concatenate(C)
    try:
        lo, hi = np.asarray(obs.workspace.lower, float), np.asarray(obs.workspace.upper, float)
        inside = np.all((P >= lo) & (P <= hi), axis=1)
        P, C = P[inside], C[inside]
    except Exception:
        pass
    return dimmed(P, C)


def dimmed(points: np.ndarray, colors: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Background points for the naming page: at most a fixed number of them, their colours
    (in [0,1]) dimmed towards grey."""
    P, C = _subsample(np.asarray(points, float).reshape(-1, 3), np.asarray(colors, float).reshape(-1, 3), _MAX_SCENE_POINTS)
    return P, 0.35 * C + 0.65 * 0.6


class _Session:
    """The naming state of one ``label`` call; GUI callbacks run in viser's threads."""

    def __init__(self, n: int) -> None:
        self.names: list[str | None] = [None] * n
        self.decided = [False] * n
        self.current = 0
        self.done = threading.Event()

    def next_open(self) -> int:
        n = len(self.names)
        for step in range(1, n + 1):
            k = (self.current + step) % n
            if not self.decided[k]:
                return k
        return self.current

    def result(self) -> list[dict[str, float]]:
        return [{name: 1.0} if name else {} for name in self.names]


class ViewerLabeller:
    """Implements ``fgs_core.interfaces.Labeller`` with a person at the browser viewer; see the
    module doc and ``fgs_viewer.config.ViewerLabellerConfig`` for the options."""

    name = "human_viewer"

    def __init__(self, **options: Any) -> None:
        """``options``: the fields of ``fgs_viewer.config.ViewerLabellerConfig``, declared there once."""
        opt = self.options = component_options(ViewerLabellerConfig, options, "labeller=human_viewer")
        if opt.timeout_s < 0:
            raise ConfigError(f"labeller.timeout_s must be >= 0 (0 waits forever), got {opt.timeout_s}")
        if opt.max_words < 0:
            raise ConfigError(f"labeller.max_words must be >= 0, got {opt.max_words}")
        if not opt.point_size > 0 or not opt.pick_distance > 0:
            raise ConfigError(f"labeller.point_size and labeller.pick_distance must be > 0, got {opt.point_size}, {opt.pick_distance}")
        self.host, self.port = str(opt.host), opt.port
        self.timeout_s, self.max_words = opt.timeout_s, opt.max_words
        self.point_size, self.show_scene, self.pick_distance = opt.point_size, opt.show_scene, opt.pick_distance
        self.timed_out = False
        self.viewer: Any = None
        self._session: _Session | None = None

    # ------------------------------------------------------------------ labeller contract
    def label(self, obs: Observation, instances: Sequence[ObjectInstance], vocabulary: Sequence[str]) -> list[dict[str, float]]:
        """One ``{name: 1.0}`` per instance the person named, ``{}`` for the others, in order."""
        instances = list(instances)
        if not instances:
            return []
        background = _scene_points(obs, instances) if self.show_scene else None
        return self.name(instances, vocabulary, background=background)

    def name(self, instances: Sequence[ObjectInstance], vocabulary: Sequence[str], ids: Sequence[str] | None = None,
             background: tuple[np.ndarray, np.ndarray] | None = None) -> list[dict[str, float]]:
        """``label`` without an observation: name ``instances`` (only their points and colours
        are used), shown as ``ids`` (default ``object_<k>``), with ``background`` (points,
        colours in [0,1]) drawn grey behind them. What ``fgs view RUN_DIR --name`` runs."""
        instances = list(instances)
        self.timed_out = False
        if not instances:
            return []
        ids = [f"{UNNAMED_PREFIX}{k}" for k in range(len(instances))] if ids is None else [str(i) for i in ids]
        if len(ids) != len(instances) or len(set(ids)) != len(ids):
            raise ValueError(f"need one distinct id per instance, got {ids} for {len(instances)} instances")
        from fgs_viewer.select import live_viewer

        viewer = live_viewer(self.host, self.port)
        self.viewer = viewer
        session = _Session(len(instances))
        self._session = session
        handles: list[Any] = []
        click_cb = None
        try:
            with viewer._lock:
                click_cb = self._build(viewer, instances, ids, clean_vocabulary(vocabulary, self.max_words), background, session, handles)
            print(f"[viewer] name {len(instances)} objects at {viewer.url}; click Done naming when finished",
                  file=sys.stderr, flush=True)
            deadline = None if not self.timeout_s else time.monotonic() + self.timeout_s
            while not session.done.wait(0.1):
                if deadline is not None and time.monotonic() > deadline:
                    self.timed_out = True
                    print(f"[viewer] naming timed out after {self.timeout_s:g} s; the rest stay unnamed", file=sys.stderr, flush=True)
                    break
        finally:
            with viewer._lock:
                session.done.set()
                if click_cb is not None:
                    try:
                        viewer.server.scene.remove_click_callback(click_cb)
                    except Exception:
                        pass
                viewer._remove(handles)
        return session.result()

    # ------------------------------------------------------------------ the page
    def _build(self, viewer: Any, instances: list[ObjectInstance], ids: list[str], words: list[str],
               background: tuple[np.ndarray, np.ndarray] | None, session: _Session, handles: list[Any]) -> Any:
        scn, gui = viewer.server.scene, viewer.server.gui
        if background is not None:
            P, C = background
            if len(P):
                handles.append(scn.add_point_cloud("/naming/scene", points=P.astype(np.float32), colors=(C * 255).astype(np.uint8),
                                                   point_size=self.point_size, point_shape="circle"))
        flat, true, labels = [], [], []
        for k, inst in enumerate(instances):
            p, c = _subsample(np.asarray(inst.points, float).reshape(-1, 3), np.asarray(inst.colors, float).reshape(-1, 3), _MAX_INSTANCE_POINTS, k)
            if not len(p):
                flat.append(None)
                true.append(None)
                labels.append(None)
                continue
            pal = np.broadcast_to(_PALETTE[k % len(_PALETTE)], p.shape)
            flat.append(scn.add_point_cloud(f"/naming/objects/{ids[k]}/flat", points=p.astype(np.float32), colors=np.ascontiguousarray(pal),
                                            point_size=self.point_size, point_shape="circle"))
            true.append(scn.add_point_cloud(f"/naming/objects/{ids[k]}/true", points=p.astype(np.float32),
                                            colors=(np.clip(c, 0, 1) * 255).astype(np.uint8), point_size=self.point_size,
                                            point_shape="circle", visible=False))
            top = np.array([p[:, 0].mean(), p[:, 1].mean(), p[:, 2].max() + 0.02])
            labels.append(scn.add_label(f"/naming/labels/{ids[k]}", ids[k], position=top, anchor="bottom-center"))
            handles += [flat[-1], true[-1], labels[-1]]

        folder = gui.add_folder("Name the objects")
        handles.append(folder)
        with folder:
            intro = gui.add_markdown(
                f"**{len(instances)} objects found.** Choose one (the dropdown, or click its points), then click its name, "
                "type another, or skip it. Click *Done naming* when finished; objects not named stay unnamed."
            )
            choose = gui.add_dropdown("object", ids, initial_value=ids[0])
            table = gui.add_markdown("")
            handles += [intro, choose, table]
            word_buttons = []
            if words:
                handles.append(gui.add_markdown("**Names** (the instruction's first):"))
                for w in words:
                    word_buttons.append((w, gui.add_button(w)))
                handles += [b for _, b in word_buttons]
            text = gui.add_text("other name", "")
            use = gui.add_button("Use this name")
            skip = gui.add_button("Skip (leave unnamed)")
            done = gui.add_button("Done naming", color="green")
            message = gui.add_markdown("")
            true_colours = gui.add_checkbox("true colours", initial_value=False)
            handles += [text, use, skip, done, message, true_colours]
        self._text, self._choose, self._table, self._message = text, choose, table, message

        def refresh() -> None:
            rows = []
            for k, i in enumerate(ids):
                name = session.names[k]
                state = f"**{name}**" if name else ("skipped" if session.decided[k] else "not named yet")
                mark = "▶ " if k == session.current else ""
                rows.append(f"- {mark}`{i}`: {state}")
                lab = labels[k]
                if lab is not None:
                    lab.text = f"{'▶ ' if k == session.current else ''}{i}" + (f": {name}" if name else "")
                for cloud in (flat[k], true[k]):
                    if cloud is not None:
                        cloud.point_size = self.point_size * (2.0 if k == session.current else 1.0)
            table.content = "\n".join(rows)

        def select(k: int) -> None:
            with viewer._lock:
                if session.done.is_set() or not 0 <= k < len(ids):
                    return
                session.current = k
                if choose.value != ids[k]:
                    choose.value = ids[k]  # calls on_update synchronously; it lands here again, harmlessly
                refresh()

        def decide(name: str | None) -> None:
            with viewer._lock:
                if session.done.is_set():
                    return
                k = session.current
                session.names[k], session.decided[k] = name, True
                message.content = f"`{ids[k]}` is now **{name}**." if name else f"`{ids[k]}` stays unnamed."
                select(session.next_open())
                refresh()

        def on_choose(_event) -> None:
            v = choose.value
            if v in ids:
                select(ids.index(v))

        def on_word(_event, word: str) -> None:
            decide(word)

        def on_use(_event) -> None:
            try:
                name = clean_name(text.value)
            except ValueError as exc:
                with viewer._lock:
                    message.content = f"Not used: {exc}."
                return
            with viewer._lock:
                text.value = ""
            decide(name)

        def on_done(_event) -> None:
            with viewer._lock:
                session.done.set()

        def on_true(_event) -> None:
            with viewer._lock:
                for f, t in zip(flat, true):
                    if f is not None:
                        f.visible = not true_colours.value
                        t.visible = bool(true_colours.value)

        choose.on_update(on_choose)
        for w, b in word_buttons:
            b.on_click(lambda e, _w=w: on_word(e, _w))
        use.on_click(on_use)
        skip.on_click(lambda e: decide(None))
        done.on_click(on_done)
        true_colours.on_update(on_true)

        def on_scene_click(event) -> None:
            k = pick_instance(instances, event.ray_origin, event.ray_direction, self.pick_distance)
            if k is not None:
                select(k)

        click_cb = None
        try:
            click_cb = scn.on_click()(on_scene_click)
        except Exception:  # an older viser without scene-level clicks: the dropdown still works
            click_cb = None
        self._select, self._decide, self._labels = select, decide, labels  # for tests
        refresh()
        return click_cb
