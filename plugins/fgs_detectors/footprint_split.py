"""Split an instance that colour could not part, by its shape seen from above: objects side by
side, on one another, or stacked (two yellow objects, a block on a book, a can on a tin).

Three cuts, each on one instance's points (metres, world frame, z up; numpy and scipy only):

- ``height_parts``: the instance's height map (the highest point over each ``cell``; gaps of
  a cell closed) is cut at its steps, where neighbouring cells' tops differ by more than
  ``step``. A region whose tops still fall into two levels (joined through an edge where each
  neighbour differs by less than a step: a tin 1.5 cm taller than the book against it) is cut
  between them, unless the lower level lies within the upper one's hull (a container's floor
  and rim, joined by a sloping wall) or neither side is wide. A region is an object's top only
  when a disc of ``min_radius`` fits inside it, its holes filled (a mug's rim around its unseen
  inside); narrow regions (a lying can's steep edge, a handle) join the wide region nearest to
  each of their cells, and a ledge (a tin's rim around the can on it, partly hidden by the
  can) joins, whole, the higher region it borders most. What one object has stays together: parts that meet mostly without a step, parts
  whose tops lie within a step of each other (unless one lies within the other's footprint:
  a block in a basket), a lower part within a higher one's convex hull (a container's floor),
  and a part with no step along its border (cut off by a hole in the depth). A part that
  stands on a lower one (a block on a book) stays apart. Each point goes to the part of its
  cell, so the cut runs down through the column.
- ``waist_parts``: two objects of one height side by side have a neck in their footprint.
- ``stack_parts``: a stack of about one footprint narrows at one height; it is cut
  horizontally there.

And one hand-over between two instances: ``coplanar_strip``, a strip of one instance that
continues another's flat top at its height (a book's red spine that colour gave to the red
apple against it) goes to the other.
"""

from __future__ import annotations

import numpy as np

from fgs_core.geometry.polygons import share_within_hull

__all__ = ["coplanar_strip", "height_parts", "stack_parts", "waist_parts"]


def height_parts(points: np.ndarray, cell: float, step: float, min_radius: float, inside_share: float = 0.6, smooth_share: float = 0.3,
                 min_step_cells: int = 5, levels: bool = True, views: np.ndarray | None = None) -> np.ndarray:
    """(N,) part index per (N,3) world point of one instance (0, 1, ...; all 0 when the height
    map has no step between wide regions). See the module doc for ``cell``, ``step`` and
    ``min_radius`` (metres); ``inside_share`` of a lower region's cells within a higher
    region's hull make it that region's inside; two parts whose shared border is at least
    ``smooth_share`` without a step are one, and a part with fewer than ``min_step_cells``
    cell pairs of step along its border with the others joins the nearest. With ``levels``, a
    region whose tops fall into two levels is cut between them first (``_split_levels``);
    ``views`` (N,), the view each point came from, lets that cut check that each view sees the
    two levels (not a miscalibrated rig's views, each seeing one top at its own height)."""
    from scipy import ndimage

    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    out = np.zeros(len(pts), np.int64)
    if len(pts) < 50:
        return out
    ij, shape = _grid_cells(pts[:, :2], cell)
    top = np.full(shape, -np.inf)
    np.maximum.at(top, (ij[:, 0], ij[:, 1]), pts[:, 2])
    seen = np.isfinite(top)
    # a gap of one cell closed, at the highest of its neighbours
    grown = ndimage.grey_dilation(np.where(seen, top, -1e9), size=(3, 3))
    closed = ndimage.binary_closing(seen, structure=np.ones((3, 3), bool)) | seen
    top = np.where(seen, top, np.where(closed, grown, -np.inf))
    foot = closed
    side = np.zeros(shape, np.int64)  # > 0: the side of a level cut (``_split_levels``) a cell is on

    def smooth(da: int, db: int) -> np.ndarray:
        """Whether each cell and its neighbour (da, db) on have no step between them (and do
        not lie on the two sides of a level cut)."""
        sa, sb = side[: shape[0] - da, : shape[1] - db], side[da:, db:]
        with np.errstate(invalid="ignore"):
            return (np.abs(top[: shape[0] - da, : shape[1] - db] - top[da:, db:]) < step) & ~((sa > 0) & (sb > 0) & (sa != sb))

    # regions: 4-neighbour cells joined where their tops differ by less than the step
    idx = -np.ones(shape, np.int64)
    idx[foot] = np.arange(int(foot.sum()))
    a_list, b_list = [], []
    for da, db in ((1, 0), (0, 1)):
        A = idx[: shape[0] - da, : shape[1] - db]
        B = idx[da:, db:]
        m = (A >= 0) & (B >= 0) & smooth(da, db)
        a_list.append(A[m])
        b_list.append(B[m])
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    n = int(foot.sum())
    a, b = np.concatenate(a_list), np.concatenate(b_list)
    comp = connected_components(coo_matrix((np.ones(len(a), np.int8), (a, b)), shape=(n, n)), directed=False)[1]
    region = -np.ones(shape, np.int64)
    region[foot] = comp
    if levels:
        view_tops = None
        if views is not None:  # each view's own height map
            vw = np.asarray(views, np.int64)
            view_tops = []
            for v in np.unique(vw):
                vt = np.full(shape, -np.inf)
                np.maximum.at(vt, (ij[vw == v, 0], ij[vw == v, 1]), pts[vw == v, 2])
                view_tops.append(vt)
        region, side[:] = _split_levels(region, top, step, inside_share, min_radius / cell, view_tops)
    K = int(region.max()) + 1
    if K < 2:
        return out
    # wide regions: a disc of min_radius fits inside, holes filled (a mug's rim around its
    # unseen inside is wide)
    width = np.zeros(K)
    for k in range(K):
        cells = region == k
        if cells.sum() < 4:
            continue
        width[k] = _width(cells) * cell
    wide = np.flatnonzero(width >= min_radius)
    if len(wide) < 2:
        return out
    # narrow regions join the wide region they border most (grown out from the wide ones)
    keep = np.isin(region, wide)
    own_cells = {int(k): np.argwhere(region == k).astype(float) for k in wide}  # before the narrow ones join
    ledge = _ledges(region, top, wide, step)
    _, (ii, jj) = ndimage.distance_transform_edt(~keep, return_indices=True)
    region = np.where(foot, region[ii, jj], -1)
    for cells, w in ledge:
        region[cells] = w
    # parts that meet mostly without a step are one (two patches of a basket's floor joined by
    # its walls once the narrow walls went to them)
    parent = {int(k): int(k) for k in wide}

    def root(k: int) -> int:
        return _root(parent, k)

    pairs: dict[tuple[int, int], list[int]] = {}
    for da, db in ((1, 0), (0, 1)):
        rA, rB = region[: shape[0] - da, : shape[1] - db], region[da:, db:]
        m = (rA >= 0) & (rB >= 0) & (rA != rB)
        for x, y, sm in zip(rA[m].tolist(), rB[m].tolist(), smooth(da, db)[m].tolist()):
            tally = pairs.setdefault((min(x, y), max(x, y)), [0, 0])
            tally[0] += 1
            tally[1] += int(sm)
    for (x, y), (n_all, n_smooth) in pairs.items():
        if n_smooth >= smooth_share * n_all and root(x) != root(y):
            parent[root(x)] = root(y)
    # a lower region within a higher one's footprint is its inside (a container's floor)
    level = {int(k): float(np.median(top[region == k])) for k in wide}
    for low in sorted(level, key=level.get):
        for high in sorted(level, key=level.get, reverse=True):
            if level[high] <= level[low] or root(high) == root(low):
                continue
            if share_within_hull(own_cells[low], own_cells[high], grow=1.0) >= inside_share:
                parent[root(low)] = root(high)
                break
    # parts side by side must differ in height: neighbours whose tops (the 90th percentile of
    # their cells' tops) lie within a step of each other are one (a cup's rim that sparse,
    # offset views broke into pieces), unless one lies within the other's footprint (a block
    # in a basket); objects of one height side by side are left to waist_parts
    merged = True
    while merged:
        merged = False
        members: dict[int, list[int]] = {}
        for k in wide:
            members.setdefault(root(int(k)), []).append(int(k))
        tops = {r: float(np.percentile(top[np.isin(region, ks)], 90)) for r, ks in members.items()}
        cells = {r: np.concatenate([own_cells[k] for k in ks]) for r, ks in members.items()}
        for (x, y) in pairs:
            rx, ry = root(x), root(y)
            if rx == ry or abs(tops[rx] - tops[ry]) >= step:
                continue
            if max(share_within_hull(cells[rx], cells[ry], grow=1.0), share_within_hull(cells[ry], cells[rx], grow=1.0)) >= inside_share:
                continue
            parent[rx] = ry
            merged = True
            break
    # a part apart from the others only by a gap in the map (no step between them: a bowl
    # that a hole in the depth cut in two) joins the nearest part
    while True:
        roots = sorted({root(int(k)) for k in wide})
        if len(roots) < 2:
            return out
        steps = {r: 0 for r in roots}
        for (x, y), (n_all, n_smooth) in pairs.items():
            rx, ry = root(x), root(y)
            if rx != ry:
                steps[rx] += n_all - n_smooth
                steps[ry] += n_all - n_smooth
        lone = [r for r in roots if steps[r] < min_step_cells]
        if not lone:
            break
        r = lone[0]
        mine = np.isin(region, [k for k in wide if root(int(k)) == r])
        others = (region >= 0) & ~mine
        _, (ii, jj) = ndimage.distance_transform_edt(~others, return_indices=True)
        near = np.argwhere(mine)
        d = np.hypot(ii[mine] - near[:, 0], jj[mine] - near[:, 1])
        q = int(np.argmin(d))
        parent[r] = root(int(region[ii[mine][q], jj[mine][q]]))
    index = {r: q for q, r in enumerate(roots)}
    part_of_cell = np.vectorize(lambda k: index[root(int(k))] if k >= 0 else 0)(region)
    return part_of_cell[ij[:, 0], ij[:, 1]].astype(np.int64)


def waist_parts(xy: np.ndarray, cell: float, min_radius: float, saddle_ratio: float, min_cells: int = 20, min_solidity: float = 0.8) -> np.ndarray:
    """(N,) part index per (N,2) world x, y of one instance's points (0, 1, ...; all 0 when
    its footprint has no waist): objects of one height side by side (two mugs, two cans).

    Their footprint has a narrow neck between two wide parts, so the distance from each
    footprint cell to its border has a peak inside each object and a low saddle at the neck.
    A peak is an object of its own when it lies at least ``min_radius`` metres inside the
    border and the saddle joining it to a higher peak is below ``saddle_ratio`` of its height.
    A box, a bowl, a banana's ridge or a drill's handle has no such neck. Cells go to the peak
    whose region, grown down from the peaks, reaches them first; every part must fill at least
    ``min_solidity`` of its convex hull, as one object's footprint does."""
    from scipy import ndimage

    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    out = np.zeros(len(xy), np.int64)
    if len(xy) < min_cells:
        return out
    ij, shape = _grid_cells(xy, cell)
    grid = np.zeros(shape, bool)
    grid[ij[:, 0], ij[:, 1]] = True
    foot = ndimage.binary_fill_holes(ndimage.binary_closing(grid, structure=np.ones((3, 3), bool)) | grid)
    dist = ndimage.distance_transform_edt(foot) * cell
    if dist.max() < min_radius:
        return out
    # flood from the highest level down; when two regions meet at level t, the lower peak
    # stays apart when it is wide and t is below saddle_ratio of its height
    step = 0.25 * cell
    levels = np.unique(np.round(dist[foot] / step) * step)[::-1]
    region = np.zeros(shape, np.int64)
    height: dict[int, float] = {}
    parent: dict[int, int] = {}

    def root(k: int) -> int:
        return _root(parent, k)

    nxt = 1
    eight = np.ones((3, 3), bool)
    for t in levels:
        if t < 0.5 * cell:
            break
        comp, n = ndimage.label(foot & (dist >= t - 1e-9), structure=eight)
        for c in range(1, n + 1):
            cells = comp == c
            roots = {root(int(k)) for k in np.unique(region[cells]) if k > 0}
            if not roots:
                parent[nxt], height[nxt] = nxt, float(t)
                region[cells] = nxt
                nxt += 1
                continue
            order = sorted(roots, key=lambda k: -height[k])
            for k in order[1:]:
                if not (height[k] >= min_radius and t < saddle_ratio * height[k]):
                    parent[k] = order[0]
            new = cells & (region == 0)
            if new.any():
                _, (ii, jj) = ndimage.distance_transform_edt(~(cells & (region > 0)), return_indices=True)
                region[new] = region[ii[new], jj[new]]
    rest = foot & (region == 0)
    if rest.any():
        _, (ii, jj) = ndimage.distance_transform_edt(region == 0, return_indices=True)
        region[rest] = region[ii[rest], jj[rest]]
    roots = np.zeros(nxt, np.int64)
    for k in range(1, nxt):
        roots[k] = root(k)
    final = np.where(foot, roots[region], 0)
    keep = [int(k) for k in np.unique(final[foot]) if np.count_nonzero(final == k) >= min_cells]
    # each part must be compact, as an object's footprint is (a basket's floor seen in
    # patches between its walls is not two objects)
    if len(keep) < 2 or any(_solidity(final == k) < min_solidity for k in keep):
        return out
    small = foot & ~np.isin(final, keep)
    if small.any():
        _, (ii, jj) = ndimage.distance_transform_edt(~(foot & np.isin(final, keep)), return_indices=True)
        final[small] = final[ii[small], jj[small]]
    index = {k: q for q, k in enumerate(sorted(keep))}
    return np.array([index.get(int(k), 0) for k in final[ij[:, 0], ij[:, 1]]], np.int64)


def _ledges(region: np.ndarray, top: np.ndarray, wide: np.ndarray, step: float) -> list[tuple[np.ndarray, int]]:
    """The narrow regions of a height map (``region``: region index per cell, -1 none) that are
    a ledge of one wide region: the wide region they border most lies a step higher (a tin's
    rim around the can on it, partly hidden by the can), as (the region's cells, that wide
    region). Such a ledge joins it whole; cell by cell its outer cells would go to a lower
    neighbour beside it (the book the tin stands against)."""
    wide_set = set(int(k) for k in wide)
    border: dict[int, dict[int, int]] = {}
    shape = region.shape
    for da, db in ((1, 0), (0, 1)):
        rA, rB = region[: shape[0] - da, : shape[1] - db], region[da:, db:]
        m = (rA >= 0) & (rB >= 0) & (rA != rB)
        for x, y in zip(rA[m].tolist(), rB[m].tolist()):
            for n, o in ((x, y), (y, x)):
                if n not in wide_set and o in wide_set:
                    d = border.setdefault(n, {})
                    d[o] = d.get(o, 0) + 1
    out = []
    for n, counts in border.items():
        w = max(counts, key=counts.get)
        cells = region == n
        if np.median(top[region == w]) - np.median(top[cells]) >= step:
            out.append((cells, w))
    return out


def _width(cells: np.ndarray) -> float:
    """The radius, in cells, of the largest disc inside ``cells`` (a boolean map), holes filled."""
    from scipy import ndimage

    return float(ndimage.distance_transform_edt(np.pad(ndimage.binary_fill_holes(cells), 1)).max()) if cells.any() else 0.0


def _split_levels(region: np.ndarray, top: np.ndarray, step: float, inside_share: float, min_radius_cells: float,
                  view_tops: list[np.ndarray] | None = None, bin_m: float = 0.002, min_cells: int = 20,
                  valley_share: float = 0.25) -> tuple[np.ndarray, np.ndarray]:
    """``region`` (index per cell, -1 none) with each region whose tops fall into two levels
    cut between them, and per cell the side of a cut it lies on (0: not cut; cells on two sides
    of one cut are a step apart). Two levels: a histogram of the region's tops (``bin_m`` bins)
    with modes at least ``0.75 * step`` apart, at least ``min_cells`` cells on each side, and a
    valley under ``valley_share`` of the smaller mode between them (a tin's rim against a book,
    joined through the cells of its edge where each neighbour differs by less than a step).
    Each side's connected pieces become regions of their own. Not cut: a lower level within
    the upper one's hull (``inside_share``: a container's floor and rim, joined by a sloping
    wall); levels where neither side holds a piece ``min_radius_cells`` wide (a clear bottle's
    sparse, noisy heights); and, with ``view_tops`` (each view's own top per cell, -inf where it
    saw nothing), levels that the views do not each see (``_views_see_levels``)."""
    from scipy import ndimage

    out = region.copy()
    side = np.zeros(region.shape, np.int64)
    nxt = int(region.max()) + 1
    for k in range(int(region.max()) + 1):
        cells = region == k
        if cells.sum() < 2 * min_cells:
            continue
        v = top[cells]
        edges = np.arange(v.min(), v.max() + 2 * bin_m, bin_m)
        h, _ = np.histogram(v, edges)
        best, cut = None, None
        for t in range(1, len(h) - 1):
            plo, phi = int(h[:t].argmax()), t + 1 + int(h[t + 1 :].argmax())
            if (phi - plo) * bin_m < 0.75 * step or min(int(h[: t + 1].sum()), int(h[t + 1 :].sum())) < min_cells:
                continue
            valley = h[t] / min(h[plo], h[phi])
            if valley <= valley_share and (best is None or valley < best):
                best, cut = valley, edges[t + 1]
        if cut is None:
            continue
        low, high = cells & (top < cut), cells & (top >= cut)
        if share_within_hull(np.argwhere(low).astype(float), np.argwhere(high).astype(float), grow=1.0) >= inside_share:
            continue  # a container's floor within its rim, joined by the slope of its wall
        parts = [ndimage.label(m, structure=np.ones((3, 3), bool)) for m in (low, high)]
        if not any(_width(pieces == q) >= min_radius_cells for pieces, n in parts for q in range(1, n + 1)):
            continue  # only narrow bits (a sparse, noisy clear bottle): no object's top on either side
        if view_tops is not None and not _views_see_levels(view_tops, low, high, 0.5 * float(np.median(top[high]) - np.median(top[low]))):
            continue
        for s_, (pieces, n) in enumerate(parts):
            side[pieces > 0] = 2 * k + 1 + s_
            for q in range(1, n + 1):
                out[pieces == q] = nxt
                nxt += 1
    return out, side


def _views_see_levels(view_tops: list[np.ndarray], low: np.ndarray, high: np.ndarray, min_gap: float, min_cells: int = 10) -> bool:
    """Whether two levels of a height map (``low``, ``high``: cells) are in the views, not only
    between them: every view that sees both (``min_cells`` cells of each) has its own high
    cells at least ``min_gap`` above its low ones, and two views do so (one, with one view).
    Views that disagree by a few millimetres and a fraction of a degree (a miscalibrated rig)
    put one object's top at two heights, each view's top at one of them."""
    agree = 0
    for vt in view_tops:
        lo_v, hi_v = low & np.isfinite(vt), high & np.isfinite(vt)
        if lo_v.sum() < min_cells or hi_v.sum() < min_cells:
            continue
        if float(np.median(vt[hi_v]) - np.median(vt[lo_v])) < min_gap:
            return False
        agree += 1
    return agree >= min(2, len(view_tops))


def _hull_area(cells: np.ndarray) -> float:
    """The area of the convex hull of a (H,W) bool footprint, in cells (cells as unit squares;
    its cell count when they lie on a line)."""
    from scipy.spatial import ConvexHull, QhullError

    ij = np.argwhere(cells).astype(float)
    if len(ij) < 3:
        return float(len(ij))
    corners = np.concatenate([ij + d for d in ((0, 0), (0, 1), (1, 0), (1, 1))])
    try:
        return float(ConvexHull(corners).volume)
    except QhullError:
        return float(len(ij))


def _solidity(cells: np.ndarray) -> float:
    """The share of its convex hull that a (H,W) bool footprint fills."""
    n = int(np.count_nonzero(cells))
    return 1.0 if n < 3 else n / max(_hull_area(cells), n)


def stack_parts(points: np.ndarray, slab: float, min_drop: float, min_radius: float, min_height: float) -> np.ndarray:
    """(N,) 0 for the lower object and 1 for the upper one of (N,3) world points of one
    instance when it is a stack of two objects of about one footprint (a jar on a tin a little
    wider): all 0 otherwise.

    The points are cut into horizontal slabs of ``slab`` metres. Each slab's width is the 90th
    percentile of its points' distance from the axis (the xy median of the whole instance). A
    stack narrows at one height, within two slabs, by at least ``min_drop`` metres,
    with at least ``min_height`` metres of object below and above, the upper object wide enough
    to be one (``min_radius``; a bottle's neck is not), staying narrower all the way up, and
    the lower one wider all round it (``_wider_all_round``: not a taller object beside a lower
    one, which is wider on one side only). A
    bowl or a pan widens going up, a mug or a box keeps its width, a tapered cup narrows
    gradually."""
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    out = np.zeros(len(pts), np.int64)
    if len(pts) < 100:
        return out
    axis = np.median(pts[:, :2], axis=0)
    r = np.linalg.norm(pts[:, :2] - axis, axis=1)
    z0 = float(np.percentile(pts[:, 2], 1))
    k = np.floor((pts[:, 2] - z0) / slab).astype(np.int64)
    n = int(k.max()) + 1
    width = np.full(n, np.nan)
    for q in range(n):
        sel = k == q
        if sel.sum() >= 15:
            width[q] = float(np.percentile(r[sel], 90))
    need = int(np.ceil(min_height / slab))
    for q in range(need + 1, n - need + 1):
        # the slab just below the cut holds the lower object's top rim and the upper one's side
        below, above = width[q - 1 - need : q - 1], width[q:]
        if np.isnan(below).any() or np.isnan(above[:need]).any():
            continue
        lower_w, upper_w = float(np.min(below)), float(np.nanmax(above))
        if upper_w >= min_radius and lower_w - upper_w >= min_drop:
            cut = z0 + q * slab
            up = pts[:, 2] >= cut
            if _wider_all_round(pts[up, :2], pts[pts[:, 2] < cut - slab, :2], 0.5 * min_drop):
                return up.astype(np.int64)
            return out
    return out


def _wider_all_round(upper_xy: np.ndarray, lower_xy: np.ndarray, margin: float, sectors: int = 8) -> bool:
    """Whether the lower points reach at least ``margin`` metres further out than the upper
    ones from the upper ones' centre in at least 3/4 of the ``sectors`` around it that both
    fill (at least 4 of them, 5 points each)."""
    c = np.median(upper_xy, axis=0)
    du, dl = upper_xy - c, lower_xy - c
    su = np.floor((np.arctan2(du[:, 1], du[:, 0]) + np.pi) / (2 * np.pi) * sectors).astype(np.int64) % sectors
    sl = np.floor((np.arctan2(dl[:, 1], dl[:, 0]) + np.pi) / (2 * np.pi) * sectors).astype(np.int64) % sectors
    ru, rl = np.linalg.norm(du, axis=1), np.linalg.norm(dl, axis=1)
    valid = wider = 0
    for q in range(sectors):
        a, b = ru[su == q], rl[sl == q]
        if len(a) < 5 or len(b) < 5:
            continue
        valid += 1
        wider += int(np.percentile(b, 90) - np.percentile(a, 90) >= margin)
    return valid >= 4 and wider >= 0.75 * valid


def coplanar_strip(points: np.ndarray, other: np.ndarray, cell: float, tol: float, reach: float, min_cells: int = 8,
                   max_share: float = 0.7, side_cells: int = 2, max_gap_share: float = 0.5) -> np.ndarray:
    """(N,) True for the (N,3) world points of one instance that belong to the ``other``
    instance's (M,3) points: a strip that continues the other's flat top at its height (a
    printed spine, a label of another colour along a box's edge that colour gave to the object
    beside it). None when the other has no flat top.

    The other's top is flat when at least 40 % of its height map's cells (``cell`` metres) lie
    within ``tol`` of its 90th percentile; its height is their median. The strip: the cells
    where this instance is the higher and lies within ``tol`` of that height (gaps of a cell
    closed), in connected (8 neighbours) pieces, each of which

    - runs along the other's flat cells: within two cells of them for at least half its
      length (not a can's lid or a mug's rim of that height, which meets them at one point);
    - is a surface, three cells across somewhere (not the band where a sloping wall passes
      that height);
    - adds to the flat top's convex hull (holes filled) at most ``max_gap_share`` of its own
      area in empty cells (a book's top and its spine make a rectangle; an arc of a mug's rim
      beside a jar's top opens a gap about its size);
    - lies wholly within ``reach`` metres of the flat cells' hull (not a same-height
      neighbour's top, which goes on past it).

    It is handed over only when it holds at least ``min_cells`` cells and at most ``max_share``
    of this instance's (an object of the other's height beside it stays whole), with this
    instance's cells at the strip's height or lower within ``side_cells`` of it (pieces of the
    strip cut off by gaps in the map, its side face)."""
    from scipy import ndimage

    from fgs_core.geometry.polygons import convex_hull_2d
    from fgs_core.geometry.support_plane import outside_polygon

    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    oth = np.asarray(other, dtype=float).reshape(-1, 3)
    none = np.zeros(len(pts), bool)
    if len(pts) < min_cells or len(oth) < min_cells:
        return none
    ij, shape = _grid_cells(np.concatenate([pts[:, :2], oth[:, :2]]), cell)
    ia, ib = ij[: len(pts)], ij[len(pts) :]
    top_a, top_b = np.full(shape, -np.inf), np.full(shape, -np.inf)
    np.maximum.at(top_a, (ia[:, 0], ia[:, 1]), pts[:, 2])
    np.maximum.at(top_b, (ib[:, 0], ib[:, 1]), oth[:, 2])
    seen_a, seen_b = np.isfinite(top_a), np.isfinite(top_b)
    top90 = float(np.percentile(top_b[seen_b], 90))
    flat = seen_b & (np.abs(top_b - top90) < tol)
    if flat.sum() < max(min_cells, 0.4 * seen_b.sum()):
        return none
    level = float(np.median(top_b[flat]))
    strip = seen_a & (top_a >= top_b) & (np.abs(top_a - level) < tol)
    strip |= ndimage.binary_closing(strip, structure=np.ones((3, 3), bool))  # gaps of a cell closed
    pieces, n = ndimage.label(strip, structure=np.ones((3, 3), bool))
    if n == 0:
        return none
    beside = ndimage.binary_dilation(flat, structure=np.ones((3, 3), bool), iterations=2)
    hull = convex_hull_2d(np.argwhere(flat).astype(float))

    def filled(m: np.ndarray) -> np.ndarray:  # gaps of a cell and holes filled (unseen cells, a block on the top)
        return ndimage.binary_fill_holes(ndimage.binary_closing(m, structure=np.ones((3, 3), bool)) | m)

    flat_gap = _hull_area(filled(flat)) - filled(flat).sum()  # the top's own concavity, in cells
    keep = np.zeros(shape, bool)
    for k in range(1, n + 1):
        cells = pieces == k
        # along the flat top (beside it for at least half its length: not a can's lid or a mug's
        # rim of that height, which meets a neighbour's top at one point), and a surface (three
        # cells across somewhere), not the band where a sloping wall passes that height
        length = int(np.ptp(np.argwhere(cells), axis=0).max()) + 1
        if (cells & beside).sum() < max(min_cells, 0.5 * length) or not ndimage.binary_erosion(cells, structure=np.ones((3, 3), bool)).any():
            continue
        # and the top it continues stays one convex surface with it (a book's top and its
        # spine: a rectangle), not a second shape beside it (an arc of a mug's rim beside a jar
        # opens a gap in their hull about its own size)
        union = filled(flat | cells)
        if (_hull_area(union) - union.sum()) - flat_gap > max_gap_share * cells.sum():
            continue
        if len(hull) >= 3 and outside_polygon(np.argwhere(cells).astype(float), hull, reach / cell).any():
            continue
        keep |= cells
    keep &= seen_a
    if keep.sum() < min_cells or keep.sum() > max_share * seen_a.sum():
        return none
    # and what lies at the strip's height or below within ``side_cells`` of it: single cells
    # of the strip cut off by gaps, and its side face (which oblique views put a cell or two
    # outside the top's footprint)
    side = ndimage.binary_dilation(keep, structure=np.ones((3, 3), bool), iterations=side_cells) & seen_a & (top_a < level + tol)
    keep |= side
    return keep[ia[:, 0], ia[:, 1]]


def _grid_cells(xy: np.ndarray, cell: float) -> tuple[np.ndarray, tuple[int, int]]:
    """(N,2) integer cell of each x, y on a ``cell`` grid with two empty cells around the
    points on every side, and the grid's shape."""
    ij = np.floor((xy - (xy.min(axis=0) - 2 * cell)) / cell).astype(np.int64)
    return ij, tuple(int(v) for v in ij.max(axis=0) + 3)


def _root(parent: dict[int, int], k: int) -> int:
    """The representative of ``k`` in the union-find forest ``parent``."""
    while parent[k] != k:
        k = parent[k]
    return k
