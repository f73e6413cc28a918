"""``PointCloudScene``: a fused, segmented RGB-D point cloud that can be queried, edited,
rendered and exported.

The primitives are the points ``scene.points`` (N,3, world metres) with ``scene.colors``
(N,3, [0,1]) and ``scene.point_object`` (N,) the index of the object each point belongs to
(-1 for the background). ``SceneObject.indices`` index these arrays. Arrays are read-only:
``transform`` builds new ones for what moves and shares the rest.
"""

from __future__ import annotations

import logging
from typing import Sequence

import numpy as np

from fgs_core.errors import ConfigError
from fgs_core.geometry.polygons import points_in_polygon
from fgs_core.geometry.table_extent import table_extent
from fgs_core.types import Bounds, CameraInfo, Rendering, Scene, SceneObject, SupportSurface

__all__ = ["PointCloudScene", "transform_support", "splat", "apply_rigid", "project"]

log = logging.getLogger(__name__)


def _ro(a: np.ndarray) -> np.ndarray:
    a = np.asarray(a)
    if a.flags.writeable:
        a = a.copy() if a.base is not None else a
        a.setflags(write=False)
    return a


def apply_rigid(T: np.ndarray, p: np.ndarray) -> np.ndarray:
    """``p @ R.T + t`` for (N,3) points, element-wise (a BLAS call for a 3x3 product can stall
    for hundreds of milliseconds on a busy machine with threaded BLAS)."""
    p = np.asarray(p, dtype=np.float64)
    out = np.empty_like(p)
    for r in range(3):
        out[:, r] = T[r, 0] * p[:, 0] + T[r, 1] * p[:, 1] + T[r, 2] * p[:, 2] + T[r, 3]
    return out


def project(camera: CameraInfo, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``camera.project`` done element-wise: (N,2) pixel coordinates (u, v) and depth (N,)."""
    pc = apply_rigid(np.linalg.inv(np.asarray(camera.T_world_cam, dtype=np.float64)), points)
    K = np.asarray(camera.K, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        x, y = pc[:, 0] / pc[:, 2], pc[:, 1] / pc[:, 2]
    uv = np.stack([K[0, 0] * x + K[0, 1] * y + K[0, 2], K[1, 1] * y + K[1, 2]], axis=1)
    return uv, pc[:, 2]


def transform_support(s: SupportSurface, T: np.ndarray) -> SupportSurface:
    """A support surface moved by the rigid transform T (world frame). The polygon is moved
    in 3D at the surface's height and projected back onto the xy plane."""
    poly = np.asarray(s.polygon, dtype=float)
    p3 = np.c_[poly, np.full(len(poly), s.height)]
    q = apply_rigid(T, p3)
    from fgs_pointcloud.geometry import convex_hull_2d

    hull = convex_hull_2d(q[:, :2]) if len(q) >= 3 else q[:, :2]
    return SupportSurface(polygon=hull, height=float(q[:, 2].mean()), wall_height=s.wall_height, kind=s.kind)


def splat(
    points: np.ndarray,
    colors: np.ndarray,
    ids: np.ndarray,
    camera: CameraInfo,
    radius_m: float,
    max_radius_px: int = 6,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Z-buffered splatting of points as screen-space disks.

    Each point covers the pixels within ``max(0.5, f * radius_m / z)`` pixels (capped at
    ``max_radius_px``) of its projection; the nearest point wins each pixel. Returns
    ``(rgb (H,W,3) float [0,1], depth (H,W) float32 with 0 = empty, id (H,W) int32 with -1 = empty)``.
    """
    H, W = int(camera.height), int(camera.width)
    rgb = np.zeros((H, W, 3), dtype=np.float32)
    depth = np.zeros((H, W), dtype=np.float32)
    out_ids = np.full((H, W), -1, dtype=np.int32)
    if len(points) == 0:
        return rgb, depth, out_ids
    uv, z = project(camera, points)
    f = float(camera.K[0, 0])
    ok = np.isfinite(z) & (z > 1e-3) & np.all(np.isfinite(uv), axis=1)
    ok &= (uv[:, 0] > -max_radius_px) & (uv[:, 0] < W + max_radius_px)
    ok &= (uv[:, 1] > -max_radius_px) & (uv[:, 1] < H + max_radius_px)
    idx = np.flatnonzero(ok)
    if len(idx) == 0:
        return rgb, depth, out_ids
    u, v, zz = uv[idx, 0], uv[idx, 1], z[idx]
    r = np.clip(f * radius_m / zz, 0.5, max_radius_px)
    rmax = int(np.ceil(r.max()))
    us, vs, zs, src = [], [], [], []
    for dv in range(-rmax, rmax + 1):
        for du in range(-rmax, rmax + 1):
            d2 = du * du + dv * dv
            sel = np.flatnonzero(r * r >= d2) if d2 > 0 else np.arange(len(idx))
            if len(sel) == 0:
                continue
            uu = np.rint(u[sel]).astype(np.int64) + du
            vv = np.rint(v[sel]).astype(np.int64) + dv
            inb = (uu >= 0) & (uu < W) & (vv >= 0) & (vv < H)
            us.append(uu[inb])
            vs.append(vv[inb])
            zs.append(zz[sel][inb])
            src.append(idx[sel][inb])
    pix = np.concatenate(vs) * W + np.concatenate(us)
    zc = np.concatenate(zs)
    sc = np.concatenate(src)
    zbuf = np.full(H * W, np.inf)
    np.minimum.at(zbuf, pix, zc)  # the z-buffer
    win = zc <= zbuf[pix]  # the nearest candidate of each pixel (exact ties: either)
    p, s_win = pix[win], sc[win]
    depth.reshape(-1)[p] = zc[win]
    rgb.reshape(-1, 3)[p] = np.asarray(colors)[s_win]
    out_ids.reshape(-1)[p] = np.asarray(ids)[s_win]
    return rgb, depth, out_ids


class PointCloudScene(Scene):
    """A scene of fused RGB-D points.

    ``points`` (N,3) float64 world metres, ``colors`` (N,3) float32 in [0,1],
    ``point_object`` (N,) int32 object index (-1: background). ``voxel_size`` (metres) is the
    spacing of the fused points, used as the splat size when rendering. ``text_encoder``
    embeds queries (``"minilm"`` or ``"hash"``). ``table_color`` (3,) in [0,1] fills the table
    plane where no point was seen (under a moved object) when rendering.
    """

    representation = "pointcloud"

    def __init__(
        self,
        objects: Sequence[SceneObject],
        background: SceneObject | None,
        workspace: Bounds,
        table_height: float,
        points: np.ndarray,
        colors: np.ndarray,
        point_object: np.ndarray,
        voxel_size: float = 0.004,
        text_encoder: str = "minilm",
        table_color: np.ndarray | None = None,
        metadata: dict | None = None,
    ) -> None:
        super().__init__(objects, background, workspace, table_height)
        self.points = _ro(np.asarray(points, dtype=np.float64).reshape(-1, 3))
        self.colors = _ro(np.asarray(colors, dtype=np.float32).reshape(-1, 3))
        self.point_object = _ro(np.asarray(point_object, dtype=np.int32).reshape(-1))
        if not (len(self.points) == len(self.colors) == len(self.point_object)):
            raise ValueError("points, colors and point_object must have the same length")
        self.voxel_size = float(voxel_size)
        self.text_encoder = text_encoder
        self.table_color = None if table_color is None else np.asarray(table_color, dtype=np.float32)
        self.metadata = dict(metadata or {})

    # -- semantics
    def query(self, text: str) -> dict[str, float]:
        """Object id -> score in [0,1]: the best ``label_score * cos(query, name)`` over each
        object's labels and their synonyms (``metadata["synonyms"]``: label -> names, weighted
        0.9), with text embeddings by ``text_encoder``; never below the base word match."""
        base = super().query(text)
        if not self.objects or not str(text).strip():
            return base
        syn = self.metadata.get("synonyms") or {}
        per_obj: list[dict[str, float]] = []  # name -> weight (label score, 0.9 x for synonyms)
        names: list[str] = []
        for o in self.objects:
            scores = {k: float(v) for k, v in o.label_scores.items()} or {o.label: 1.0}
            w: dict[str, float] = {}
            for lab, conf in scores.items():
                w[lab] = max(w.get(lab, 0.0), conf)
                for alias in syn.get(lab, ()) if isinstance(syn, dict) else ():
                    w[str(alias)] = max(w.get(str(alias), 0.0), 0.9 * conf)
            per_obj.append(w)
            names.extend(n for n in w if n not in names)
        from fgs_core.text import embed_texts, text_encoder_names

        try:
            e = embed_texts([text] + names, self.text_encoder)
        except ImportError as err:  # no text model: fall back to word matching
            log.warning("query(%r): text embeddings unavailable (%s); using word matching", text, err)
            return base
        except ConfigError as err:
            if text_encoder_names():  # encoders exist, the name is wrong: say so
                raise
            log.warning("query(%r): no text encoder installed (%s); using word matching", text, err)
            return base
        sim = dict(zip(names, np.clip(e[1:] @ e[0], 0.0, 1.0)))
        return {
            o.id: float(max(max(wt * float(sim[n]) for n, wt in w.items()), base.get(o.id, 0.0)))
            for o, w in zip(self.objects, per_obj)
        }

    # -- editing
    def transform(self, object_id: str, T: np.ndarray) -> "PointCloudScene":
        """A new scene with ``object_id``'s points (and support surfaces) moved by the 4x4
        world-frame rigid transform T; this scene is left untouched."""
        T = np.asarray(T, dtype=float)
        if T.shape != (4, 4) or not np.all(np.isfinite(T)):
            raise ValueError(f"transform of {object_id!r}: T must be a finite 4x4 matrix, got shape {T.shape}")
        R = T[:3, :3]
        if not np.allclose(R.T @ R, np.eye(3), atol=1e-5) or np.linalg.det(R) < 0:
            raise ValueError(f"transform of {object_id!r}: T is not a rigid transform (rotation not orthonormal)")
        obj = self.object(object_id)  # KeyError naming the objects if absent
        k = [o.id for o in self.objects].index(object_id)
        idx = np.asarray(obj.indices, dtype=np.int64)
        pts = np.array(self.points, copy=True)
        pts[idx] = apply_rigid(T, pts[idx])
        moved_pts = pts[idx]
        moved_pts.setflags(write=False)
        new_obj = SceneObject(
            id=obj.id,
            label=obj.label,
            points=moved_pts,
            colors=obj.colors,
            indices=obj.indices,
            label_scores=dict(obj.label_scores),
            supports=tuple(transform_support(s, T) for s in obj.supports),
            support_evidence=obj.support_evidence,
        )
        objects = list(self.objects)
        objects[k] = new_obj
        return PointCloudScene(
            objects,
            self.background,
            self.workspace,
            self.table_height,
            pts,
            self.colors,
            self.point_object,
            voxel_size=self.voxel_size,
            text_encoder=self.text_encoder,
            table_color=self.table_color,
            metadata={**self.metadata, "edits": list(self.metadata.get("edits", [])) + [(object_id, T.tolist())]},
        )

    # -- output
    def render(self, camera: CameraInfo, fill_table: bool = True, splat_scale: float = 0.8) -> Rendering:
        """Render from ``camera`` by z-buffered point splatting.

        Points are drawn as disks of radius ``splat_scale * voxel_size`` (so the surface has no
        holes); where no point lands and ``fill_table`` is set, the table plane (z =
        table_height, inside the table's measured outline, ``fgs_core.geometry.table_extent``) is
        drawn in the table's colour.
        ``instance`` indexes ``object_ids`` (the objects, in scene order); -1 is background.
        """
        rgb, depth, inst = splat(self.points, self.colors, self.point_object, camera, splat_scale * self.voxel_size)
        if fill_table:
            self._fill_table(camera, rgb, depth)
        rgb8 = np.clip(np.rint(rgb * 255.0), 0, 255).astype(np.uint8)
        return Rendering(rgb=rgb8, depth=depth, instance=inst, object_ids=tuple(o.id for o in self.objects))

    def _fill_table(self, camera: CameraInfo, rgb: np.ndarray, depth: np.ndarray) -> None:
        H, W = depth.shape
        empty = depth <= 0
        if not empty.any():
            return
        color = self.table_color
        if color is None:
            bg = self.point_object < 0
            if not bg.any():
                return
            color = np.median(self.colors[bg], axis=0)
        vv, uu = np.nonzero(empty)
        Ki = np.linalg.inv(np.asarray(camera.K, dtype=float))
        T = np.asarray(camera.T_world_cam, dtype=float)
        # ray directions in the world for camera rays with z = 1 (element-wise, see apply_rigid)
        rc = [Ki[r, 0] * uu + Ki[r, 1] * vv + Ki[r, 2] for r in range(3)]
        rw = [T[r, 0] * rc[0] + T[r, 1] * rc[1] + T[r, 2] * rc[2] for r in range(3)]
        o = T[:3, 3]
        with np.errstate(divide="ignore", invalid="ignore"):
            s = (self.table_height - o[2]) / rw[2]  # s is also the depth along the optical axis
        xy = np.stack([o[0] + rw[0] * s, o[1] + rw[1] * s], axis=1)
        hit = np.isfinite(s) & (s > 0)
        lo, hi = np.asarray(self.workspace.lower), np.asarray(self.workspace.upper)
        hit &= np.all((xy >= lo[:2]) & (xy <= hi[:2]), axis=1)
        hit[hit] = points_in_polygon(xy[hit], table_extent(self).polygon)  # not past a finite table's edge
        depth[vv[hit], uu[hit]] = s[hit]
        rgb[vv[hit], uu[hit]] = color

    def export(self, path: str) -> None:
        """Write a binary little-endian PLY: float x, y, z (world metres), uchar red, green,
        blue, and int ``instance`` (object index, -1 background)."""
        from fgs_core.geometry.ply import write_vertices

        pts = np.asarray(self.points, dtype=np.float32)
        c = np.clip(np.rint(self.colors * 255.0), 0, 255).astype(np.uint8)
        objects = " ".join(o.id for o in self.objects)
        write_vertices(path, {"x": pts[:, 0], "y": pts[:, 1], "z": pts[:, 2], "red": c[:, 0], "green": c[:, 1], "blue": c[:, 2],
                              "instance": np.asarray(self.point_object).astype(np.int32)},
                       comments=[f"forecast-gs pointcloud scene; instance indexes objects: {objects}"])

    def to_json(self) -> dict:
        out = super().to_json()
        out["num_points"] = int(len(self.points))
        out["voxel_size"] = self.voxel_size
        return out
