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

With ``editable`` (``fgs view RUN_DIR --name``) a *Fix the objects* folder lets the person fix
what the detector got wrong. Shift-drag a box in the 3D view, then

* *Add as a new object*: the free points (``selectable``: what no instance holds) in the box
  and above the table, grown to the connected surface they belong to (``grow_selection``),
  become a new instance ``added_<j>``, chosen next so it can be named;
* *Split off the chosen object*: the chosen instance's points in the box become ``split_<j>``;
* *merge with* and *Merge into the chosen object*: another instance joins the chosen one.

What was done is in ``last_session`` (``_Session``: per instance its points, ``carve`` points for
an added or split one, the parts of a merged one), which ``fgs_viewer.app.name_run_dir`` writes
into the names file (``fgs_core.app.names_file``).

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
from fgs_core.errors import ConfigError
from fgs_core.types import UNNAMED_PREFIX, ObjectInstance, Observation
from fgs_viewer.config import ViewerLabellerConfig

__all__ = ["ViewerLabeller", "clean_name", "clean_vocabulary", "dimmed", "draw_size", "grow_selection", "hit_radius", "pick_instance", "points_in_screen_box",
           "ray_counts"]

# distinct colours (tab10 without grey), cycled
_PALETTE = np.array([
    (31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189),
    (140, 86, 75), (227, 119, 194), (188, 189, 34), (23, 190, 207),
], dtype=np.uint8)
_UNNAMED_RE = re.compile(rf"^{re.escape(UNNAMED_PREFIX)}\d+$")
_MAX_SCENE_POINTS = 60_000
# viser 1.1.1's text box renders its label as <label for=ID> but gives the input another id,
# so assistive tools find no label for it (its dropdowns and numbers are fine). This snippet,
# run once by the page, names every such input by its row's label (aria-label), now and as
# the panel changes. Remove it once viser passes the id to its text inputs.
_LABEL_INPUTS = (
    '<img alt="" src="data:," style="display:none" onerror="'
    "if(!window.__fgsLabels){window.__fgsLabels=1;var f=function(){document.querySelectorAll('label[for]').forEach(function(l){"
    "if(document.getElementById(l.htmlFor))return;var r=l.closest('.mantine-Flex-root');"
    "var i=r&&r.querySelector('input:not([type=hidden]),textarea');"
    "if(i&&i.getAttribute('aria-label')!==l.textContent.trim())i.setAttribute('aria-label',l.textContent.trim());});};"
    "f();new MutationObserver(f).observe(document.body,{childList:true,subtree:true});}"
    '">'
)
_MAX_INSTANCE_POINTS = 20_000


def clean_name(text: Any) -> str:
    """A name as a label: normalised by ``fgs_core.safe_text.clean_text`` (stripped, inner white
    space collapsed to one space), lower-case. ``ValueError`` for an empty name, one holding a
    control character and one of the unnamed form ``object_<k>``."""
    from fgs_core.safe_text import clean_text

    name = clean_text(text if text is None or isinstance(text, str) else str(text), "name").lower()  # UnsafeText is a ValueError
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


def ray_counts(instances: Sequence[ObjectInstance], origin: Sequence[float], direction: Sequence[float],
               max_distance: float = 0.02, hit_radius: Sequence[float] | float | None = None) -> list[tuple[int, float, bool]]:
    """Per instance: how many of its points lie within ``max_distance`` metres of a click ray
    (in front of its origin), the distance along the ray to the nearest of them (inf when
    none), and whether the ray passes through one of its points as drawn (within its
    ``hit_radius`` metres: half its drawn point size; None: no point counts as hit). All
    (0, inf, False) for a degenerate ray."""
    o = np.asarray(origin, float)
    d = np.asarray(direction, float)
    n = float(np.linalg.norm(d))
    if n == 0 or not np.all(np.isfinite(d)) or not np.all(np.isfinite(o)):
        return [(0, np.inf, False)] * len(instances)
    d = d / n
    radii = [None] * len(instances) if hit_radius is None else np.broadcast_to(np.asarray(hit_radius, float), (len(instances),))
    out = []
    for inst, r in zip(instances, radii):
        p = np.asarray(inst.points, float).reshape(-1, 3)
        if not len(p):
            out.append((0, np.inf, False))
            continue
        v = p - o
        t = v @ d
        perp = np.linalg.norm(v - t[:, None] * d, axis=1)
        ok = (t > 0) & (perp <= max_distance)
        hit = bool(r is not None and np.any(ok & (perp <= float(r))))
        out.append((int(ok.sum()), float(t[ok].min()) if ok.any() else np.inf, hit))
    return out


def pick_instance(instances: Sequence[ObjectInstance], origin: Sequence[float], direction: Sequence[float],
                  max_distance: float = 0.02, hit_radius: Sequence[float] | float | None = None) -> int | None:
    """The index of the instance a click ray picks: the one with the most points within
    ``max_distance`` metres of the ray (in front of its origin), the nearer of equal ones;
    with ``hit_radius`` (see ``ray_counts``), among the instances the ray passes through
    first, so that a click on a sparse object is not taken by a dense one beside it whose
    edge is within ``max_distance``. None if no point is that close."""
    counts = ray_counts(instances, origin, direction, max_distance, hit_radius)
    best = max(range(len(counts)), key=lambda k: (counts[k][2], counts[k][0], -counts[k][1]), default=None)
    return None if best is None or counts[best][0] == 0 else best


def _spacing(points: np.ndarray, limit: int = 2000) -> float:
    """The median distance from a point of ``points`` to its nearest neighbour (from at most
    ``limit`` of them); inf for fewer than two."""
    from scipy.spatial import cKDTree

    P = np.asarray(points, float).reshape(-1, 3)
    if len(P) < 2:
        return float("inf")
    sample = P if len(P) <= limit else P[np.random.default_rng(0).choice(len(P), limit, replace=False)]
    return float(np.median(cKDTree(P).query(sample, k=2)[0][:, 1]))


def draw_size(points: np.ndarray, base: float) -> float:
    """The point size (metres) that draws an instance's ``points`` as a surface: 1.5 times
    their median spacing, at least ``base``, at most 5 times it, so that a sparse instance (a
    few hundred points over an object) is seen."""
    return float(np.clip(1.5 * _spacing(points), base, 5.0 * base))


def hit_radius(points: np.ndarray, base: float, max_distance: float) -> float:
    """How near a click ray must pass one of an instance's points to be on the instance as
    drawn: its drawn point size, or 2.5 times its median spacing where that is more (the ray
    then passes near several points of a surface however its points fall), at most
    ``max_distance``."""
    return float(min(max(draw_size(points, base), 2.5 * _spacing(points)), max_distance))


def points_in_screen_box(points: np.ndarray, position: Sequence[float], wxyz: Sequence[float], fov: float, aspect: float,
                         screen_min: Sequence[float], screen_max: Sequence[float]) -> np.ndarray:
    """(N,) bool: the points in front of a viewer camera (``position``, orientation ``wxyz``
    of the OpenCV camera frame in the world, vertical ``fov`` in radians, ``aspect`` width over
    height) that appear inside the screen box ``screen_min``..``screen_max`` (fractions of the
    canvas, (0, 0) its top left), as viser reports a box selection."""
    from scipy.spatial.transform import Rotation

    P = np.asarray(points, float).reshape(-1, 3)
    w, x, y, z = (float(v) for v in wxyz)
    R = Rotation.from_quat([x, y, z, w]).as_matrix()  # camera -> world
    pc = (P - np.asarray(position, float)) @ R
    front = pc[:, 2] > 1e-6
    f = 0.5 / np.tan(float(fov) / 2.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        u = 0.5 + f * pc[:, 0] / pc[:, 2] / float(aspect)
        v = 0.5 + f * pc[:, 1] / pc[:, 2]
    (u0, v0), (u1, v1) = np.minimum(screen_min, screen_max), np.maximum(screen_min, screen_max)
    return front & (u >= u0) & (u <= u1) & (v >= v0) & (v <= v1)


def grow_selection(points: np.ndarray, seeds: np.ndarray, table_height: float, min_height: float = 0.006,
                   link_m: float = 0.009) -> np.ndarray:
    """(N,) bool: the points more than ``min_height`` above ``table_height`` (world z, metres)
    that are connected (chains of neighbours within ``link_m``) to a ``seeds`` point above the
    table: a box drawn over part of a missed object grown to the object's whole surface
    standing on the table, never to the table itself."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    P = np.asarray(points, float).reshape(-1, 3)
    seeds = np.asarray(seeds, bool)
    out = np.zeros(len(P), bool)
    idx = np.flatnonzero(P[:, 2] > float(table_height) + float(min_height))
    if not len(idx) or not seeds[idx].any():
        return out
    pairs = cKDTree(P[idx]).query_pairs(float(link_m), output_type="ndarray")
    g = coo_matrix((np.ones(len(pairs), np.int8), (pairs[:, 0], pairs[:, 1])), shape=(len(idx), len(idx)))
    comp = connected_components(g, directed=False)[1]
    out[idx[np.isin(comp, np.unique(comp[seeds[idx]]))]] = True
    return out


def _subsample(points: np.ndarray, colors: np.ndarray, limit: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    if len(points) <= limit:
        return points, colors
    idx = np.random.default_rng(seed).choice(len(points), size=limit, replace=False)
    return points[idx], colors[idx]


def _scene_points(obs: Observation, instances: Sequence[ObjectInstance]) -> tuple[np.ndarray, np.ndarray]:
    """The observation's points outside every instance's masks (the table, the rest), in their
    own colours dimmed towards grey."""
    from fgs_core.geometry.points import backproject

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
    """The naming state of one ``label`` call; GUI callbacks run in viser's threads.

    One entry per instance, the given ones first: ``ids``, ``names``, ``decided``, the
    ``points`` and ``colors`` shown; ``carve`` (the points an added or split instance is cut
    out of the views by, else None), ``source`` (the id a split one came from), ``parts``
    (a merged one's constituents as (id, centroid) pairs, itself first), ``gone`` (merged into
    another) and ``touched`` (its points changed by a split or merge)."""

    def __init__(self, n: int, ids: Sequence[str] = (), points: Sequence[np.ndarray] = (), colors: Sequence[np.ndarray] = ()) -> None:
        self.given = n
        self.ids: list[str] = list(ids) or [f"{UNNAMED_PREFIX}{k}" for k in range(n)]
        self.names: list[str | None] = [None] * n
        self.decided = [False] * n
        self.points: list[np.ndarray] = [np.asarray(p, float).reshape(-1, 3) for p in points] or [np.zeros((0, 3))] * n
        self.colors: list[np.ndarray] = [np.asarray(c, float).reshape(-1, 3) for c in colors] or [np.zeros((0, 3))] * n
        self.carve: list[np.ndarray | None] = [None] * n
        self.source: list[str | None] = [None] * n
        self.parts: list[list[tuple[str, tuple[float, float, float]]]] = [[] for _ in range(n)]
        self.gone = [False] * n
        self.touched = [False] * n
        self.current = 0
        self.done = threading.Event()
        self.counter = {"added": 0, "split": 0}

    def live(self) -> list[int]:
        return [k for k in range(len(self.ids)) if not self.gone[k]]

    def add(self, kind: str, points: np.ndarray, colors: np.ndarray, source: str | None = None) -> int:
        """A new instance (``kind`` added or split) of ``points``; returns its index."""
        new_id = f"{kind}_{self.counter[kind]}"
        self.counter[kind] += 1
        self.ids.append(new_id)
        self.names.append(None)
        self.decided.append(False)
        self.points.append(np.asarray(points, float).reshape(-1, 3))
        self.colors.append(np.asarray(colors, float).reshape(-1, 3))
        self.carve.append(self.points[-1])
        self.source.append(source)
        self.parts.append([])
        self.gone.append(False)
        self.touched.append(False)
        return len(self.ids) - 1

    def constituents(self, k: int) -> list[tuple[str, tuple[float, float, float]]]:
        """What the rerun finds of instance ``k`` before merging: its parts, or itself at the
        centroid of its points."""
        if self.parts[k]:
            return list(self.parts[k])
        return [(self.ids[k], tuple(float(v) for v in self.points[k].mean(axis=0)))]

    def merge(self, k: int, other: int) -> None:
        """Instance ``other`` joins ``k``."""
        self.parts[k] = self.constituents(k) + self.constituents(other)
        self.points[k] = np.concatenate([self.points[k], self.points[other]])
        self.colors[k] = np.concatenate([self.colors[k], self.colors[other]])
        self.gone[other], self.touched[k] = True, True
        if self.names[k] is None and self.names[other]:
            self.names[k], self.decided[k] = self.names[other], True

    def next_open(self) -> int:
        n = len(self.names)
        for step in range(1, n + 1):
            k = (self.current + step) % n
            if not self.decided[k] and not self.gone[k]:
                return k
        return self.current

    def result(self) -> list[dict[str, float]]:
        """One mapping per given instance (those merged into another get none)."""
        return [{name: 1.0} if name and not self.gone[k] else {} for k, name in enumerate(self.names[: self.given])]


class ViewerLabeller:
    """Implements ``fgs_core.interfaces.Labeller`` with a person at the browser viewer; see the
    module doc and ``fgs_viewer.config.ViewerLabellerConfig`` for the options (registered as
    ``labeller=human_viewer``; ``name`` is the method that names instances without an observation)."""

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
        self.last_session: _Session | None = None
        self._note: Any = None

    # ------------------------------------------------------------------ labeller contract
    def label(self, obs: Observation, instances: Sequence[ObjectInstance], vocabulary: Sequence[str]) -> list[dict[str, float]]:
        """One ``{name: 1.0}`` per instance the person named, ``{}`` for the others, in order."""
        instances = list(instances)
        if not instances:
            return []
        background = _scene_points(obs, instances) if self.show_scene else None
        return self.name(instances, vocabulary, background=background)

    def name(self, instances: Sequence[ObjectInstance], vocabulary: Sequence[str], ids: Sequence[str] | None = None,
             background: tuple[np.ndarray, np.ndarray] | None = None, editable: bool = False,
             selectable: tuple[np.ndarray, np.ndarray] | None = None, table_height: float = 0.0) -> list[dict[str, float]]:
        """``label`` without an observation: name ``instances`` (only their points and colours
        are used), shown as ``ids`` (default ``object_<k>``), with ``background`` (points,
        colours in [0,1]) drawn grey behind them. What ``fgs view RUN_DIR --name`` runs.
        ``editable`` adds the *Fix the objects* tools (see the module doc): ``selectable``
        (points, colours) are the free points a box may add as an instance, ``table_height``
        the table's z (world, metres) they must stand above. The session stays in
        ``last_session``."""
        instances = list(instances)
        self.timed_out = False
        if not instances and not editable:
            return []
        ids = [f"{UNNAMED_PREFIX}{k}" for k in range(len(instances))] if ids is None else [str(i) for i in ids]
        if len(ids) != len(instances) or len(set(ids)) != len(ids):
            raise ValueError(f"need one distinct id per instance, got {ids} for {len(instances)} instances")
        from fgs_viewer.select import live_viewer

        viewer = live_viewer(self.host, self.port)
        self.viewer = viewer
        if self._note is not None:
            viewer._remove([self._note])
            self._note = None
        session = _Session(len(instances), ids, [i.points for i in instances], [i.colors for i in instances])
        self._session = self.last_session = session
        handles: list[Any] = []
        callbacks: list[tuple[str, Any]] = []
        free = None
        if editable:
            P, C = selectable if selectable is not None else (np.zeros((0, 3)), np.zeros((0, 3)))
            free = {"points": np.asarray(P, float).reshape(-1, 3), "colors": np.asarray(C, float).reshape(-1, 3), "table": float(table_height)}
        try:
            with viewer._lock:
                callbacks = self._build(viewer, session, clean_vocabulary(vocabulary, self.max_words), background, handles, free)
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
                for kind, cb in callbacks:
                    try:
                        if kind == "click":
                            viewer.server.scene.remove_click_callback(cb)
                        else:
                            viewer.server.scene.remove_rect_select_callback(cb)
                    except Exception:
                        pass
                viewer._remove(handles)
            named = [f"`{session.ids[k]}` = **{n}**" for k, n in enumerate(session.names) if n and not session.gone[k]]
            left = sum(1 for k in session.live() if not session.names[k])
            self.announce(f"**Naming done.** {len(named)} named" + (f": {', '.join(named)}" if named else "")
                          + (f"; {left} left unnamed" if left else "") + (" (timed out)" if self.timed_out else "") + ".")
        return session.result()

    def announce(self, markdown: str, panel_label: str | None = None) -> None:
        """Show ``markdown`` in the page in place of the naming tools (what was named, saved,
        and what to run next), and ``panel_label`` in the panel's header; the page keeps both
        after the viewer stops (viser dims a page whose server has gone, instead of clearing
        it)."""
        viewer = self.viewer
        if viewer is None:
            return
        with viewer._lock:
            if self._note is None:
                self._note = viewer.server.gui.add_markdown(markdown)
            else:  # the same one, told more (removing and adding it again races the page's update of it)
                self._note.content = markdown
            if panel_label is not None:
                viewer.server.gui.set_panel_label(panel_label)
        try:
            viewer.server.flush()
        except Exception:
            pass

    # ------------------------------------------------------------------ the page
    def _build(self, viewer: Any, session: _Session, words: list[str], background: tuple[np.ndarray, np.ndarray] | None,
               handles: list[Any], free: dict | None) -> list[tuple[str, Any]]:
        scn, gui = viewer.server.scene, viewer.server.gui
        ids = session.ids  # grows as instances are added
        if background is not None:
            P, C = background
            if len(P):
                handles.append(scn.add_point_cloud("/naming/scene", points=P.astype(np.float32), colors=(C * 255).astype(np.uint8),
                                                   point_size=self.point_size, point_shape="circle", precision="float32"))
        flat: list[Any] = []
        true: list[Any] = []
        labels: list[Any] = []
        sizes: list[float] = []
        hits: list[float | None] = []

        def radius(k: int) -> float:
            if k >= len(hits) or hits[k] is None:
                r = hit_radius(session.points[k], self.point_size, self.pick_distance)
                if k < len(hits):
                    hits[k] = r
                return r
            return hits[k]
        free_node: list[Any] = [None]

        def drop(h: Any) -> None:
            if h is not None:
                try:
                    h.remove()
                except Exception:
                    pass
                handles[:] = [x for x in handles if x is not h]  # by identity: handles compare their arrays

        def draw(k: int) -> None:
            """(Re)draw instance k's clouds and label from the session."""
            while len(flat) <= k:
                flat.append(None)
                true.append(None)
                labels.append(None)
                sizes.append(self.point_size)
                hits.append(None)
            for h in (flat[k], true[k], labels[k]):
                drop(h)
            flat[k] = true[k] = labels[k] = None
            if session.gone[k]:
                return
            p, c = _subsample(session.points[k], session.colors[k], _MAX_INSTANCE_POINTS, k)
            if not len(p):
                return
            show_true = bool(true_colours.value) if true_colours is not None else False
            pal = np.broadcast_to(_PALETTE[k % len(_PALETTE)], p.shape)
            sizes[k] = draw_size(p, self.point_size)  # a sparse instance's points drawn big enough to be seen
            hits[k] = None
            size = sizes[k] * (2.0 if k == session.current else 1.0)
            flat[k] = scn.add_point_cloud(f"/naming/objects/{ids[k]}/flat", points=p.astype(np.float32), colors=np.ascontiguousarray(pal),
                                          point_size=size, point_shape="circle", precision="float32", visible=not show_true)
            true[k] = scn.add_point_cloud(f"/naming/objects/{ids[k]}/true", points=p.astype(np.float32),
                                          colors=(np.clip(c, 0, 1) * 255).astype(np.uint8), point_size=size,
                                          point_shape="circle", precision="float32", visible=show_true)
            top = np.array([p[:, 0].mean(), p[:, 1].mean(), p[:, 2].max() + 0.02])
            labels[k] = scn.add_label(f"/naming/labels/{ids[k]}", ids[k], position=top, anchor="bottom-center")
            handles.extend([flat[k], true[k], labels[k]])

        def draw_free() -> None:
            drop(free_node[0])
            free_node[0] = None
            if free is not None and len(free["points"]):
                P, C = dimmed(free["points"], free["colors"])
                free_node[0] = scn.add_point_cloud("/naming/free", points=P.astype(np.float32), colors=(C * 255).astype(np.uint8),
                                                   point_size=self.point_size, point_shape="circle", precision="float32")
                handles.append(free_node[0])

        true_colours = None
        for k in range(len(ids)):
            draw(k)
        draw_free()

        folder = gui.add_folder("Name the objects")
        handles.append(folder)
        with folder:
            intro = gui.add_markdown(
                f"**{len(ids)} objects found.** Choose one (the dropdown, or click its points), then click its name, "
                "type another, or skip it. Click *Done naming* when finished; objects not named stay unnamed."
            )
            choose = gui.add_dropdown("object", ids if ids else ["(none)"], initial_value=ids[0] if ids else "(none)",
                                      hint="the object being named; a name already given shows beside its id")
            table = gui.add_markdown("")
            handles += [intro, choose, table]
            word_buttons = []
            if words:
                handles.append(gui.add_markdown("**Names** (the instruction's first):"))
                for w in words:
                    word_buttons.append((w, gui.add_button(w)))
                handles += [b for _, b in word_buttons]
            text = gui.add_text("other name", "", hint="type a name that is not among the buttons, then Use this name")
            handles.append(gui.add_html(_LABEL_INPUTS))
            use = gui.add_button("Use this name")
            skip = gui.add_button("Skip (leave unnamed)")
            done = gui.add_button("Done naming", color="green")
            message = gui.add_markdown("")
            true_colours = gui.add_checkbox("true colours", initial_value=False)
            handles += [text, use, skip, done, message, true_colours]
        edit: dict[str, Any] = {}
        if free is not None:
            fix = gui.add_folder("Fix the objects")
            handles.append(fix)
            with fix:
                edit["help"] = gui.add_markdown(
                    "**Shift-drag a box** in the 3D view over some points, then *Add as a new object* (the free points in the box, "
                    "above the table, grown to the surface they belong to: an object the detector missed), or *Split off the chosen "
                    "object* (its points in the box become an object of their own). *Merge into the chosen object* joins the one "
                    "chosen under *merge with* to it."
                )
                edit["box"] = gui.add_markdown("No box drawn yet.")
                edit["add"] = gui.add_button("Add as a new object")
                edit["split"] = gui.add_button("Split off the chosen object")
                others = [i for i in ids[1:]] or ["(none)"]
                edit["other"] = gui.add_dropdown("merge with", others, initial_value=others[0])
                edit["merge"] = gui.add_button("Merge into the chosen object")
                handles += [edit[k] for k in ("help", "box", "add", "split", "other", "merge")]
        self._text, self._choose, self._table, self._message = text, choose, table, message
        box: dict[str, Any] = {}

        def option(k: int) -> str:
            """The dropdown's entry of instance k: its id, and its name once given."""
            return f"{ids[k]} ({session.names[k]})" if session.names[k] else ids[k]

        def index_of(entry: str) -> int | None:
            for k in session.live():
                if entry in (option(k), ids[k]):
                    return k
            return None

        def refresh() -> None:
            rows = []
            for k in session.live():
                i, name = ids[k], session.names[k]
                state = f"**{name}**" if name else ("skipped" if session.decided[k] else "not named yet")
                mark = "▶ " if k == session.current else ""
                rows.append(f"- {mark}`{i}`: {state}")
                lab = labels[k] if k < len(labels) else None
                if lab is not None:
                    lab.text = f"{'▶ ' if k == session.current else ''}{i}" + (f": {name}" if name else "")
                for cloud in ((flat[k], true[k]) if k < len(flat) else ()):
                    if cloud is not None:
                        cloud.point_size = sizes[k] * (2.0 if k == session.current else 1.0)
            table.content = "\n".join(rows)
            live = [ids[k] for k in session.live()]
            entries = [option(k) for k in session.live()]
            if entries and list(choose.options) != entries:
                choose.options = entries
            if ids and not session.gone[session.current] and choose.value != option(session.current):
                choose.value = option(session.current)
            if "other" in edit:
                rest = [i for i in live if i != ids[session.current]] or ["(none)"]
                if list(edit["other"].options) != rest:
                    edit["other"].options = rest

        def select(k: int) -> None:
            with viewer._lock:
                if session.done.is_set() or not 0 <= k < len(ids) or session.gone[k]:
                    return
                session.current = k
                if choose.value != option(k):
                    choose.value = option(k)  # calls on_update synchronously; it lands here again, harmlessly
                refresh()

        def decide(name: str | None) -> None:
            with viewer._lock:
                if session.done.is_set() or not ids:
                    return
                k = session.current
                session.names[k], session.decided[k] = name, True
                message.content = f"`{ids[k]}` is now **{name}**." if name else f"`{ids[k]}` stays unnamed."
                select(session.next_open())
                refresh()

        # -- fixing the objects (editable pages)
        def boxed(points: np.ndarray) -> np.ndarray:
            if not box or not len(points):
                return np.zeros(len(points), bool)
            return points_in_screen_box(points, box["position"], box["wxyz"], box["fov"], box["aspect"], box["min"], box["max"])

        def on_box(position, wxyz, fov, aspect, screen_min, screen_max) -> None:
            with viewer._lock:
                box.update(position=np.asarray(position, float), wxyz=np.asarray(wxyz, float), fov=float(fov), aspect=float(aspect),
                           min=tuple(screen_min), max=tuple(screen_max))
                n_free = int(boxed(free["points"]).sum()) if free is not None else 0
                k = session.current
                n_cur = int(boxed(session.points[k]).sum()) if ids and not session.gone[k] else 0
                if "box" in edit:
                    edit["box"].content = f"Box: {n_free} free points, {n_cur} of `{ids[k]}`." if ids else f"Box: {n_free} free points."

        def add_boxed() -> int | None:
            with viewer._lock:
                if free is None or session.done.is_set():
                    return None
                seeds = boxed(free["points"])
                grown = grow_selection(free["points"], seeds, free["table"])
                if grown.sum() < 10:
                    message.content = ("Nothing added: draw a box (shift-drag) over free points standing on the table."
                                       if not seeds.any() else "Nothing added: the boxed points do not stand above the table.")
                    return None
                k = session.add("added", free["points"][grown], free["colors"][grown])
                free["points"], free["colors"] = free["points"][~grown], free["colors"][~grown]
                draw(k)
                draw_free()
                message.content = f"`{ids[k]}` added ({int(grown.sum())} points); name it."
                select(k)
                return k

        def split_boxed() -> int | None:
            with viewer._lock:
                if session.done.is_set() or not ids:
                    return None
                cur = session.current
                inside = boxed(session.points[cur])
                if inside.sum() < 10 or inside.all():
                    message.content = (f"Nothing split: the box holds {int(inside.sum())} of `{ids[cur]}`'s {len(inside)} points; "
                                       "box the part to split off (shift-drag).")
                    return None
                k = session.add("split", session.points[cur][inside], session.colors[cur][inside], source=ids[cur])
                session.points[cur], session.colors[cur] = session.points[cur][~inside], session.colors[cur][~inside]
                session.touched[cur] = True
                if session.carve[cur] is not None and not session.parts[cur]:  # an added one, split again
                    session.carve[cur] = session.points[cur]
                draw(cur)
                draw(k)
                message.content = f"`{ids[k]}` split off `{ids[cur]}` ({int(inside.sum())} points); name it."
                select(k)
                return k

        def merge_into(other_id: str) -> bool:
            with viewer._lock:
                if session.done.is_set() or other_id not in ids:
                    return False
                cur, other = session.current, ids.index(other_id)
                if other == cur or session.gone[other]:
                    return False
                session.merge(cur, other)
                draw(other)
                draw(cur)
                message.content = f"`{other_id}` merged into `{ids[cur]}`."
                refresh()
                return True

        def on_choose(_event) -> None:
            k = index_of(str(choose.value))
            if k is not None:
                select(k)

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
        if edit:
            edit["add"].on_click(lambda e: add_boxed())
            edit["split"].on_click(lambda e: split_boxed())
            edit["merge"].on_click(lambda e: merge_into(str(edit["other"].value)))

        def clicked(origin, direction) -> int | None:
            """Choose what a click ray hits (``pick_instance``) and say so, with the other
            objects along the ray."""
            live = [k for k in session.live()]
            inst = [ObjectInstance(k, (), session.points[k], session.colors[k]) for k in live]
            radii = [radius(k) for k in live]
            counts = ray_counts(inst, origin, direction, self.pick_distance, radii)
            j = pick_instance(inst, origin, direction, self.pick_distance, radii)
            with viewer._lock:
                if session.done.is_set():
                    return None
                if j is None:
                    message.content = (f"The click passed no object's points (within {100 * self.pick_distance:.0f} cm of the ray); "
                                       "click on an object's points or use the dropdown.")
                    return None
                k = live[j]
                others = sorted(((c, live[i]) for i, (c, _, _) in enumerate(counts) if c and i != j), reverse=True)
                also = "; also along the ray: " + ", ".join(f"`{option(o)}` ({c})" for c, o in others[:3]) if others else ""
                message.content = f"Picked `{option(k)}`: {counts[j][0]} of its points along the ray{also}."
                select(k)
                return k

        def on_scene_click(event) -> None:
            clicked(event.ray_origin, event.ray_direction)

        def on_rect(event) -> None:
            cam = event.client.camera
            on_box(cam.position, cam.wxyz, cam.fov, cam.aspect, event.screen_min, event.screen_max)

        callbacks: list[tuple[str, Any]] = []
        try:
            callbacks.append(("click", scn.on_click()(on_scene_click)))
        except Exception:  # an older viser without scene-level clicks: the dropdown still works
            pass
        if edit:
            try:
                callbacks.append(("rect", scn.on_rect_select(modifier="shift")(on_rect)))
            except Exception:  # an older viser without box selection: the tools say nothing was boxed
                pass
        self._select, self._decide, self._labels, self._clicked, self._sizes = select, decide, labels, clicked, sizes  # for tests
        self._on_box, self._add_boxed, self._split_boxed, self._merge_into = on_box, add_boxed, split_boxed, merge_into
        self._box_text = edit.get("box")
        refresh()
        return callbacks
