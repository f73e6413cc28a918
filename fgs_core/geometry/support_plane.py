"""The support surface of a scene found in its depth, not assumed: several planes extracted by
RANSAC in turn, each split into connected patches, and the patch that holds the objects chosen.

A candidate patch is scored by the clusters of points standing on it: connected columns of
points above it (on the camera's side) no taller than ``object_max_m`` and no wider than
``object_max_extent_m`` whose footprint lies inside the patch's extent (its inlier cells with
their holes, the objects' shadows, filled). The floor under a table holds the table's legs and
the furniture (too tall, too wide, or outside its visible extent), the table holds the objects.
A patch's score is the area those clusters cover, in units of 10 cm x 10 cm (touching objects
come out as one cluster, so their area, not their count, is the evidence). A patch is rejected when it is not horizontal (world frame: its normal more than
``max_tilt_deg`` from +z; camera frame, no gravity: not parallel, within ``parallel_deg``, to the
family of parallel planes that holds the most objects), when it faces away from the camera, or
when it lies above the camera. The height prior (a table height the caller believes) only
breaks ties. Two patches scoring within ``ambiguity_ratio`` of each other are ``ambiguous``.

The chosen plane's extent is the convex hull of its inliers; points whose footprint lies
outside it (beyond the table's edge) are not on the table.

Numpy and scipy only. Every caller (the geometric detector, the one-camera table fallback of
``fgs calibrate``) passes through ``choose_support_plane``, so its checks of bad input (no plane
that could be the table, depth in the wrong unit, a pose that puts the table above the camera)
hold everywhere; each raises ``SupportPlaneError`` with one line that says what to do.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from fgs_core.errors import ObservationError
from fgs_core.geometry.grouping import merge_pairs
from fgs_core.geometry.polygons import convex_hull_2d

__all__ = ["SupportPlaneOptions", "SupportPlaneError", "PlaneCandidate", "SupportPlane", "extract_planes", "choose_support_plane",
           "outside_polygon", "check_scene_below_camera", "fit_plane_trimmed", "refine_plane", "same_surface"]


@dataclass
class SupportPlaneOptions:
    """How the support plane is found and chosen. Lengths in metres, angles in degrees.

    RANSAC: ``max_planes`` planes are extracted in turn from at most ``sample_points`` points
    (``iterations`` hypotheses each, inliers within ``inlier_m``); a plane or patch with fewer
    than ``min_plane_share`` of the sampled points (and ``min_plane_points``) is not a candidate.
    Each plane's inliers are split into connected patches on a grid of ``cell_m``.

    Objects: a cluster stands on a patch when its points lie ``object_min_m`` to
    ``object_max_m`` above it, it is at most ``object_max_extent_m`` across, holds at least
    ``min_cluster_points`` points and at least ``inside_share`` of its cells lie inside the patch's
    filled extent. Its score is the clusters' area over ``OBJECT_UNIT_M2`` (0.01 m^2).

    Choice: ``max_tilt_deg`` is the most a horizontal plane's normal may lean from +z (world
    frame; it also covers a camera whose reported pose is off by that much); without gravity
    (camera frame) planes within ``parallel_deg`` of each other are one family. A height prior
    adds at most ``prior_weight`` (half of 10 cm x 10 cm of objects) to a score, falling off with
    ``prior_sigma_m``. The best two are ``ambiguous`` when the second scores at least
    ``ambiguity_ratio`` of the best. A patch of less than ``min_table_area_m2`` (a box's top,
    a sliver of table at a view's edge) is not the table. The camera must be ``min_camera_distance_m`` to
    ``max_camera_distance_m`` from the chosen plane: outside that the depth's unit is wrong.
    """

    inlier_m: float = 0.006
    iterations: int = 120
    max_planes: int = 6
    sample_points: int = 30000
    min_plane_share: float = 0.02
    min_plane_points: int = 150
    cell_m: float = 0.02
    object_min_m: float = 0.015
    object_max_m: float = 0.4
    object_max_extent_m: float = 1.0
    min_cluster_points: int = 20
    inside_share: float = 0.7
    max_tilt_deg: float = 15.0
    parallel_deg: float = 5.0
    prior_weight: float = 0.5
    prior_sigma_m: float = 0.05
    ambiguity_ratio: float = 0.7
    min_table_area_m2: float = 0.05
    min_camera_distance_m: float = 0.1
    max_camera_distance_m: float = 10.0
    seed: int = 0


OBJECT_UNIT_M2 = 0.01  # a score of 1: clusters standing on a plane covering 10 cm x 10 cm


class SupportPlaneError(ObservationError):
    """No plane could be the table (``kind`` "none"), the depth's unit looks wrong ("units"),
    or the pose puts the table above the camera ("above"): one line saying which and what to set."""

    def __init__(self, message: str, kind: str = "none") -> None:
        super().__init__(message)
        self.kind = kind


@dataclass
class PlaneCandidate:
    """One connected patch of one RANSAC plane. ``point``/``normal``: the least-squares plane of
    its inliers, the normal pointing up (world) or towards the camera (camera frame);
    ``height``: the point's z (world) or the camera's distance to the plane (camera frame);
    ``area_m2``: its inlier cells' area; ``objects``: clusters standing on it; ``rejected``: why
    it cannot be the table ('' when it can)."""

    point: np.ndarray
    normal: np.ndarray
    height: float
    inliers: int
    area_m2: float
    extent_m: tuple[float, float]
    tilt_deg: float
    objects: int = 0
    object_area_m2: float = 0.0
    score: float = 0.0
    rejected: str = ""
    index: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64), repr=False)  # inlier indices into the given points

    def describe(self, frame: str = "world") -> str:
        where = f"z {self.height:.3f} m" if frame == "world" else f"{self.height:.3f} m from the camera"
        why = f", rejected: {self.rejected}" if self.rejected else ""
        return (f"plane at {where} ({self.extent_m[0]:.2f} x {self.extent_m[1]:.2f} m, {self.area_m2:.2f} m^2, {self.inliers} points, "
                f"tilt {self.tilt_deg:.1f} deg, {self.objects} clusters of objects on it covering {self.object_area_m2:.3f} m^2, "
                f"score {self.score:.2f}{why})")


@dataclass
class SupportPlane:
    """The chosen plane and every candidate. ``polygon_xy`` (K,2): the convex hull of the
    chosen plane's inliers in world x, y (world frame) or in the plane's own 2-D coordinates
    (``basis`` rows, camera frame). ``ambiguous``: the runner-up scored within
    ``ambiguity_ratio`` of it."""

    chosen: PlaneCandidate
    candidates: list[PlaneCandidate]
    polygon_xy: np.ndarray
    basis: np.ndarray
    ambiguous: bool
    frame: str

    @property
    def point(self) -> np.ndarray:
        return self.chosen.point

    @property
    def normal(self) -> np.ndarray:
        return self.chosen.normal

    @property
    def height(self) -> float:
        return self.chosen.height

    def lines(self) -> list[str]:
        """Why this plane: one line per candidate, the chosen one marked."""
        return [("chosen: " if c is self.chosen else "other:  ") + c.describe(self.frame) for c in self.candidates]


# --------------------------------------------------------------------------- RANSAC


def _refit(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    c = points.mean(axis=0)
    n = np.linalg.svd(points - c, full_matrices=False)[2][2]
    return c, n


def extract_planes(points: np.ndarray, opts: SupportPlaneOptions, rng: np.random.Generator) -> list[tuple[np.ndarray, np.ndarray, np.ndarray, float]]:
    """Up to ``opts.max_planes`` planes, largest first: (point, unit normal, inlier indices into
    ``points``, inlier distance), each plane's inliers removed before the next is searched. The
    inlier distance is ``inlier_m`` widened to 2.5 sigma of the plane's own noise (at most four
    times ``inlier_m``), so a far, noisy floor comes out as one plane, not as slabs."""
    n_all = len(points)
    remaining = np.arange(n_all)
    min_pts = max(opts.min_plane_points, int(opts.min_plane_share * n_all))
    out = []
    for _ in range(opts.max_planes):
        if len(remaining) < max(min_pts, 3):
            break
        Q = points[remaining]
        # hypotheses from three points each, all scored at once on a subset of the points
        S = Q[rng.choice(len(Q), min(len(Q), 4000), replace=False)]
        tri = Q[rng.integers(0, len(Q), size=(opts.iterations, 3))]
        nrm = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        ln = np.linalg.norm(nrm, axis=1)
        good = ln > 1e-12
        best, best_n = None, 0
        if good.any():
            nrm = nrm[good] / ln[good, None]
            off = np.einsum("ij,ij->i", nrm, tri[good, 0])
            counts = (np.abs(S @ nrm.T - off[None, :]) < opts.inlier_m).sum(axis=0)
            k = int(counts.argmax())
            best = (tri[good][k, 0], nrm[k])
            best_n = int(np.count_nonzero(np.abs((Q - best[0]) @ best[1]) < opts.inlier_m))
        if best is None or best_n < min_pts:
            break
        inl = np.abs((Q - best[0]) @ best[1]) < opts.inlier_m
        thr = opts.inlier_m
        for _ in range(3):  # least squares on the inliers; the band widened to the plane's own noise (a far floor's)
            c, nrm = _refit(Q[inl])
            r = (Q - c) @ nrm
            band = np.abs(r) < 4.0 * opts.inlier_m
            sigma = 1.4826 * float(np.median(np.abs(r[band]))) if band.any() else 0.0
            thr = float(np.clip(2.5 * sigma, opts.inlier_m, 4.0 * opts.inlier_m))
            inl = np.abs(r) < thr
        out.append((c, nrm, remaining[inl], thr))
        remaining = remaining[~inl]
    return out


# --------------------------------------------------------------------------- the patches and what stands on them


def _basis(normal: np.ndarray) -> np.ndarray:
    """(2,3) orthonormal in-plane axes; for a near-horizontal plane the first is near +x."""
    ref = np.array([1.0, 0.0, 0.0]) if abs(normal[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = ref - (ref @ normal) * normal
    e1 /= np.linalg.norm(e1)
    return np.stack([e1, np.cross(normal, e1)])


def _label(mask: np.ndarray) -> tuple[np.ndarray, int]:
    from scipy import ndimage

    return ndimage.label(mask, structure=np.ones((3, 3), bool))


def _patches(points, centre, normal, inl, thr, opts):
    """Split one plane's inliers into connected patches; for each, measure the clusters standing
    on it. Yields (inlier indices, area, extent, objects)."""
    from scipy import ndimage

    B = _basis(normal)
    uv_in = (points[inl] - centre) @ B.T
    cell = opts.cell_m
    lo = uv_in.min(axis=0) - 3 * cell
    shape = tuple((np.floor((uv_in.max(axis=0) + 3 * cell - lo) / cell).astype(int) + 1).tolist())
    if shape[0] * shape[1] > 4_000_000:  # a plane kilometres wide: depth in the wrong unit; measured by the caller
        cell = float(np.sqrt((shape[0] * shape[1]) / 4_000_000.0)) * cell
        shape = tuple((np.floor((uv_in.max(axis=0) + 3 * cell - lo) / cell).astype(int) + 1).tolist())
    ij_in = np.floor((uv_in - lo) / cell).astype(int)
    occ = np.zeros(shape, bool)
    occ[ij_in[:, 0], ij_in[:, 1]] = True
    lab, k = _label(ndimage.binary_closing(occ, iterations=1) | occ)
    # what stands above the plane, on its upper side
    h = (points - centre) @ normal
    up = (h > max(opts.object_min_m, 1.5 * thr)) & (h < 3.0)
    uv = (points[up] - centre) @ B.T
    ij = np.floor((uv - lo) / cell).astype(int)
    ok = np.all((ij >= 0) & (ij < np.array(shape)), axis=1)
    ij, hu = ij[ok], h[up][ok]
    top = np.zeros(shape)
    cnt = np.zeros(shape, np.int64)
    np.maximum.at(top, (ij[:, 0], ij[:, 1]), hu)
    np.add.at(cnt, (ij[:, 0], ij[:, 1]), 1)
    # object cells: points standing up to object_max_m and nothing above that (not under a
    # table top, not the foot of a cabinet, a chair, the arm)
    clab, ck = _label((cnt > 0) & (top <= opts.object_max_m))
    objs = []
    if ck:
        idx = np.arange(1, ck + 1)
        npts = ndimage.sum(cnt, clab, idx)
        slices = ndimage.find_objects(clab)
        for q in range(ck):
            sl = slices[q]
            ext = max(sl[0].stop - sl[0].start, sl[1].stop - sl[1].start) * cell
            if ext <= opts.object_max_extent_m and npts[q] >= opts.min_cluster_points:
                objs.append((q + 1, sl))
    # (touching objects make one cluster: their footprint's area, not their count, is the evidence)
    inl_lab = lab[ij_in[:, 0], ij_in[:, 1]]
    sizes = np.bincount(inl_lab, minlength=k + 1)
    min_pts = max(opts.min_plane_points, int(opts.min_plane_share * len(points)))
    boxes = ndimage.find_objects(lab)
    for p in np.flatnonzero(sizes >= min_pts):
        if p == 0:
            continue
        mine = inl_lab == p
        sl = boxes[p - 1]
        pad = 4
        sl = (slice(max(sl[0].start - pad, 0), sl[0].stop + pad), slice(max(sl[1].start - pad, 0), sl[1].stop + pad))
        region = lab[sl] == p
        filled = ndimage.binary_fill_holes(ndimage.binary_closing(region, iterations=3) | region)
        full = np.zeros(shape, bool)
        full[sl] = filled
        n_obj, obj_cells = 0, 0
        for q, osl in objs:
            cells = clab[osl] == q
            if cells.any() and full[osl][cells].mean() >= opts.inside_share:
                n_obj += 1
                obj_cells += int(cells.sum())
        span = uv_in[mine].max(axis=0) - uv_in[mine].min(axis=0)
        yield inl[mine], float(region.sum() * cell * cell), (float(span[0]), float(span[1])), n_obj, obj_cells * cell * cell


# --------------------------------------------------------------------------- the choice


def _hull(xy: np.ndarray) -> np.ndarray:
    if len(xy) > 20000:
        xy = xy[:: len(xy) // 20000 + 1]
    return convex_hull_2d(xy, degenerate="box", pad=1e-3)


def outside_polygon(xy: np.ndarray, poly: np.ndarray, margin: float) -> np.ndarray:
    """(N,) True for points ``xy`` (N,2) more than ``margin`` outside the convex polygon ``poly``
    (K,2, counter-clockwise)."""
    xy = np.asarray(xy, float).reshape(-1, 2)
    if len(poly) < 3 or not len(xy):
        return np.zeros(len(xy), bool)
    a, b = poly, np.roll(poly, -1, axis=0)
    e = b - a
    ln = np.maximum(np.linalg.norm(e, axis=1), 1e-12)
    # signed distance to each edge's line, positive outside (right of a ccw edge)
    d = ((xy[:, None, 0] - a[None, :, 0]) * e[None, :, 1] - (xy[:, None, 1] - a[None, :, 1]) * e[None, :, 0]) / ln[None, :]
    return d.max(axis=1) > margin


def check_scene_below_camera(points_world: np.ndarray, eye: np.ndarray, camera: str) -> None:
    """Refuse a pose that puts the scene above the camera: most of what a camera looking down at
    a table sees lies below it (world z up)."""
    if len(points_world) < 50:
        return
    above = float(np.mean(points_world[:, 2] > eye[2]))
    if above > 0.8:
        raise SupportPlaneError(
            f"camera {camera!r}: {100 * above:.0f}% of its depth points lie above the camera (z {eye[2]:.3f} m), so its pose puts the "
            "table above the camera; T_world_cam must map camera to world (not world to camera) with the world's z up", "above")


def fit_plane_trimmed(Q: np.ndarray, inlier_m: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Least squares, then again on the points within ``inlier_m`` of it (twice): (point,
    normal, the points kept)."""
    keep = np.ones(len(Q), bool)
    c, n = _refit(Q)
    for _ in range(3):
        keep = np.abs((Q - c) @ n) < inlier_m
        if keep.sum() < 3:
            break
        c, n = _refit(Q[keep])
    return c, n, keep


def refine_plane(points: np.ndarray, point: np.ndarray, normal: np.ndarray, band_m: float = 0.02,
                 inlier_m: float = 0.006) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A plane refitted on all of ``points`` (N,3), not the sample it was found in: the points
    within ``band_m`` of the plane through ``point`` with ``normal``, fitted by trimmed least
    squares (``fit_plane_trimmed``, ``inlier_m``). A RANSAC plane found on a sample can lean by
    a degree, through the table at one end and the tops of objects at the other; the band
    still holds the table there, and the refit finds it. Returns (point, unit normal on the
    side of ``normal``, indices into ``points`` of the points kept)."""
    P = np.asarray(points, float).reshape(-1, 3)
    n0 = np.asarray(normal, float) / np.linalg.norm(normal)
    with np.errstate(invalid="ignore"):
        near = np.flatnonzero(np.abs((P - np.asarray(point, float)) @ n0) < band_m)
    if len(near) < 3:
        return np.asarray(point, float), n0, near
    c, n, keep = fit_plane_trimmed(P[near], inlier_m)
    return c, (n if n @ n0 >= 0 else -n), near[keep]


def same_surface(a_point, a_normal, b_point, b_normal, opts: SupportPlaneOptions) -> bool:
    """Whether two planes are one surface: parallel within ``parallel_deg`` / 2 and each point
    within two ``inlier_m`` of the other's plane (what ``_merge_coplanar`` joins)."""
    a_n, b_n = np.asarray(a_normal, float), np.asarray(b_normal, float)
    ang = float(np.degrees(np.arccos(np.clip(abs(a_n @ b_n), -1, 1))))
    d = np.asarray(b_point, float) - np.asarray(a_point, float)
    return ang <= opts.parallel_deg / 2 and abs(d @ a_n) <= 2 * opts.inlier_m and abs(d @ b_n) <= 2 * opts.inlier_m


def _merge_coplanar(P, cands, opts, world, up, origin) -> list[PlaneCandidate]:
    """One candidate for the pieces of one surface that RANSAC took apart (a table whose first
    plane came out a little tilted and left a strip): parallel within ``parallel_deg`` / 2 and
    each centroid within two inlier distances of the other's plane. Inliers joined and refitted,
    areas and objects summed."""
    def join(a: PlaneCandidate, b: PlaneCandidate) -> PlaneCandidate | None:
        if not same_surface(a.point, a.normal, b.point, b.normal, opts):
            return None
        idx = np.concatenate([a.index, b.index])
        c, n, keep = fit_plane_trimmed(P[idx], opts.inlier_m)
        n = n if n @ a.normal >= 0 else -n
        idx = idx[keep]
        tilt = float(np.degrees(np.arccos(np.clip(n @ np.asarray(up, float), -1, 1)))) if world else 0.0
        return PlaneCandidate(point=c, normal=n, height=float(c[2]) if world else float(abs(n @ (c - origin))),
                              inliers=len(idx), area_m2=a.area_m2 + b.area_m2,
                              extent_m=(max(a.extent_m[0], b.extent_m[0]), max(a.extent_m[1], b.extent_m[1])),
                              tilt_deg=tilt, objects=a.objects + b.objects, object_area_m2=a.object_area_m2 + b.object_area_m2,
                              index=idx)

    return merge_pairs(cands, join)


def _reject_object_tops(P: np.ndarray, cands: list[PlaneCandidate], opts: SupportPlaneOptions) -> None:
    """A plane up to ``object_max_m`` above a parallel candidate, its points mostly (60 %)
    within that one's hull, is the tops of objects standing on it (boxes, books, tins of one
    height), not a table."""
    from scipy.spatial import Delaunay, QhullError

    live = [c for c in cands if not c.rejected]
    for a in live:
        for b in live:
            if a is b or b.rejected:
                continue
            if np.degrees(np.arccos(np.clip(abs(a.normal @ b.normal), -1, 1))) > opts.parallel_deg:
                continue
            d = float((a.point - b.point) @ b.normal)
            if not opts.object_min_m < d <= opts.object_max_m:
                continue
            B = _basis(b.normal)
            ub = (P[b.index] - b.point) @ B.T
            ua = (P[a.index] - b.point) @ B.T
            try:
                tri = Delaunay(ub[:: max(1, len(ub) // 3000)])
            except (QhullError, ValueError):
                continue
            if float(np.mean(tri.find_simplex(ua[:: max(1, len(ua) // 3000)]) >= 0)) >= 0.6:
                a.rejected = f"{100 * d:.0f} cm above the plane of {b.inliers} points and within it: the tops of objects standing on it"
                break


def _parallel_family(cands: list[PlaneCandidate], opts: SupportPlaneOptions, what: str) -> np.ndarray | None:
    """Reject the candidates not parallel (within ``parallel_deg``) to the family of parallel
    planes that holds the most objects (then has the most members, then points): in one view
    the table and the floor share a pose error, a chair's back or a tilted board does not.
    Returns the family's normal (its largest member's)."""
    if not cands:
        return None

    def angle(a: PlaneCandidate, b: PlaneCandidate) -> float:
        return float(np.degrees(np.arccos(np.clip(abs(a.normal @ b.normal), -1, 1))))

    families = [[b for b in cands if angle(a, b) <= opts.parallel_deg] for a in cands]
    best = max(families, key=lambda f: (round(sum(b.object_area_m2 for b in f), 3), len(f), sum(b.inliers for b in f)))
    ref = max(best, key=lambda b: b.inliers)
    for cd in cands:
        if not any(cd is b for b in best):
            cd.rejected = f"not parallel to {what} ({angle(cd, ref):.0f} deg off)"
    return ref.normal


def choose_support_plane(points: np.ndarray, opts: SupportPlaneOptions | None = None, *, up: np.ndarray | None = None,
                         eye: np.ndarray | None = None, prior_height: float | None = None, camera: str = "",
                         depth_hint: str = "depth_scale") -> SupportPlane:
    """Find the plane that holds the objects among ``points`` (N,3).

    World frame: give ``up`` (the world's up, +z) and ``eye`` (the camera's position; its side
    of the plane is checked), optionally ``prior_height`` (the table's z believed: a weak prior).
    Camera frame (no gravity): leave ``up`` out; the camera is the origin. ``camera`` names the
    view in errors, ``depth_hint`` says which setting scales its depth. Raises
    ``SupportPlaneError``: no candidate could be the table (the candidates listed), the plane is
    implausibly near or far (depth units), or it lies above the camera."""
    opts = opts or SupportPlaneOptions()
    rng = np.random.default_rng(opts.seed)
    who = f"camera {camera!r}: " if camera else ""
    P = np.asarray(points, float).reshape(-1, 3)
    keep = np.flatnonzero(np.all(np.isfinite(P), axis=1))
    if len(keep) > opts.sample_points:
        keep = np.sort(rng.choice(keep, opts.sample_points, replace=False))
    P = P[keep]
    if len(P) < max(opts.min_plane_points, 3):
        raise SupportPlaneError(f"{who}only {len(P)} depth points to find the table in; the table must be in view with valid depth")
    world = up is not None
    origin = np.zeros(3) if eye is None else np.asarray(eye, float)
    if not world:
        # the scale of the scene: a table seen from 0.8 mm or 800 m is a unit error, whatever plane it is
        med = float(np.median(np.linalg.norm(P, axis=1)))
        if not opts.min_camera_distance_m <= med <= 3 * opts.max_camera_distance_m:
            raise SupportPlaneError(_units(who, med, depth_hint), "units")
    cands: list[PlaneCandidate] = []
    for c, n, inl, thr in extract_planes(P, opts, rng):
        if world:
            n = n if n @ np.asarray(up, float) >= 0 else -n
            tilt = float(np.degrees(np.arccos(np.clip(n @ np.asarray(up, float), -1, 1))))
        else:
            n = n if n @ (origin - c) >= 0 else -n  # towards the camera
            tilt = 0.0
        for idx, area, ext, n_obj, obj_area in _patches(P, c, n, inl, thr, opts):
            if len(idx) < max(opts.min_plane_points, int(opts.min_plane_share * len(P))):
                continue
            pc, pn, keep_p = fit_plane_trimmed(P[idx], opts.inlier_m)
            idx = idx[keep_p]
            pn = pn if pn @ n >= 0 else -pn
            if world:
                tilt = float(np.degrees(np.arccos(np.clip(pn @ np.asarray(up, float), -1, 1))))
            height = float(pc[2]) if world else float(abs(pn @ pc))
            cands.append(PlaneCandidate(point=pc, normal=pn, height=height, inliers=len(idx), area_m2=area, extent_m=ext,
                                        tilt_deg=tilt, objects=n_obj, object_area_m2=obj_area, index=idx))
    if not cands:
        raise SupportPlaneError(f"{who}found no plane in {len(P)} depth points: the table must be in view with valid depth")
    cands = _merge_coplanar(P, cands, opts, world, up, origin)
    # rejections
    if world:
        for cd in cands:
            if cd.tilt_deg > opts.max_tilt_deg:
                cd.rejected = f"tilted {cd.tilt_deg:.0f} deg from horizontal (max_tilt_deg {opts.max_tilt_deg:g})"
            elif eye is not None and (origin - cd.point) @ cd.normal <= 0:
                cd.rejected = "above the camera"
        _parallel_family([c for c in cands if not c.rejected], opts, "the horizontal planes that hold the objects")
    else:
        # no gravity: the family of parallel planes that holds the most objects (then the most points) is horizontal
        ref = _parallel_family(cands, opts, "the planes that hold the objects")
        for cd in cands:
            cd.tilt_deg = float(np.degrees(np.arccos(np.clip(abs(cd.normal @ ref), -1, 1))))
    _reject_object_tops(P, cands, opts)
    for cd in cands:
        if not cd.rejected and cd.area_m2 < opts.min_table_area_m2:
            cd.rejected = f"{cd.area_m2:.3f} m^2, smaller than a table (min_table_area_m2 {opts.min_table_area_m2:g})"
    for cd in cands:
        cd.score = cd.object_area_m2 / OBJECT_UNIT_M2
        if prior_height is not None:
            cd.score += opts.prior_weight * float(np.exp(-0.5 * ((cd.height - prior_height) / opts.prior_sigma_m) ** 2))
    ok = sorted([c for c in cands if not c.rejected], key=lambda c: (-c.score, -c.inliers))
    cands.sort(key=lambda c: (bool(c.rejected), -c.score, -c.inliers))
    if not ok:
        if world and eye is not None and all(c.rejected == "above the camera" for c in cands if c.tilt_deg <= opts.max_tilt_deg) \
                and any(c.tilt_deg <= opts.max_tilt_deg for c in cands):
            raise SupportPlaneError(
                f"{who}every horizontal plane in view lies above the camera (z {origin[2]:.3f} m), so its pose puts the table above the "
                "camera; T_world_cam must map camera to world (not world to camera) with the world's z up", "above")
        raise SupportPlaneError(f"{who}no plane could be the table; candidates: " + "; ".join(c.describe("world" if world else "camera") for c in cands[:6]))
    chosen = ok[0]
    ambiguous = len(ok) > 1 and (ok[1].score >= opts.ambiguity_ratio * chosen.score if chosen.score > 0 else True)
    dist = abs(float((origin - chosen.point) @ chosen.normal))
    if not opts.min_camera_distance_m <= dist <= opts.max_camera_distance_m:
        raise SupportPlaneError(_units(who, dist, depth_hint, plane=True), "units")
    if world:
        poly = _hull(P[chosen.index, :2])
        basis = np.eye(3)[:2]
    else:
        basis = _basis(chosen.normal)
        poly = _hull((P[chosen.index] - chosen.point) @ basis.T)
    for cd in cands:
        cd.index = keep[cd.index]  # into the points given
    return SupportPlane(chosen=chosen, candidates=cands, polygon_xy=poly, basis=basis, ambiguous=bool(ambiguous),
                        frame="world" if world else "camera")


def _units(who: str, dist: float, hint: str, plane: bool = False) -> str:
    what = "the table plane found is" if plane else "the depth points are (median)"
    if dist < 1.0:
        size = f"{dist * 1000:.2g} mm"
        fix = "too small by about 1000: metres per unit 0.001 for millimetre depth"
    else:
        size = f"{dist:.4g} m"
        fix = "too large by about 1000 (millimetres read as metres?): metres per unit 0.001 for millimetre depth"
    return f"{who}{what} {size} from the camera: the depth's unit looks wrong; set {hint} (metres per depth unit) right, {fix}"
