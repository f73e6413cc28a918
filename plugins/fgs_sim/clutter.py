"""``env=sim_clutter``: a cluttered real table, drawn per trial (``fgs_sim.config.ClutterConfig``).

What a real tabletop frame shows and ``env=sim`` did not: many objects (6 to 14), touching,
stacked (a can on a tin, a box on a box), inside containers, same-coloured neighbours, printed
and patterned surfaces, a thin marker, a clear bottle and a black bag (depth holes), a finite
table with its edges in view above a tiled floor, furniture beside it, and oblique, rolled
cameras. Everything is procedural and seeded by the trial; nothing here runs unless
``clutter.enabled``.

This module holds the pure parts: the catalogue of clutter kinds, the textures (numpy images
written as PNG), the textured meshes (with texture coordinates), the seeded layout with its
designed pairs, the cameras and the depth of dark and clear materials. ``fgs_sim.world`` builds
the bodies from them. Units: metres, radians unless a name says ``_deg``; world frame: z up,
the table top z = 0.
"""

from __future__ import annotations

import hashlib
import math
import os
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping, Sequence

import numpy as np
from scipy import ndimage

from fgs_core.geometry.placement import footprint_clearance
from fgs_sim.sensing import look_at
from fgs_sim.task import placed_footprint

__all__ = [
    "CATALOGUE",
    "ClutterSpec",
    "ClutterLayout",
    "allowed_kinds",
    "draw_clutter",
    "draw_cameras",
    "material_depth",
    "write_texture",
    "uv_box",
    "uv_cylinder",
    "uv_tiles",
    "wood_texture",
    "tile_texture",
]

# ---------------------------------------------------------------------------- textures


def write_texture(img: np.ndarray, folder: str) -> str:
    """Write an (H,W,3) uint8 image as a PNG named by its content in ``folder``; its path."""
    from PIL import Image

    img = np.ascontiguousarray(img, dtype=np.uint8)
    key = hashlib.sha1(img.tobytes() + str(img.shape).encode()).hexdigest()[:16]
    os.makedirs(folder, exist_ok=True)
    path = os.path.join(folder, f"tex_{key}.png")
    if not os.path.isfile(path):
        Image.fromarray(img).save(path)
    return path


def _u8(c: Sequence[float]) -> np.ndarray:
    return np.clip(np.asarray(c[:3], float) * 255.0, 0, 255)


def label_texture(rng: np.random.Generator, base: Sequence[float], accent: Sequence[float], n: int = 128) -> np.ndarray:
    """A printed label: a background colour, a band of an accent colour, a round logo and lines
    of dark 'text'; the top-left 8x8 corner is a plain metallic grey (a can's lid samples it)."""
    img = np.empty((n, n, 3), float)
    img[:] = _u8(base)
    y0 = int(rng.integers(n // 5, n // 2))
    img[y0 : y0 + int(rng.integers(n // 8, n // 4))] = _u8(accent)
    yy, xx = np.mgrid[0:n, 0:n]
    cx, cy, r = rng.integers(n // 4, 3 * n // 4), rng.integers(n // 4, 3 * n // 4), rng.integers(n // 10, n // 5)
    logo = (xx - cx) ** 2 + (yy - cy) ** 2 < r * r
    img[logo] = 255.0 - _u8(base)
    ink = np.array([25.0, 25.0, 30.0]) if np.mean(base) > 0.4 else np.array([235.0, 235.0, 225.0])
    for _ in range(int(rng.integers(3, 7))):  # lines of 'text'
        ty, tx = int(rng.integers(4, n - 8)), int(rng.integers(4, n // 2))
        tw = int(rng.integers(n // 6, n // 2))
        row = (rng.random(tw) < 0.7).astype(float)
        img[ty : ty + 3, tx : tx + tw][:, row > 0] = ink
    img[:8, :8] = [175.0, 178.0, 182.0]
    img += rng.normal(0.0, 4.0, img.shape)
    return np.clip(img, 0, 255).astype(np.uint8)


def pattern_texture(rng: np.random.Generator, base: Sequence[float], accent: Sequence[float], n: int = 128) -> np.ndarray:
    """Stripes, a checker or dots of two colours (two-tone surfaces)."""
    yy, xx = np.mgrid[0:n, 0:n]
    kind = int(rng.integers(3))
    period = int(rng.integers(10, 26))
    if kind == 0:
        m = ((xx + yy * int(rng.integers(0, 2))) // period) % 2 == 0
    elif kind == 1:
        m = ((xx // period) + (yy // period)) % 2 == 0
    else:
        m = ((xx % period - period / 2) ** 2 + (yy % period - period / 2) ** 2) < (period / 3.5) ** 2
    img = np.where(m[..., None], _u8(accent), _u8(base)) + rng.normal(0.0, 4.0, (n, n, 3))
    img[:8, :8] = _u8(base)
    return np.clip(img, 0, 255).astype(np.uint8)


def two_tone_texture(base: Sequence[float], accent: Sequence[float], split: float = 0.5, n: int = 64) -> np.ndarray:
    """The lower rows one colour, the upper another (a jar and its lid, a book and its pages)."""
    img = np.empty((n, n, 3), float)
    img[:] = _u8(base)
    img[: int(n * (1.0 - split))] = _u8(accent)
    img[:8, :8] = _u8(accent)
    return img.astype(np.uint8)


def wood_texture(rng: np.random.Generator, n: int = 256) -> np.ndarray:
    """A wooden table top: brown, with wavy grain and noise."""
    yy, xx = np.mgrid[0:n, 0:n] / n
    base = np.array([150.0, 112.0, 76.0]) * rng.uniform(0.9, 1.1)
    grain = np.sin(2 * math.pi * (18 * yy + 0.6 * np.sin(2 * math.pi * (2 * xx + rng.random()))) + 3 * rng.random())
    fine = ndimage.gaussian_filter(rng.normal(0, 1, (n, n)), (0.6, 6))
    shade = 1.0 + 0.09 * grain + 0.05 * fine
    return np.clip(base * shade[..., None], 0, 255).astype(np.uint8)


def tile_texture(rng: np.random.Generator, n: int = 256, tiles: int = 2) -> np.ndarray:
    """A floor of ``tiles`` x ``tiles`` grey-beige tiles with dark grout, each a little different."""
    img = np.empty((n, n, 3), float)
    t = n // tiles
    for i in range(tiles):
        for j in range(tiles):
            img[i * t : (i + 1) * t, j * t : (j + 1) * t] = np.array([118.0, 116.0, 108.0]) * rng.uniform(0.92, 1.08)
    img += ndimage.gaussian_filter(rng.normal(0, 10, (n, n, 3)), (1.5, 1.5, 0))
    for k in range(tiles + 1):
        img[max(k * t - 2, 0) : k * t + 2] = [60.0, 58.0, 55.0]
        img[:, max(k * t - 2, 0) : k * t + 2] = [60.0, 58.0, 55.0]
    return np.clip(img, 0, 255).astype(np.uint8)


# ---------------------------------------------------------------------------- textured meshes


@dataclass
class UVMesh:
    """A triangle mesh with a texture coordinate and a normal per vertex (vertices unshared
    between faces, so each face maps the texture on its own)."""

    vertices: np.ndarray  # (N,3)
    faces: np.ndarray  # (M,3) int
    uvs: np.ndarray  # (N,2) in [0,1]
    normals: np.ndarray  # (N,3)


def uv_box(size: Sequence[float], center: Sequence[float] = (0.0, 0.0, 0.0)) -> UVMesh:
    """A box whose every face shows the whole texture (the label printed on each face)."""
    h = np.asarray(size, float) / 2.0
    V, F, U, N = [], [], [], []
    for axis in range(3):
        for sign in (-1.0, 1.0):
            n = np.zeros(3)
            n[axis] = sign
            a, b = [k for k in range(3) if k != axis]
            quad = []
            for ua, ub in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
                v = np.zeros(3)
                v[axis] = sign * h[axis]
                v[a], v[b] = ua * h[a], ub * h[b]
                quad.append(v)
            k = len(V)
            V += quad
            U += [[0.0, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]]
            N += [n] * 4
            # counter-clockwise seen from outside
            if np.dot(np.cross(quad[1] - quad[0], quad[2] - quad[0]), n) > 0:
                F += [[k, k + 1, k + 2], [k, k + 2, k + 3]]
            else:
                F += [[k, k + 2, k + 1], [k, k + 3, k + 2]]
    return UVMesh(np.asarray(V) + np.asarray(center, float), np.asarray(F, int), np.asarray(U, float), np.asarray(N, float))


def uv_cylinder(radius: float, height: float, sections: int = 32) -> UVMesh:
    """A closed cylinder about z: the texture wraps round its side once; the caps sample the
    texture's top-left corner (a lid's colour)."""
    V, F, U, N = [], [], [], []
    h2 = height / 2.0
    for k in range(sections + 1):
        a = 2 * math.pi * k / sections
        c, s = math.cos(a), math.sin(a)
        V += [[radius * c, radius * s, -h2], [radius * c, radius * s, h2]]
        U += [[k / sections, 1.0], [k / sections, 0.0]]
        N += [[c, s, 0.0], [c, s, 0.0]]
    for k in range(sections):
        i = 2 * k
        F += [[i, i + 2, i + 3], [i, i + 3, i + 1]]
    for z, nz in ((-h2, -1.0), (h2, 1.0)):
        c0 = len(V)
        V.append([0.0, 0.0, z])
        U.append([0.03, 0.03])
        N.append([0.0, 0.0, nz])
        for k in range(sections):
            a = 2 * math.pi * k / sections
            V.append([radius * math.cos(a), radius * math.sin(a), z])
            U.append([0.03, 0.03])
            N.append([0.0, 0.0, nz])
        for k in range(sections):
            i, j = c0 + 1 + k, c0 + 1 + (k + 1) % sections
            F.append([c0, i, j] if nz > 0 else [c0, j, i])
    return UVMesh(np.asarray(V, float), np.asarray(F, int), np.asarray(U, float), np.asarray(N, float))


def uv_tiles(x: Sequence[float], y: Sequence[float], z: float, tile: float) -> UVMesh:
    """A horizontal rectangle [x0,x1] x [y0,y1] at height z, facing up, in square tiles of side
    ``tile`` that each show the whole texture."""
    xs = np.arange(x[0], x[1] - 1e-9, tile)
    ys = np.arange(y[0], y[1] - 1e-9, tile)
    V, F, U = [], [], []
    for x0 in xs:
        for y0 in ys:
            x1, y1 = min(x0 + tile, x[1]), min(y0 + tile, y[1])
            k = len(V)
            V += [[x0, y0, z], [x1, y0, z], [x1, y1, z], [x0, y1, z]]
            U += [[0.0, 1.0], [(x1 - x0) / tile, 1.0], [(x1 - x0) / tile, 1.0 - (y1 - y0) / tile], [0.0, 1.0 - (y1 - y0) / tile]]
            F += [[k, k + 1, k + 2], [k, k + 2, k + 3]]
    V = np.asarray(V, float)
    return UVMesh(V, np.asarray(F, int), np.asarray(U, float), np.tile([0.0, 0.0, 1.0], (len(V), 1)))


# ---------------------------------------------------------------------------- the catalogue

PALETTE = {
    "red": (0.8, 0.12, 0.1),
    "blue": (0.12, 0.3, 0.75),
    "green": (0.15, 0.55, 0.25),
    "yellow": (0.93, 0.8, 0.15),
    "white": (0.92, 0.92, 0.9),
    "orange": (0.95, 0.5, 0.1),
    "teal": (0.1, 0.55, 0.55),
    "brown": (0.55, 0.4, 0.28),  # close to the table
    "grey": (0.5, 0.5, 0.52),
    "purple": (0.45, 0.2, 0.55),
    "black": (0.08, 0.08, 0.09),
    "cream": (0.9, 0.84, 0.68),
}


def _box(size):
    return {"kind": "box", "size": list(size), "top_layer_height": 0.0, "top_layer_color": None}


def _cyl(r, h):
    return {"kind": "cylinder", "radius": r, "height": h}


def _part(kind, pos, color=None, rpy=(0.0, 0.0, 0.0), **dims):
    d = {"kind": kind, "pos": list(pos), "rpy_deg": list(rpy), "color": None if color is None else list(color)}
    d.update(dims)
    return d


# kind -> label, synonyms, shape, surface ("label" | "pattern" | "two_tone" | "plain"), mass (kg),
# material (None | "dark" | "transparent"), and what it can do in a layout
CATALOGUE: dict[str, dict[str, Any]] = {
    "cracker_box": dict(label="cracker box", shape=_box([0.19, 0.14, 0.055]), surface="label", mass=0.25, bottom=True),
    "tea_box": dict(label="tea box", shape=_box([0.13, 0.08, 0.065]), surface="label", mass=0.1, top=True, plain_ok=True),
    "book": dict(label="book", shape=_box([0.21, 0.15, 0.03]), surface="two_tone", mass=0.3, bottom=True, top=True),
    "toy_block": dict(label="toy block", shape=_box([0.055, 0.055, 0.055]), surface="pattern", mass=0.05, top=True, content=True, plain_ok=True),
    "soup_can": dict(label="soup can", shape=_cyl(0.034, 0.10), surface="label", mass=0.3, top=True, content=True),
    "soda_can": dict(label="soda can", shape=_cyl(0.033, 0.12), surface="label", mass=0.2, top=True, content=True, plain_ok=True),
    "tin": dict(label="tin", shape=_cyl(0.046, 0.045), surface="label", mass=0.2, bottom=True, content=True),
    "jar": dict(label="jar", shape=_cyl(0.04, 0.1), surface="two_tone", mass=0.3, top=True, plain_ok=True),
    "mug": dict(label="mug", shape={"kind": "bowl", "diameter": 0.085, "height": 0.095, "wall": 0.005, "floor_diameter": 0.08, "segments": 16},
                surface="plain", mass=0.25, plain_ok=True),
    "basket": dict(label="basket", shape={"kind": "open_box", "size": [0.2, 0.15, 0.07], "wall": 0.006, "floor": 0.006},
                   surface="plain", mass=0.2, container=True),
    "pan": dict(label="pan", shape={"kind": "bowl", "diameter": 0.22, "height": 0.05, "wall": 0.005, "floor_diameter": 0.18, "segments": 20},
                surface="plain", mass=0.4, container=True, colors=("black", "grey")),
    "banana": dict(label="banana", shape={"kind": "ellipsoid", "radii": [0.09, 0.02, 0.018], "flat_bottom": 0.4}, surface="plain", mass=0.12,
                   colors=("yellow",)),
    "drill": dict(label="drill", shape={"kind": "compound", "interior": None, "parts": [
        _part("box", (0.0, 0.0, 0.02), (0.15, 0.15, 0.17), size=[0.075, 0.065, 0.04]),  # the battery
        _part("box", (0.0, 0.0, 0.085), None, size=[0.04, 0.035, 0.09]),  # the handle
        _part("box", (0.03, 0.0, 0.15), None, size=[0.16, 0.05, 0.05]),  # the body
    ]}, surface="plain", mass=0.6, colors=("orange", "teal", "yellow")),
    "marker": dict(label="marker", shape={"kind": "compound", "interior": None, "parts": [
        _part("cylinder", (0.0, 0.0, 0.0), None, rpy=(0.0, 90.0, 0.0), radius=0.0075, height=0.12),
        _part("cylinder", (0.07, 0.0, 0.0), None, rpy=(0.0, 90.0, 0.0), radius=0.0082, height=0.03),  # the cap
    ]}, surface="plain", mass=0.015, special=True, colors=("black", "blue", "red")),
    "clear_bottle": dict(label="bottle", shape={"kind": "compound", "interior": None, "parts": [
        _part("cylinder", (0.0, 0.0, 0.0), None, radius=0.034, height=0.17),
        _part("cylinder", (0.0, 0.0, 0.105), None, radius=0.014, height=0.04),
        _part("cylinder", (0.0, 0.0, 0.13), (0.15, 0.35, 0.8), radius=0.016, height=0.016),  # the cap
    ]}, surface="plain", mass=0.1, special=True, material="transparent", colors=("clear",)),
    "black_bag": dict(label="bag", shape={"kind": "ellipsoid", "radii": [0.11, 0.075, 0.04], "flat_bottom": 0.55}, surface="plain", mass=0.2,
                      special=True, material="dark", colors=("black",)),
}
CLEAR = (0.8, 0.86, 0.88)
STACKS = {"tin": ("soup_can", "soda_can", "jar"), "cracker_box": ("tea_box", "book", "toy_block"), "book": ("tea_box", "toy_block")}


def _words(s: str) -> set[str]:
    return {w for w in s.lower().replace("_", " ").split() if w}


def allowed_kinds(task) -> list[str]:
    """Clutter kinds whose label shares no word with a label or synonym of the task's objects
    (a clutter 'cracker box' beside the task's 'box' would make the instruction ambiguous)."""
    taken: set[str] = set()
    for o in task.all_objects:
        taken |= _words(o.label) | _words(o.name)
        for s in o.synonyms:
            taken |= _words(s)
    return [k for k, d in CATALOGUE.items() if not (_words(d["label"]) & taken)]


@dataclass(frozen=True)
class ClutterSpec:
    """One clutter object: the fields ``fgs_sim.world`` builds an object from (as a task's
    ``ObjectSpec``), its surface's texture (a PNG path, None: plain) and its material."""

    name: str
    kind: str
    label: str
    shape: Mapping[str, Any]
    color: tuple[float, float, float, float]
    mass: float
    texture: str | None = None
    material: str | None = None
    role: str = "clutter"
    synonyms: tuple[str, ...] = ()
    friction: float = 0.8
    rolling_friction: float = 0.004
    spinning_friction: float = 0.004
    restitution: float = 0.0


@dataclass
class ClutterLayout:
    """A drawn clutter: the specs, each one's pose (x, y, z of its bounding-box centre, yaw),
    the designed pairs (``{"pair": [a, b], "kind": ...}``), what was dropped to keep the goal's
    room and each object's geometry."""

    specs: list[ClutterSpec] = field(default_factory=list)
    poses: dict[str, tuple[float, float, float, float]] = field(default_factory=dict)
    pairs: list[dict] = field(default_factory=list)
    dropped: list[str] = field(default_factory=list)
    geoms: dict[str, tuple[Any, np.ndarray]] = field(default_factory=dict)  # name -> (ShapeGeometry, footprint)


def _texture_for(rng, kind: str, d: dict, color, accent, folder: str | None, textures: bool) -> str | None:
    if not textures or folder is None or d["surface"] == "plain":
        return None
    if d["surface"] == "label":
        img = label_texture(rng, color, accent)
    elif d["surface"] == "pattern":
        img = pattern_texture(rng, color, accent)
    else:
        img = two_tone_texture(color, accent, split=float(rng.uniform(0.55, 0.8)))
    return write_texture(img, folder)


def make_spec(kind: str, name: str, rng: np.random.Generator, folder: str | None, textures: bool, colour: str | None = None) -> ClutterSpec:
    """One clutter object of ``kind`` (seeded colours and texture; ``colour``: one plain
    colour from ``PALETTE``, no texture)."""
    d = CATALOGUE[kind]
    names = list(d.get("colors", PALETTE))
    cname = colour or names[int(rng.integers(len(names)))]
    color = CLEAR if cname == "clear" else PALETTE[cname]
    others = [c for c in PALETTE if c != cname and c != "black"]
    accent = PALETTE[others[int(rng.integers(len(others)))]]
    tex = None if colour is not None else _texture_for(rng, kind, d, color, accent, folder, textures)
    shape = {k: (list(v) if isinstance(v, list) else v) for k, v in d["shape"].items()}
    if shape["kind"] == "compound":  # parts without their own colour take the object's
        shape["parts"] = [dict(p) for p in shape["parts"]]
    return ClutterSpec(name=name, kind=kind, label=d["label"], shape=shape, color=(*color, 1.0), mass=float(d["mass"]), texture=tex,
                       material=d.get("material"))


# ---------------------------------------------------------------------------- the layout


class _Placed:
    def __init__(self, poly: np.ndarray, centre, radius: float) -> None:
        self.poly, self.centre, self.radius = poly, np.asarray(centre, float), radius


def slab_footprint(hull: np.ndarray, z0: float, z1: float) -> np.ndarray:
    """The xy outline (CCW) of the part of a convex hull (N,3) between heights z0 and z1: where
    two objects standing side by side can meet (a flared bowl's foot, not its rim)."""
    from scipy.spatial import ConvexHull

    hull = np.asarray(hull, float)
    pts = [hull[(hull[:, 2] >= z0) & (hull[:, 2] <= z1)]]
    tri = ConvexHull(hull).simplices
    edges = {tuple(sorted((int(a), int(b)))) for t in tri for a, b in ((t[0], t[1]), (t[1], t[2]), (t[2], t[0]))}
    for i, j in edges:
        a, b = hull[i], hull[j]
        for zc in (z0, z1):
            if (a[2] - zc) * (b[2] - zc) < 0:
                pts.append((a + (zc - a[2]) / (b[2] - a[2]) * (b - a))[None])
    xy = np.concatenate(pts)[:, :2]
    return xy[ConvexHull(xy).vertices]


def _dist(poly, centre, radius, other: _Placed, limit: float) -> float:
    if math.hypot(*(np.asarray(centre) - other.centre)) >= radius + other.radius + limit:
        return limit + 1.0
    return float(footprint_clearance(poly, other.poly)[0])


def draw_clutter(
    task,
    layout: Mapping[str, tuple[float, float, float]],
    footprints: Mapping[str, np.ndarray],
    geoms: Mapping[str, Any],
    cfg,
    rng: np.random.Generator,
    folder: str | None,
    build_geom,
    room=None,
) -> ClutterLayout:
    """Seeded clutter around the task's objects (already placed at ``layout``, (x, y, yaw)).

    ``footprints``/``geoms`` of the task's objects; ``cfg`` a ``ClutterConfig``; ``folder``
    where textures go; ``build_geom(spec)`` -> (ShapeGeometry, footprint) of a spec; ``room(
    names_to_poses)`` -> whether the goal keeps its room with that clutter (None: always).
    """
    out = ClutterLayout()
    kinds = allowed_kinds(task)
    lo_n, hi_n = int(cfg.num_objects[0]), int(cfg.num_objects[-1])
    n_clutter = max(0, int(rng.integers(lo_n, hi_n + 1)) - len(task.objects))
    placed: dict[str, _Placed] = {}
    for n, (x, y, yaw) in layout.items():
        fp = np.asarray(footprints[n], float)
        placed[n] = _Placed(placed_footprint(fp, x, y, yaw), (x, y), float(np.hypot(*fp.T).max()))
    tx, ty, m = cfg.table_x, cfg.table_y, float(cfg.edge_margin_m)
    x_lo, x_hi = max(tx[0] + m, float(cfg.min_x)), tx[1] - m
    y_lo, y_hi = ty[0] + m, ty[1] - m
    gap = float(cfg.touching_gap_m)
    counter: dict[str, int] = {}
    geo: dict[str, tuple[Any, np.ndarray]] = {}

    def new(kind: str, colour: str | None = None) -> ClutterSpec:
        counter[kind] = counter.get(kind, 0) + 1
        name = kind if counter[kind] == 1 else f"{kind}_{counter[kind]}"
        while name in layout:
            name += "_c"
        spec = make_spec(kind, name, rng, folder, cfg.textures, colour)
        geo[name] = build_geom(spec)
        return spec

    def free(poly, c, r, skip=(), keep=0.0005) -> bool:
        if not (poly[:, 0].min() >= x_lo and poly[:, 0].max() <= x_hi and poly[:, 1].min() >= y_lo and poly[:, 1].max() <= y_hi):
            return False
        return all(_dist(poly, c, r, p, keep) >= keep for n, p in placed.items() if n not in skip)

    def hull_of(n: str) -> np.ndarray:
        return np.asarray((geo[n][0] if n in geo else geoms[n]).hull, float)

    def slab(n: str, height: float) -> np.ndarray:
        h = hull_of(n)
        return slab_footprint(h, h[:, 2].min() - 1e-6, h[:, 2].min() + height)

    def put_on_table(spec: ClutterSpec, touch_prob: float, anchor: str | None = None, tries: int = 60) -> str | None:
        """Place on the table; with ``touch_prob`` (or towards ``anchor``) slid against a neighbour."""
        g, fp = geo[spec.name]
        r = float(np.hypot(*fp.T).max())
        for _ in range(tries):
            x, y = float(rng.uniform(x_lo, x_hi)), float(rng.uniform(y_lo, y_hi))
            yaw = float(rng.uniform(-math.pi, math.pi))
            poly = placed_footprint(fp, x, y, yaw)
            if not free(poly, (x, y), r, keep=0.01):
                continue
            touch = anchor
            if touch is None and placed and rng.random() < touch_prob:
                touch = min(placed, key=lambda n: math.hypot(x - placed[n].centre[0], y - placed[n].centre[1]))
            if touch is not None and touch not in out.poses and touch not in layout:
                touch = None
            if touch is not None:
                # slide along the line of centres until the two meet where both stand: the
                # outlines of their hulls up to the lower one's height, within ``gap``
                ax, ay = placed[touch].centre
                ayaw = (out.poses[touch][3] if touch in out.poses else layout[touch][2])
                band = min(float(np.ptp(hull_of(touch)[:, 2])), float(np.ptp(hull_of(spec.name)[:, 2])))
                a_poly = placed_footprint(slab(touch, band), ax, ay, ayaw)
                m_fp = slab(spec.name, band)
                lo, hi = 0.0, 1.0
                for _ in range(30):
                    mid = 0.5 * (lo + hi)
                    q = placed_footprint(m_fp, x + mid * (ax - x), y + mid * (ay - y), yaw)
                    if float(footprint_clearance(q, a_poly)[0]) > gap:
                        lo = mid
                    else:
                        hi = mid
                xs, ys = x + lo * (ax - x), y + lo * (ay - y)
                poly = placed_footprint(fp, xs, ys, yaw)
                if not free(poly, (xs, ys), r, skip=(touch,)) or float(footprint_clearance(placed_footprint(m_fp, xs, ys, yaw), a_poly)[0]) < 0.0003:
                    if anchor is not None:
                        continue
                    touch = None
                    poly = placed_footprint(fp, x, y, yaw)
                else:
                    x, y = xs, ys
            placed[spec.name] = _Placed(poly, (x, y), r)
            out.specs.append(spec)
            out.poses[spec.name] = (x, y, -g.z_min + 0.001, yaw)
            if touch is not None:
                out.pairs.append({"pair": [touch, spec.name], "kind": "touching"})
            return spec.name
        return None

    def put_on(top: ClutterSpec, bottom: str, kind: str) -> bool:
        """Stack ``top`` on ``bottom`` (kind stacked) or put it inside (kind inside)."""
        gt, fpt = geo[top.name]
        gb, _ = geo[bottom]
        bx, by, bz, byaw = out.poses[bottom]
        if kind == "stacked":
            z = bz + gb.z_max - gt.z_min + 0.002
            off = 0.01
        else:
            z = bz + gb.interior["z_floor"] - gt.z_min + 0.003
            off = 0.005
        for _ in range(20):
            dx, dy = rng.uniform(-off, off, 2)
            yaw = float(rng.uniform(-math.pi, math.pi)) if kind == "inside" or CATALOGUE[top.kind]["shape"]["kind"] == "cylinder" else byaw + float(rng.uniform(-0.3, 0.3))
            poly = placed_footprint(fpt, bx + dx, by + dy, yaw)
            base = placed[bottom].poly
            if kind == "stacked":
                inside = _contains(base, poly)
            else:
                it = gb.interior
                c, s = math.cos(byaw), math.sin(byaw)
                local = (poly - [bx, by]) @ np.array([[c, -s], [s, c]])
                if it["kind"] == "box":
                    inside = bool(np.all(np.abs(local) <= np.asarray(it["half_extents"]) - 0.004))
                else:
                    inside = bool(np.all(np.hypot(*local.T) <= float(it.get("floor_radius", it["radius"])) - 0.004))
            if inside:
                out.specs.append(top)
                out.poses[top.name] = (bx + dx, by + dy, z, yaw)
                out.pairs.append({"pair": [bottom, top.name], "kind": kind})
                return True
        return False

    def pick(options: Sequence[str]) -> str | None:
        options = [k for k in options if k in kinds]
        return options[int(rng.integers(len(options)))] if options else None

    def base_and_top(base: str | None, tops: Callable[[str], Sequence[str]], how: str) -> int:
        """How many objects went in: ``base`` on the table, then one of ``tops(base)`` ``how``
        it (stacked on it, inside it)."""
        if base is None:
            return 0
        placed = put_on_table(new(base), float(cfg.touching_prob))
        if placed is None:
            return 0
        top = pick(tops(base))
        return 1 + int(top is not None and put_on(new(top), placed, how))

    # the groups, in order of priority, until the clutter budget is spent
    groups: list[str] = []
    n_st = int(rng.integers(int(cfg.stacked[0]), int(cfg.stacked[-1]) + 1))
    n_in = int(rng.integers(int(cfg.inside[0]), int(cfg.inside[-1]) + 1))
    n_sc = int(rng.integers(int(cfg.same_colour[0]), int(cfg.same_colour[-1]) + 1))
    specials = [s for s in cfg.specials if s in kinds and rng.random() < float(cfg.special_prob)]
    first = ["stacked"] * min(n_st, 1) + ["same_colour"] * min(n_sc, 1) + ["inside"] * min(n_in, 1)
    first = [first[i] for i in rng.permutation(len(first))]
    rest = ["stacked"] * (n_st - min(n_st, 1)) + ["same_colour"] * (n_sc - min(n_sc, 1)) + ["inside"] * (n_in - min(n_in, 1))
    rest += [f"special:{s}" for s in specials]
    rest = [rest[i] for i in rng.permutation(len(rest))]
    groups = first + rest
    budget = n_clutter
    singles = [k for k in kinds if k not in CATALOGUE or not CATALOGUE[k].get("special")]
    for grp in groups:
        need = 1 if grp.startswith("special:") else 2
        if budget < need:
            continue
        if grp == "stacked":
            budget -= base_and_top(pick([k for k in STACKS if any(t in kinds for t in STACKS[k])]), lambda b: STACKS[b], "stacked")
        elif grp == "inside":
            budget -= base_and_top(pick([k for k, d in CATALOGUE.items() if d.get("container")]),
                                   lambda c: [k for k, d in CATALOGUE.items() if d.get("content")], "inside")
        elif grp == "same_colour":
            ks = [k for k, d in CATALOGUE.items() if d.get("plain_ok")]
            k1, k2 = pick(ks), pick(ks)
            if k1 is None or k2 is None:
                continue
            colours = [c for c in PALETTE if c != "black"]
            colour = colours[int(rng.integers(len(colours)))]
            a = put_on_table(new(k1, colour), 0.0)
            if a is None:
                continue
            budget -= 1
            b = put_on_table(new(k2, colour), 1.0, anchor=a)
            if b is not None:
                budget -= 1
                out.pairs[-1]["kind"] = "same_colour"
        else:
            if put_on_table(new(grp.split(":", 1)[1]), float(cfg.touching_prob)) is not None:
                budget -= 1
    while budget > 0 and singles:
        k = singles[int(rng.integers(len(singles)))]
        if put_on_table(new(k), float(cfg.touching_prob)) is None:
            break
        budget -= 1

    # the goal keeps its room: shed the clutter nearest the reference until it has some
    if room is not None:
        rx, ry = layout[task.reference][:2]
        while out.specs and not room(out, geo):
            groups_of = _groups(out)
            nearest = min(groups_of, key=lambda g: min(math.hypot(out.poses[n][0] - rx, out.poses[n][1] - ry) for n in g))
            for n in nearest:
                out.dropped.append(n)
            keep = set(out.poses) - set(nearest)
            out.specs = [s for s in out.specs if s.name in keep]
            out.poses = {n: p for n, p in out.poses.items() if n in keep}
            out.pairs = [p for p in out.pairs if all(n in keep or n in layout for n in p["pair"])]
    out.geoms = {s.name: geo[s.name] for s in out.specs}
    return out


def _groups(out: ClutterLayout) -> list[set[str]]:
    """Clutter objects that must go together (a stack, a container and its content)."""
    groups = {s.name: {s.name} for s in out.specs}
    for p in out.pairs:
        if p["kind"] in ("stacked", "inside"):
            a, b = p["pair"]
            if a in groups and b in groups:
                g = groups[a] | groups[b]
                for n in g:
                    groups[n] = g
    seen, res = set(), []
    for g in groups.values():
        if id(g) not in seen:
            seen.add(id(g))
            res.append(g)
    return res


def _contains(outer: np.ndarray, inner: np.ndarray) -> bool:
    """Whether convex CCW polygon ``outer`` holds every vertex of ``inner``."""
    e = np.roll(outer, -1, axis=0) - outer
    rel = inner[:, None, :] - outer[None]
    cross = e[None, :, 0] * rel[..., 1] - e[None, :, 1] * rel[..., 0]
    return bool(np.all(cross >= -1e-9))


# ---------------------------------------------------------------------------- cameras


def draw_cameras(cfg, azimuths_deg: Sequence[float], rng: np.random.Generator) -> tuple[list[np.ndarray], list[dict]]:
    """Per camera: ``T_world_cam`` (OpenCV) and a record of its azimuth, elevation, range and
    roll (degrees, metres), drawn from ``cfg`` (a ``ClutterConfig``)."""
    poses, recs = [], []
    t0 = np.asarray(cfg.camera_target, float)
    for a0 in azimuths_deg:
        az = float(a0) + float(rng.uniform(-cfg.camera_azimuth_jitter_deg, cfg.camera_azimuth_jitter_deg))
        el = float(rng.uniform(*cfg.camera_elevation_deg))
        rng_m = float(rng.uniform(*cfg.camera_range_m))
        roll = float(rng.uniform(-cfg.camera_roll_deg, cfg.camera_roll_deg))
        jit = rng.uniform(-cfg.camera_target_jitter_m, cfg.camera_target_jitter_m, 2)
        target = t0 + np.array([jit[0], jit[1], 0.0])
        a, e = math.radians(az), math.radians(el)
        eye = target + rng_m * np.array([math.cos(e) * math.cos(a), math.cos(e) * math.sin(a), math.sin(e)])
        T = look_at(eye, target)
        c, s = math.cos(math.radians(roll)), math.sin(math.radians(roll))
        T[:3, :3] = T[:3, :3] @ np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        poses.append(T)
        recs.append({"azimuth_deg": round(az, 3), "elevation_deg": round(el, 3), "range_m": round(rng_m, 4), "roll_deg": round(roll, 3)})
    return poses, recs


# ---------------------------------------------------------------------------- depth of materials


def _blobs(rng: np.random.Generator, shape, sigma: float = 2.5) -> np.ndarray:
    f = ndimage.gaussian_filter(rng.standard_normal(shape).astype(np.float32), sigma)
    return f


def material_depth(depth: np.ndarray, dark: np.ndarray, clear: np.ndarray, rng: np.random.Generator, cfg) -> np.ndarray:
    """Depth where a structured-light camera meets dark and clear surfaces: over ``dark`` pixels
    (H,W bool) a share ``cfg.dark_dropout_prob`` drops out in blobs and the rest gets noise of
    ``cfg.dark_noise_m``; over ``clear`` pixels a share ``cfg.transparent_dropout_prob`` drops
    and the rest reads up to ``cfg.transparent_behind_m`` farther (the surface behind)."""
    d = np.array(depth, dtype=np.float32, copy=True)
    for mask, prob, kind in ((dark, float(cfg.dark_dropout_prob), "dark"), (clear, float(cfg.transparent_dropout_prob), "clear")):
        mask = mask & (d > 0)
        if not mask.any():
            continue
        f = _blobs(rng, d.shape)
        thr = float(np.quantile(f[mask], min(max(prob, 0.0), 1.0)))
        drop = mask & (f <= thr) if prob > 0 else np.zeros_like(mask)
        keep = mask & ~drop
        if kind == "dark":
            d[keep] += rng.normal(0.0, float(cfg.dark_noise_m), int(keep.sum())).astype(np.float32)
        else:
            d[keep] += rng.uniform(0.01, max(float(cfg.transparent_behind_m), 0.011), int(keep.sum())).astype(np.float32)
        d[drop] = 0.0
    return d


def textured_visuals(spec: ClutterSpec, geom) -> list:
    """The visual parts of a textured clutter object: its box or cylinder as a ``UVMesh``
    showing ``spec.texture`` (white, so the texture's colours show as they are)."""
    from fgs_sim.shapes import VisualPart

    shape = spec.shape
    if shape["kind"] == "box":
        m = uv_box(shape["size"])
    elif shape["kind"] == "cylinder":
        m = uv_cylinder(float(shape["radius"]), float(shape["height"]))
    else:
        return geom.visuals
    vp = VisualPart(geom.visuals[0].mesh, (1.0, 1.0, 1.0, 1.0), uv=m, texture=spec.texture)
    return [vp]
