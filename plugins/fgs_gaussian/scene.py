"""The Gaussian scene: object-level subsets of a fitted field, editing and rendering.

Objects are found the paper's way: each Gaussian's open-vocabulary label scores (its distilled
feature against the vocabulary's text embeddings) pick a label, and the Gaussians of a label are
split into spatial clusters; every cluster large enough is one ``SceneObject``. The rest (table,
background) is the scene's ``background``. ``transform`` moves an object's Gaussians rigidly
(means x' = R x + t, covariances R Sigma R^T by composing rotations, view-dependent colour and
normals turned with them), ``render`` draws RGB (spherical harmonics of the model's degree
evaluated at each view), depth and instance ids from any camera, ``export`` writes the
standard 3DGS PLY.
"""

from __future__ import annotations

import threading
from typing import Sequence

import numpy as np

from fgs_core.app.detection import distinct_unnamed, is_unnamed
from fgs_core.geometry.polygons import convex_hull_2d
from fgs_core.geometry.supports import estimate_supports
from fgs_core.types import Bounds, CameraInfo, Rendering, Scene, SceneObject, SupportSurface
from fgs_gaussian.model import GaussianModel

_render_lock = threading.Lock()
_rasterizers: dict = {}


def _rasterizer(backend: str):
    from fgs_gaussian.rasterizer import make_rasterizer

    r = _rasterizers.get(backend)
    if r is None:
        r = _rasterizers[backend] = make_rasterizer(backend)
    return r


# --------------------------------------------------------------------------- objects


def _clusters(points: np.ndarray, radius: float) -> list[np.ndarray]:
    """Connected components of the graph linking points closer than ``radius`` (metres),
    largest first."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    n = len(points)
    if n == 0:
        return []
    pairs = cKDTree(points).query_pairs(radius, output_type="ndarray")
    g = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n)) if len(pairs) else coo_matrix((n, n))
    k, lab = connected_components(g, directed=False)
    comps = [np.nonzero(lab == i)[0] for i in range(k)]
    return sorted(comps, key=len, reverse=True)


def _convex_polygon(xy: np.ndarray) -> np.ndarray:
    """Counter-clockwise convex hull of (N,2) points; the bounding box when it has none."""
    return convex_hull_2d(xy, degenerate="box", pad=0.0, min_area=0.0)


def _open_floor(obj_pts: np.ndarray, low_pts: np.ndarray, inset: float = 0.01, cell: float = 0.01) -> np.ndarray:
    """Boolean mask of ``low_pts`` (near the table plane) that are the floor of the object of
    ``obj_pts``: at least ``inset`` m inside its x,y hull (mask bleed widens a footprint by a
    few mm) with none of its points more than 1 cm above them (a box's or tray's bed, as
    opposed to the table seen under a round object's bulge)."""
    if len(low_pts) == 0 or len(obj_pts) < 10:
        return np.zeros(len(low_pts), dtype=bool)
    poly = _convex_polygon(obj_pts[:, :2])
    edge = np.roll(poly, -1, axis=0) - poly
    normal = np.stack([edge[:, 1], -edge[:, 0]], axis=1) / np.maximum(np.linalg.norm(edge, axis=1), 1e-12)[:, None]
    depth_in = -((low_pts[:, None, :2] - poly[None]) * normal[None]).sum(-1).max(axis=1)  # CCW: outward normals
    ok = depth_in >= inset
    if not ok.any():
        return ok
    lo = obj_pts[:, :2].min(axis=0)
    cells = {}
    for key, z in zip(map(tuple, np.floor((obj_pts[:, :2] - lo) / cell).astype(int)), obj_pts[:, 2]):
        cells[key] = max(cells.get(key, -np.inf), float(z))
    keys = map(tuple, np.floor((low_pts[:, :2] - lo) / cell).astype(int))
    above = np.array([cells.get(k, -np.inf) for k in keys])
    return ok & (above < low_pts[:, 2] + 0.01)


def _merge_touching(groups: list[tuple[str, np.ndarray]], means: np.ndarray, link: dict[str, float]) -> list[tuple[str, np.ndarray]]:
    """Merge groups of one label that come within its linking distance of each other, largest
    first: a patch of a box's floor poking above the height cut is cut off from the walls
    until the floor below the cut has joined them."""
    from scipy.spatial import cKDTree

    out: list[tuple[str, np.ndarray]] = []
    for label, ind in sorted(groups, key=lambda g: len(g[1]), reverse=True):
        for k, (other_label, other) in enumerate(out):
            if other_label == label and np.isfinite(cKDTree(means[other]).query(means[ind], distance_upper_bound=link.get(label, 0.0))[0]).any():
                out[k] = (label, np.concatenate([other, ind]))
                break
        else:
            out.append((label, ind))
    return out


def _detection_coverage(groups: list[tuple[str, np.ndarray]], means: np.ndarray, frames):
    """How the frames' detections cover the groups (``fgs_core.geometry.coverage.DetectionCoverage``, a
    Gaussian counting as seen by a frame when its mean lies within 1 cm of the observed depth at
    its pixel; where masks overlap, the surest detection holds the pixel), and the label of
    each detection, numbered across frames."""
    from fgs_core.geometry.coverage import DetectionCoverage

    G, V = len(groups), len(frames)
    det_labels: list[str] = []
    seen = np.zeros((G, V), dtype=np.int64)
    rows: list[tuple[int, int, np.ndarray]] = []  # (group, view, detection of each seen Gaussian)
    for v, f in enumerate(frames):
        dets = list(getattr(f, "detections", ()) or ())
        offset = len(det_labels)
        det_labels += [d.label for d in dets]
        if not dets:
            continue
        depth = np.asarray(f.depth, dtype=float)
        H, W = depth.shape
        inst = np.full((H, W), -1, dtype=np.int64)
        for k in sorted(range(len(dets)), key=lambda k: dets[k].confidence):  # the surest on top
            inst[np.asarray(dets[k].mask, dtype=bool)] = offset + k
        K = np.asarray(f.camera.K, dtype=float)
        T = np.linalg.inv(np.asarray(f.camera.T_world_cam, dtype=float))
        for g, (_, ind) in enumerate(groups):
            pc = means[ind] @ T[:3, :3].T + T[:3, 3]
            z = pc[:, 2]
            ok = z > 1e-3
            u = np.round(K[0, 0] * pc[ok, 0] / z[ok] + K[0, 2]).astype(int)
            vv = np.round(K[1, 1] * pc[ok, 1] / z[ok] + K[1, 2]).astype(int)
            zin = z[ok]
            inb = (u >= 0) & (u < W) & (vv >= 0) & (vv < H)
            u, vv, zin = u[inb], vv[inb], zin[inb]
            d = depth[vv, u]
            ids = inst[vv, u][np.isfinite(d) & (d > 0) & (np.abs(d - zin) < 0.01)]
            seen[g, v] = len(ids)
            rows.append((g, v, ids[ids >= 0]))
    hits = np.zeros((G, V, len(det_labels)), dtype=np.int64)
    for g, v, ids in rows:
        hits[g, v] += np.bincount(ids, minlength=len(det_labels))
    return DetectionCoverage(seen=seen, hits=hits), det_labels


def _merge_by_detections(groups: list[tuple[str, np.ndarray]], means: np.ndarray, frames) -> list[tuple[str, np.ndarray]]:
    """Merge groups that one 2D detection covers in some frame, and label the result by the
    frames' votes (``fgs_core.geometry.coverage.merge_agreeing_groups``: a frame's dominant detection
    covers a fifth of the group's Gaussians it sees, of at least 10). One view's wrong label
    can claim a patch of an object that only that view sees well (part of an apple as a 'cup');
    in that view the same detection covers the rest of the apple. Groups of one label are
    merged the same way: views that disagree by a calibration error of a centimetre or so leave
    an object in pieces further apart than the linking distance (a tray's rim beside its bed),
    and each view's mask still covers them all. An apple in a bowl has its own mask in every
    view, so distinct objects stay apart unless a detector draws one mask over both. A view
    that covers the two groups with two different detections keeps them apart, whatever
    another view draws: a cutter lying against a box is covered by the box's mask in a view
    that missed the cutter and whose box mask spills over its edge, and by its own mask in the
    others."""
    from fgs_core.geometry.coverage import merge_agreeing_groups

    coverage, det_labels = _detection_coverage(groups, means, frames)
    merged = merge_agreeing_groups(coverage, [len(ind) for _, ind in groups], [lab for lab, _ in groups], det_labels, min_share=0.2, min_seen=10)
    return [(lab, np.concatenate([groups[g][1] for g in members])) for lab, members in merged]


def extract_objects(model: GaussianModel, workspace: Bounds, table_height: float, label_threshold: float = 0.5,
                    cluster_radius: float = 0.012, min_cluster_size: int = 30, min_opacity: float = 0.1, frames=None):
    """Split the field into objects and background: returns (objects, background indices).
    ``frames`` (the observation's ``RGBDFrame``s, optional): their detections merge groups of
    different labels that one detection covers (``_merge_by_detections``)."""
    means = np.asarray(model.means, dtype=float)
    op = model.opacities
    n = len(means)
    lo, hi = np.asarray(workspace.lower, float), np.asarray(workspace.upper, float)
    in_xy = np.all((means[:, :2] >= lo[:2]) & (means[:, :2] <= hi[:2]), axis=1)
    inside = in_xy & (means[:, 2] > table_height + 0.003) & (means[:, 2] <= hi[2])
    scores = model.label_scores()
    vocab = list(model.vocabulary)
    if scores.shape[1] > 0:
        best = scores.argmax(axis=1)
        assigned = (scores.max(axis=1) > label_threshold) & inside & (op > min_opacity)
    else:  # no semantics: everything standing on the table, one label
        best = np.zeros(n, dtype=int)
        assigned = inside & (op > min_opacity) & (means[:, 2] > table_height + 0.01)
        vocab = ["object"]
    groups: list[tuple[str, np.ndarray]] = []
    link: dict[str, float] = {}  # label -> the linking distance of its clusters (m)
    colors = model.colors
    for li, label in enumerate(vocab):
        idx = np.nonzero(assigned & (best == li))[0]
        if len(idx) < min_cluster_size:
            continue
        # link neighbours at least a few Gaussian spacings apart, so that a coarse fit does
        # not break one object into pieces
        from scipy.spatial import cKDTree

        nn = cKDTree(means[idx]).query(means[idx], k=2)[0][:, 1]
        radius = max(cluster_radius, 2.5 * float(np.median(nn)))
        link[label] = radius
        comps = [idx[c] for c in _clusters(means[idx], radius) if len(c) >= min_cluster_size]
        groups += [(label, c) for c in comps]
    # spatial consistency: Gaussians above the table that no label claims (mask edges, parts a
    # detector missed) join the object they touch
    free = np.nonzero(inside & ~assigned & (op > min_opacity) & (means[:, 2] > table_height + 0.005))[0]
    if groups and len(free):
        from scipy.spatial import cKDTree

        owner = np.concatenate([np.full(len(c), g) for g, (_, c) in enumerate(groups)])
        pts = np.concatenate([c for _, c in groups])
        dist, near = cKDTree(means[pts]).query(means[free], distance_upper_bound=cluster_radius)
        hit = np.isfinite(dist)
        for g in range(len(groups)):
            extra = free[hit][owner[near[hit]] == g]
            if len(extra):
                groups[g] = (groups[g][0], np.concatenate([groups[g][1], extra]))
    # a container's floor (a box's base, a tray's bed) can lie within the depth noise of the
    # table plane, below the height cut above: the low Gaussians of its label inside its
    # footprint with nothing of it above them join it (the table seen through a tape roll's
    # hole has the table's features, not the roll's)
    low = np.nonzero(in_xy & (means[:, 2] > table_height - 0.01) & (means[:, 2] <= table_height + 0.003) & (op > min_opacity))[0]
    low_label = best[low] if scores.shape[1] > 0 else np.zeros(len(low), dtype=int)
    low_conf = scores[low].max(axis=1) > label_threshold if scores.shape[1] > 0 else np.ones(len(low), dtype=bool)
    for g, (label, ind) in enumerate(groups):
        if len(low) == 0:
            break
        floor = _open_floor(means[ind], means[low]) & low_conf & (low_label == vocab.index(label))
        if floor.any():
            groups[g] = (label, np.concatenate([ind, low[floor]]))
            low, low_label, low_conf = low[~floor], low_label[~floor], low_conf[~floor]
    groups = _merge_touching(groups, means, link)
    if frames and scores.shape[1] > 0:
        groups = _merge_by_detections(groups, means, frames)
    objects: list[SceneObject] = []
    used = np.zeros(n, dtype=bool)
    count: dict[str, int] = {}
    # unnamed objects get distinct labels (two pieces of one detection; no semantics at all)
    renamed = distinct_unnamed([g[0] for g in groups], [len(g[1]) for g in groups])
    was = {k: g[0] for k, g in enumerate(groups) if g[0] != renamed[k]}
    groups = [(new, ind) for new, (_, ind) in zip(renamed, groups)]
    for gi, (label, ind) in enumerate(groups):
        k = count.get(label, 0)
        count[label] = k + 1
        ind = np.sort(ind)
        used[ind] = True
        ls: dict[str, float] = {}
        if scores.shape[1] > 0:
            mean_scores = np.clip(scores[ind].mean(axis=0), 0.0, 1.0)
            order = np.argsort(-mean_scores)
            ls = {vocab[j]: float(mean_scores[j]) for j in order}
            if gi in was and was[gi] in ls:  # a renamed unnamed piece scores under its own label
                ls[label] = ls.pop(was[gi])
        est = estimate_supports(means[ind], table_height)  # the core's one rule, as for the point cloud
        objects.append(
            SceneObject(
                id=label if is_unnamed(label) else f"{label.replace(' ', '_')}_{k}", label=label, points=means[ind].copy(), colors=colors[ind].copy(),
                indices=ind, label_scores=ls, supports=est.supports, support_evidence=est.evidence,
            )
        )
    return objects, np.nonzero(~used)[0]


# --------------------------------------------------------------------------- the scene


def _rigid(T) -> np.ndarray:
    T = np.asarray(T, dtype=float)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise ValueError(f"transform must be a finite 4x4 matrix, got shape {T.shape}")
    R = T[:3, :3]
    if np.abs(R.T @ R - np.eye(3)).max() > 1e-4 or np.linalg.det(R) < 0:
        raise ValueError("transform must be rigid: its rotation part is not orthonormal")
    return T


def _move_support(s: SupportSurface, T: np.ndarray) -> SupportSurface:
    pts = np.column_stack([s.polygon, np.full(len(s.polygon), s.height)]) @ T[:3, :3].T + T[:3, 3]
    return SupportSurface(polygon=pts[:, :2], height=float(pts[:, 2].mean()), wall_height=s.wall_height, kind=s.kind)


class GaussianScene(Scene):
    """A scene backed by a ``GaussianModel``: objects index its Gaussians."""

    representation = "gaussian"

    def __init__(self, model: GaussianModel, objects: Sequence[SceneObject], background: SceneObject | None,
                 workspace: Bounds, table_height: float = 0.0, backend: str = "cpu", text_encoder: str | None = None,
                 background_color: Sequence[float] = (0.0, 0.0, 0.0), ply_normals: bool = False,
                 forecast_rim_m: float = 0.0, forecast_fill: bool = False) -> None:
        super().__init__(objects, background, workspace, table_height)
        self.model = model
        self.forecast_rim_m = float(forecast_rim_m)
        self.forecast_fill = bool(forecast_fill)
        self._vacate: dict[str, tuple] = {}  # object id -> (rim indices, fill rows): fgs_gaussian.vacate
        self.backend = backend
        self.text_encoder = text_encoder
        self.background_color = tuple(float(c) for c in background_color)
        self.ply_normals = bool(ply_normals)

    @classmethod
    def from_model(cls, model: GaussianModel, workspace: Bounds, table_height: float = 0.0, label_threshold: float = 0.5,
                   cluster_radius: float = 0.012, min_cluster_size: int = 30, frames=None, **kwargs) -> "GaussianScene":
        objects, bg = extract_objects(model, workspace, table_height, label_threshold, cluster_radius, min_cluster_size,
                                      frames=frames)
        background = SceneObject(id="background", label="background", points=np.asarray(model.means)[bg].astype(float),
                                 colors=model.colors[bg], indices=bg)
        return cls(model, objects, background, workspace, table_height, **kwargs)

    # -- semantics
    def _encoder(self) -> str | None:
        """The text encoder whose embeddings match the vocabulary's (checked on one label)."""
        if self.text_encoder is not None:
            return self.text_encoder
        m = self.model
        if not m.vocabulary or m.text_embeddings is None or np.asarray(m.text_embeddings).shape[1] != 384:
            return None
        from fgs_core.text import embed_texts

        ref = np.asarray(m.text_embeddings[0], dtype=float)
        for enc in ("hash", "minilm"):
            try:
                e = embed_texts([m.vocabulary[0]], encoder=enc)[0]
            except Exception:  # encoder not registered, or its model not installed
                continue
            if float(np.dot(e, ref)) > 0.98 * np.linalg.norm(ref):
                self.text_encoder = enc
                return enc
        return None

    def query(self, text: str) -> dict[str, float]:
        """Object id -> similarity in [0,1]: the best of the label match of the base class and
        the mean over the object's Gaussians of (feature . embedding of ``text``)."""
        out = super().query(text)
        m = self.model
        enc = self._encoder()
        if enc is None or m.features is None or m.feature_basis is None:
            return out
        from fgs_core.text import embed_texts

        e = embed_texts([text], encoder=enc)[0]
        basis = np.asarray(m.feature_basis)
        if basis.shape[1] != len(e):  # features of another space (one-hot labels of the detections): labels decide
            return out
        q = basis @ e
        for o in self.objects:
            s = float(np.clip(np.asarray(m.features)[o.indices].mean(axis=0) @ q, 0.0, 1.0))
            out[o.id] = max(out.get(o.id, 0.0), s)
        return out

    # -- editing
    def vacated(self, object_id: str) -> tuple[np.ndarray, dict | None]:
        """What moving ``object_id`` takes along and leaves filled (``fgs_gaussian.vacate``):
        its rim's Gaussian indices (``forecast_rim_m``; empty at 0) and the rows that cover its
        footprint (None without ``forecast_fill`` or a surface around it). Computed once."""
        hit = self._vacate.get(object_id)
        if hit is None:
            from fgs_gaussian.vacate import fill_rows, rim_indices

            obj = self.object(object_id)
            idx = np.asarray(obj.indices, dtype=np.int64)
            taken = np.zeros(len(self.model), dtype=bool)
            for o in self.objects:
                taken[np.asarray(o.indices, dtype=np.int64)] = True
            rim = rim_indices(self.model, idx, np.flatnonzero(~taken), self.table_height, self.forecast_rim_m)
            fill = fill_rows(self.model, np.union1d(idx, rim), self.table_height, np.flatnonzero(~taken)) if self.forecast_fill else None
            hit = self._vacate[object_id] = (rim, fill)
        return hit

    def transform(self, object_id: str, T) -> "GaussianScene":
        """A new scene with object ``object_id``'s Gaussians moved by the world-frame rigid
        transform T, its rim with it and its old footprint covered by the surface around it
        (``vacated``; they are the new scene's last Gaussians); this scene is not modified. The
        object's points, colours and indices are its own (the rim is drawn, not part of its
        geometry: scorers and planners see the object as detected)."""
        from scipy.spatial.transform import Rotation

        T = _rigid(T)
        obj = self.object(object_id)
        R, t = T[:3, :3], T[:3, 3]
        rim, fill = self.vacated(object_id)
        model = self.model.copy()
        if fill is not None:
            from fgs_gaussian.vacate import append_rows

            model = append_rows(model, fill)
        idx = np.union1d(np.asarray(obj.indices, dtype=np.int64), rim)
        model.means[idx] = (np.asarray(model.means[idx], dtype=float) @ R.T + t).astype(model.means.dtype)
        q = np.asarray(model.quats[idx], dtype=float)
        rq = Rotation.from_matrix(R) * Rotation.from_quat(q[:, [1, 2, 3, 0]])  # scipy: (x, y, z, w)
        model.quats[idx] = rq.as_quat()[:, [3, 0, 1, 2]].astype(model.quats.dtype)
        if model.sh_degree > 0:  # the view-dependent colour turns with the object
            from fgs_gaussian.sh import rotate_rest

            model.f_rest[idx] = rotate_rest(model.f_rest[idx], R)
        if all(k in model.extra for k in ("nx", "ny", "nz")) and all(model.extra[k].dtype.kind == "f" for k in ("nx", "ny", "nz")):
            nrm = np.stack([model.extra[k][idx] for k in ("nx", "ny", "nz")], axis=1).astype(float) @ R.T
            for j, k in enumerate(("nx", "ny", "nz")):
                model.extra[k][idx] = nrm[:, j]
        objects = []
        for o in self.objects:
            if o.id == object_id:
                # the object's own geometry moves (a scene's contract: only its points, moved by T);
                # the rim moved in the model and stays unassigned, found again below its new pose
                pts, cols, ind = np.asarray(o.points), np.array(o.colors, copy=True), np.array(o.indices, copy=True)
                o = SceneObject(id=o.id, label=o.label, points=pts @ R.T + t, colors=cols,
                                indices=ind, label_scores=dict(o.label_scores),
                                supports=tuple(_move_support(s, T) for s in o.supports), support_evidence=o.support_evidence)
            objects.append(o)
        return GaussianScene(model, objects, self.background, self.workspace, self.table_height, self.backend,
                             self.text_encoder, self.background_color, self.ply_normals, self.forecast_rim_m, self.forecast_fill)

    # -- output
    def render(self, camera: CameraInfo) -> Rendering:
        """RGB (uint8; each Gaussian's colour from its spherical harmonics at the direction from
        the camera centre, ``GaussianModel.view_colors``), depth (metres along the optical axis,
        0 where the accumulated opacity is under 0.5) and instance ids (index into
        ``object_ids``, -1 for background)."""
        import torch

        from fgs_gaussian.rasterizer import PinholeView

        m = self.model
        n, K = len(m), len(self.objects)
        vals = np.zeros((n, 3 + K), dtype=np.float32)
        vals[:, :3] = m.view_colors(np.asarray(camera.T_world_cam, dtype=float)[:3, 3])
        for k, o in enumerate(self.objects):
            vals[np.asarray(o.indices), 3 + k] = 1.0
        args = [torch.from_numpy(np.ascontiguousarray(a, dtype=np.float32)) for a in (m.means, m.quats, m.scales, m.opacities, vals)]
        args[1] = torch.nn.functional.normalize(args[1], dim=-1)
        from fgs_gaussian._fpu import flushed_denormals

        with _render_lock, torch.no_grad(), flushed_denormals():
            v, d, a = (t.numpy().copy() for t in _rasterizer(self.backend).render(*args, PinholeView.from_camera(camera), slot="render"))
        if m.environment is not None:  # far surfaces without depth (fgs_gaussian.environment)
            bg = m.environment.render(camera)
        else:
            bg = np.asarray(self.background_color, dtype=np.float32)
        rgb = np.clip(v[..., :3] + (1.0 - a)[..., None] * bg, 0.0, 1.0)
        depth = np.where(a > 0.5, d / np.maximum(a, 1e-6), 0.0).astype(np.float32)
        inst = np.full(a.shape, -1, dtype=np.int32)
        if K:
            w = v[..., 3:]
            best = w.argmax(axis=-1)
            wb = np.take_along_axis(w, best[..., None], axis=-1)[..., 0]
            inst = np.where((wb > a - w.sum(-1)) & (wb > 0.25), best, -1).astype(np.int32)
        return Rendering(rgb=(rgb * 255.0 + 0.5).astype(np.uint8), depth=depth, instance=inst,
                         object_ids=tuple(o.id for o in self.objects))

    def export(self, path: str, normals: bool | None = None) -> None:
        """Write the Gaussians in the standard 3DGS PLY layout (``fgs_gaussian.ply.save``): the
        model's SH degree, the extra properties of a file it was read from, and ``nx ny nz``
        only when the file had them or ``normals`` (default: the scene's ``ply_normals``)."""
        from fgs_gaussian.ply import save

        save(path, self.model, normals=self.ply_normals if normals is None else bool(normals))

    def to_json(self) -> dict:
        out = super().to_json()
        out["num_gaussians"] = int(len(self.model))
        out["fit"] = {k: v for k, v in self.model.info.items() if isinstance(v, (int, float, str, bool, list))}
        return out
