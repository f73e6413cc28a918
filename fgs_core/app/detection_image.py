"""``detections.png``: what the detection stage found, drawn over every view.

One tile per frame: the image dimmed, each instance's mask in its own colour (one colour per
``instance_id`` across the views, so an object has the same colour in every tile), its label
(the name, or ``object_<k>``) written at the mask, the chosen table plane's outline projected
into the view (yellow), and the points the detector dropped as outside the table (grey dots
with a dark centre). The table and the dropped points come from the observation's
``metadata["detection_geometry"]`` (``fgs_core.app.detection``) when the detector put them there;
without them the masks and labels are drawn alone. Numpy and PIL.
"""

from __future__ import annotations

from typing import Any, Mapping, Sequence

import numpy as np

from fgs_core.app.detection import GEOMETRY_KEY
from fgs_core.geometry.ply import write_vertices
from fgs_core.geometry.points import backproject, voxel_ids
from fgs_core.types import CameraInfo, Observation

__all__ = ["PALETTE", "instance_colours", "observed_points", "render_detections", "table_outline_world", "write_observed_points"]

#: distinct colours, cycled (tab10 without its grey, then a few more)
PALETTE = np.array([
    (31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189),
    (140, 86, 75), (227, 119, 194), (188, 189, 34), (23, 190, 207), (0, 0, 128),
    (128, 0, 0), (0, 128, 128),
], dtype=np.uint8)
TABLE_RGB = (255, 230, 0)
DROPPED_RGB = (170, 170, 170)
_ALPHA = 0.6


def instance_colours(obs: Observation) -> dict[tuple[int, int], tuple[int, int, int]]:
    """Colour of every detection, keyed by (frame, detection index): one per ``instance_id``
    (>= 0), in the order the ids first appear; detections with id -1 (not associated across
    views) one per label (the n-th of a label in a frame with the n-th in the others)."""
    key_of: dict[Any, int] = {}
    out: dict[tuple[int, int], tuple[int, int, int]] = {}
    for fi, frame in enumerate(obs.frames):
        seen: dict[str, int] = {}
        for di, d in enumerate(frame.detections or ()):
            if d.instance_id < 0:
                seen[d.label] = seen.get(d.label, -1) + 1
            key = ("id", int(d.instance_id)) if d.instance_id >= 0 else ("label", d.label, seen[d.label])
            k = key_of.setdefault(key, len(key_of))
            out[(fi, di)] = tuple(int(v) for v in PALETTE[k % len(PALETTE)])
    return out


def table_outline_world(table: Mapping[str, Any]) -> np.ndarray | None:
    """The table polygon of a ``detection_geometry["table"]`` entry as (K,3) world points: its
    xy vertices lifted onto the plane (``point``, ``normal``); None without a polygon."""
    poly = table.get("polygon") if table else None
    if poly is None or len(poly) < 3:
        return None
    xy = np.asarray(poly, float).reshape(-1, 2)
    p = np.asarray(table.get("point", (0.0, 0.0, 0.0)), float).reshape(3)
    n = np.asarray(table.get("normal", (0.0, 0.0, 1.0)), float).reshape(3)
    if abs(n[2]) < 1e-6:
        return None
    z = p[2] - (n[0] * (xy[:, 0] - p[0]) + n[1] * (xy[:, 1] - p[1])) / n[2]
    return np.column_stack([xy, z])


def _project(camera: CameraInfo, pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    uv, z = camera.project(pts)
    return uv, z > 1e-3


def _polyline(camera: CameraInfo, outline: np.ndarray, samples: int = 24) -> list[np.ndarray]:
    """The closed outline, densified and cut where it goes behind the camera: runs of (u, v)."""
    closed = np.vstack([outline, outline[:1]])
    t = np.linspace(0.0, 1.0, samples, endpoint=False)
    dense = np.concatenate([a + t[:, None] * (b - a) for a, b in zip(closed[:-1], closed[1:])] + [closed[-1:]])
    uv, ok = _project(camera, dense)
    runs, cur = [], []
    for q, good in zip(uv, ok):
        if good and np.all(np.isfinite(q)):
            cur.append(q)
        elif cur:
            runs.append(np.array(cur))
            cur = []
    if cur:
        runs.append(np.array(cur))
    return [r for r in runs if len(r) > 1]


def _label_anchor(mask: np.ndarray) -> tuple[int, int]:
    """A pixel of the mask near its centre (the mask pixel nearest its centroid)."""
    v, u = np.nonzero(mask)
    cu, cv = u.mean(), v.mean()
    k = int(np.argmin((u - cu) ** 2 + (v - cv) ** 2))
    return int(u[k]), int(v[k])


def _tile(obs: Observation, fi: int, colours: Mapping[tuple[int, int], tuple[int, int, int]], outline: np.ndarray | None,
          dropped: np.ndarray | None) -> Any:
    from PIL import Image, ImageDraw

    frame = obs.frames[fi]
    rgb = np.asarray(frame.rgb, dtype=np.float32)
    img = 0.55 * rgb + 0.45 * 255.0 * 0.5  # dimmed, so the colours stand out
    dets = tuple(frame.detections or ())
    for di, d in enumerate(dets):
        m = np.asarray(d.mask, bool)
        if m.shape == img.shape[:2] and m.any():
            img[m] = (1 - _ALPHA) * img[m] + _ALPHA * np.asarray(colours[(fi, di)], np.float32)
    canvas = Image.fromarray(np.clip(img, 0, 255).astype(np.uint8))
    draw = ImageDraw.Draw(canvas)
    H, W = img.shape[:2]
    if dropped is not None and len(dropped):
        uv, ok = _project(frame.camera, dropped)
        uv = uv[ok & np.all(np.isfinite(uv), axis=1)]
        inside = (uv[:, 0] >= 0) & (uv[:, 0] < W) & (uv[:, 1] >= 0) & (uv[:, 1] < H)
        uv = uv[inside]
        if len(uv) > 4000:  # a sparse pattern is enough to show where they are
            uv = uv[np.random.default_rng(0).choice(len(uv), 4000, replace=False)]
        for u, v in uv:
            draw.ellipse([u - 1.5, v - 1.5, u + 1.5, v + 1.5], fill=DROPPED_RGB, outline=(60, 60, 60))
    if outline is not None:
        for run in _polyline(frame.camera, outline):
            draw.line([tuple(map(float, q)) for q in run], fill=TABLE_RGB, width=2)
    placed: list[tuple[int, int, int]] = []
    masks = [np.asarray(d.mask, bool) for d in dets]
    covered = np.zeros((H, W), bool)
    for m in masks:
        if m.shape == (H, W):
            covered |= m
    cum = np.pad(covered.astype(np.int32).cumsum(0).cumsum(1), ((1, 0), (1, 0)))  # summed-area table of the masks
    for di, d in enumerate(dets):  # labels last: on top of everything
        m = masks[di]
        if m.shape != (H, W) or not m.any():
            continue
        u, v = _label_anchor(m)
        text = str(d.label)
        tw = 6 * len(text) + 4
        rows, cols = np.nonzero(m.any(axis=1))[0], np.nonzero(m.any(axis=0))[0]
        # beside the mask, where it covers no mask and no other label: above, below, right, left, then further out
        spots = []
        for step in range(4):
            off = 14 * step
            spots += [(u - tw // 2, rows[0] - 16 - off), (u - tw // 2, rows[-1] + 4 + off), (cols[-1] + 4 + off, v - 6), (cols[0] - tw - 4 - off, v - 6)]

        def cost(x0: int, y0: int, tw: int = tw) -> float:
            x0, y0 = min(max(x0, 0), max(W - tw - 1, 0)), min(max(y0, 0), max(H - 13, 0))
            x1, y1 = min(x0 + tw + 1, W), min(y0 + 13, H)
            on_masks = cum[y1, x1] - cum[y0, x1] - cum[y1, x0] + cum[y0, x0]
            on_labels = any(x0 < a + w_ and a < x0 + tw and y0 < b + 13 and b < y0 + 13 for a, b, w_ in placed)
            return float(on_masks) + 1e6 * on_labels

        x0, y0 = min(spots, key=lambda q: cost(int(q[0]), int(q[1])))  # the first of the cheapest
        x0, y0 = min(max(int(x0), 0), max(W - tw - 1, 0)), min(max(int(y0), 0), max(H - 13, 0))
        placed.append((x0, y0, tw))
        ex = min(max(u, x0), x0 + tw)
        ey = y0 + 12 if y0 + 6 < v else y0
        draw.line([(u, v), (ex, ey)], fill=colours[(fi, di)], width=1)
        draw.rectangle([x0, y0, x0 + tw, y0 + 12], fill=(255, 255, 255), outline=colours[(fi, di)])
        draw.text((x0 + 2, y0), text, fill=(0, 0, 0))
    return canvas


def render_detections(obs: Observation, path: str, geometry: Mapping[str, Any] | None = None, columns: int = 3,
                      max_tile_width: int = 640, frames: Sequence[int] | None = None) -> str:
    """Write the detections of ``obs`` (the frames ``frames``, all by default) as one image at
    ``path``; returns ``path``. ``geometry``: the detector's ``detection_geometry`` entry
    (default: the observation's own)."""
    from PIL import Image, ImageDraw

    if geometry is None:
        geometry = dict(obs.metadata or {}).get(GEOMETRY_KEY) or {}
    outline = table_outline_world(dict(geometry.get("table") or {}))
    dropped = geometry.get("dropped_points")
    dropped = None if dropped is None else np.asarray(dropped, float).reshape(-1, 3)
    colours = instance_colours(obs)
    frames = list(range(len(obs.frames))) if frames is None else list(frames)
    tiles = []
    for fi in frames:
        t = _tile(obs, fi, colours, outline, dropped)
        if t.width > max_tile_width:
            t = t.resize((max_tile_width, int(round(t.height * max_tile_width / t.width))))
        tiles.append((fi, t))
    if not tiles:
        raise ValueError("no frame to draw")
    head = 16
    columns = max(1, min(columns, len(tiles)))
    rows = (len(tiles) + columns - 1) // columns
    tw, th = max(t.width for _, t in tiles), max(t.height for _, t in tiles)
    sheet = Image.new("RGB", (columns * tw, rows * (th + head)), (255, 255, 255))
    draw = ImageDraw.Draw(sheet)
    for k, (fi, t) in enumerate(tiles):
        x, y = (k % columns) * tw, (k // columns) * (th + head)
        n = len(tuple(obs.frames[fi].detections or ()))
        extra = ("; yellow: table" if outline is not None else "") + ("; grey dots: dropped" if dropped is not None and len(dropped) else "")
        draw.text((x + 3, y + 2), f"{obs.frames[fi].camera.name}: {n} instances{extra}", fill=(0, 0, 0))
        sheet.paste(t, (x, y + head))
    sheet.save(path)
    return path


def observed_points(obs: Observation, voxel: float = 0.004) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The observation's valid-depth points inside its workspace, one per ``voxel`` (metres;
    the first point met): world points (N,3), colours (N,3) uint8 and the ``instance_id`` of
    the detection that holds each one's pixel (-1: none, or a detection without an id)."""
    P, C, I = [], [], []
    for frame in obs.frames:
        pts, pix = backproject(frame.depth, frame.camera)
        inst = np.full(np.asarray(frame.depth).size, -1, np.int32)
        for d in frame.detections or ():
            inst[np.asarray(d.mask, bool).reshape(-1)] = int(d.instance_id)
        P.append(pts)
        C.append(np.asarray(frame.rgb).reshape(-1, 3)[pix])
        I.append(inst[pix])
    P = np.concatenate(P) if P else np.zeros((0, 3))
    C = np.concatenate(C) if C else np.zeros((0, 3), np.uint8)
    I = np.concatenate(I) if I else np.zeros(0, np.int32)
    lo, hi = np.asarray(obs.workspace.lower, float), np.asarray(obs.workspace.upper, float)
    inside = np.all((P >= lo) & (P <= hi), axis=1)
    P, C, I = P[inside], C[inside], I[inside]
    if len(P) and voxel > 0:
        inv, _, _ = voxel_ids(P, voxel, lo)
        _, first = np.unique(inv, return_index=True)
        P, C, I = P[first], C[first], I[first]
    return P, np.asarray(C, np.uint8), I


def write_observed_points(obs: Observation, path: str, voxel: float = 0.004) -> str:
    """``observed.ply``: ``observed_points`` as a binary PLY (``x y z`` float32, ``red green
    blue`` uchar, ``instance`` int32: the detection's ``instance_id``, -1 none); what
    ``fgs view RUN_DIR --name`` offers a person to add the objects the detector missed."""
    from fgs_core.app.atomic import replace_with

    P, C, I = observed_points(obs, voxel)
    cols = {"x": P[:, 0].astype(np.float32), "y": P[:, 1].astype(np.float32), "z": P[:, 2].astype(np.float32),
            "red": C[:, 0], "green": C[:, 1], "blue": C[:, 2], "instance": I.astype(np.int32)}
    replace_with(path, lambda tmp: write_vertices(tmp, cols, comments=[f"fgs observed points: valid depth inside the workspace, one per {voxel:g} m voxel"]))
    return path
