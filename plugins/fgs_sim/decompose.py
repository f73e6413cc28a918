"""Convex decomposition of a mesh for its collision shape (PyBullet's V-HACD), cached on disk.

A concave mesh collides as a set of convex parts. The decomposition is slow (seconds to a
minute), so it is made once and kept beside the mesh as ``<mesh file>.vhacd.obj``; when the
mesh's folder cannot be written, in the user cache (``$XDG_CACHE_HOME/forecast-gs/vhacd/``,
else ``~/.cache/forecast-gs/vhacd/``). The cache file's first line holds a key, the hash of
the mesh file's bytes and of the V-HACD parameters: a changed mesh or changed parameters make
a new decomposition. Parts are in the mesh file's own coordinates (unscaled).
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from typing import Any, Mapping

import numpy as np

from fgs_core.errors import ConfigError

__all__ = ["VHACD_DEFAULTS", "decompose", "cache_key", "cache_paths", "hull_gap", "load_mesh", "parts_obj_lines"]

# Our names -> PyBullet's ``vhacd`` keywords. Defaults chosen for household objects of a few
# centimetres: about 10-20 s per mesh on one core, about 20-30 parts.
_PB_NAMES = {
    "resolution": "resolution",  # voxels of the voxelisation (10000 .. 16000000)
    "depth": "depth",  # clipping stages (1 .. 32)
    "concavity": "concavity",  # the largest concavity a part may keep (0 .. 1)
    "plane_downsampling": "planeDownsampling",  # 1 .. 16
    "hull_downsampling": "convexhullDownsampling",  # 1 .. 16
    "max_vertices": "maxNumVerticesPerCH",  # vertices per convex part (4 .. 1024)
    "min_volume": "minVolumePerCH",  # adaptive sampling of the parts (0 .. 0.01)
}
VHACD_DEFAULTS: dict[str, float] = {
    "resolution": 20000,
    "depth": 8,
    "concavity": 0.0025,
    "plane_downsampling": 4,
    "hull_downsampling": 4,
    "max_vertices": 32,
    "min_volume": 0.01,
}
VHACD_RANGES: dict[str, tuple[float, float, bool]] = {  # (lo, hi, integer)
    "resolution": (10000, 16000000, True),
    "depth": (1, 32, True),
    "concavity": (0.0, 1.0, False),
    "plane_downsampling": (1, 16, True),
    "hull_downsampling": (1, 16, True),
    "max_vertices": (4, 1024, True),
    "min_volume": (0.0, 0.01, False),
}
_FORMAT = "fgs-vhacd-1"  # bump when the cache file's layout changes


def load_mesh(path: str):
    """The mesh in ``path`` as one ``trimesh.Trimesh``; a ``ConfigError`` naming the file when
    trimesh cannot read it or it holds no triangles."""
    import trimesh

    try:
        m = trimesh.load(path, force="mesh")
    except Exception as exc:  # trimesh raises many kinds (ValueError, KeyError, its own)
        raise ConfigError(f"mesh {path!r}: cannot be read ({type(exc).__name__}: {exc}); give a file trimesh reads (OBJ, STL, PLY, GLB)") from None
    if not isinstance(m, trimesh.Trimesh) or len(m.faces) == 0:
        raise ConfigError(f"mesh {path!r}: holds no triangles; give a triangle mesh (OBJ, STL, PLY, GLB)")
    return m


def hull_gap(mesh, samples: int = 20000) -> float:
    """How far (m) the mesh's convex hull stands off its surface at most (the largest distance
    from a point of the hull's faces to the mesh's surface, sampled): about 0 for a convex mesh,
    about a container's depth for a container, a handle's span for a mug."""
    import trimesh
    from scipy.spatial import cKDTree

    pts, _ = trimesh.sample.sample_surface(mesh, samples, seed=0)
    hull = mesh.convex_hull
    probe = np.concatenate([hull.triangles_center, hull.vertices])
    surface = np.concatenate([pts, mesh.vertices])
    # no non-finite point reaches the tree (scipy's tree builder has crashed on NaN input)
    surface, probe = surface[np.isfinite(surface).all(axis=1)], probe[np.isfinite(probe).all(axis=1)]
    if len(surface) == 0 or len(probe) == 0:
        return 0.0
    d, _ = cKDTree(surface).query(probe)
    return float(d.max())


def cache_key(mesh_bytes: bytes, params: Mapping[str, Any]) -> str:
    """The key of a decomposition: the mesh file's bytes and the V-HACD parameters."""
    h = hashlib.sha256()
    h.update(_FORMAT.encode())
    h.update(json.dumps({k: float(params[k]) for k in sorted(params)}, sort_keys=True).encode())
    h.update(mesh_bytes)
    return h.hexdigest()


def _user_cache_dir() -> str:
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(base, "forecast-gs", "vhacd")


def cache_paths(path: str, key: str) -> list[str]:
    """Where the decomposition of ``path`` is looked for, in order: beside the mesh, then the
    user cache (named by the key)."""
    return [f"{path}.vhacd.obj", os.path.join(_user_cache_dir(), f"{key[:32]}.obj")]


def _read_cache(path: str, key: str) -> list[np.ndarray] | None:
    try:
        with open(path, encoding="utf-8") as f:
            first = f.readline().strip()
            if first != f"# {_FORMAT} key={key}":
                return None
            return _parse_parts(f)
    except (OSError, UnicodeDecodeError, ValueError):
        return None


def _parse_parts(lines) -> list[np.ndarray]:
    """The vertices of each ``o`` block of an OBJ (V-HACD's output, or our cache file)."""
    parts: list[list[list[float]]] = []
    for line in lines:
        if line.startswith("o "):
            parts.append([])
        elif line.startswith("v "):
            if not parts:
                parts.append([])
            parts[-1].append([float(x) for x in line.split()[1:4]])
    out = []
    for p in parts:
        v = np.asarray(p, dtype=float)
        if len(v) >= 4 and np.linalg.matrix_rank(v - v.mean(axis=0), tol=1e-7) == 3:
            out.append(v)
    return out


def parts_obj_lines(parts: list[np.ndarray]) -> list[str]:
    """The convex parts (each (n,3) vertices) as the lines of an OBJ file: one ``o`` block a
    part, with its convex hull's faces, so that the file is viewable and PyBullet (which makes
    a hull of each block) reads the same parts back."""
    from scipy.spatial import ConvexHull

    lines, base = [], 1
    for i, v in enumerate(parts):
        lines.append(f"o part_{i}\n")
        lines += [f"v {x:.7g} {y:.7g} {z:.7g}\n" for x, y, z in v]
        lines += [f"f {a + base} {b + base} {c + base}\n" for a, b, c in ConvexHull(v).simplices]
        base += len(v)
    return lines


def _write_cache(path: str, key: str, parts: list[np.ndarray]) -> bool:
    """Write the parts (with their hull faces, so that the file is a viewable OBJ) atomically;
    False when the folder cannot be written."""
    lines = [f"# {_FORMAT} key={key}\n", f"# {len(parts)} convex parts from V-HACD; made by forecast-gs, safe to delete\n"]
    lines += parts_obj_lines(parts)
    folder = os.path.dirname(path) or "."
    try:
        os.makedirs(folder, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=".vhacd_", suffix=".tmp")
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.writelines(lines)
        os.chmod(tmp, 0o644)  # mkstemp makes it private; it is a plain data file
        os.replace(tmp, path)  # atomic: parallel workers never read half a file
        return True
    except OSError:
        try:
            os.unlink(tmp)  # type: ignore[possibly-undefined]
        except (OSError, NameError):
            pass
        return False


def decompose(path: str, params: Mapping[str, Any] | None = None) -> list[np.ndarray]:
    """The convex parts (each (n,3) vertices, the mesh file's coordinates) of the mesh in
    ``path``, from the cache or made now with V-HACD and cached. Raises a ``ConfigError`` naming
    the file and the reason when the file cannot be read or V-HACD gives no parts."""
    prm = dict(VHACD_DEFAULTS)
    prm.update(params or {})
    try:
        with open(path, "rb") as f:
            data = f.read()
    except OSError as exc:
        raise ConfigError(f"mesh {path!r}: cannot be decomposed: cannot read it ({exc})") from None
    key = cache_key(data, prm)
    places = cache_paths(path, key)
    for place in places:
        parts = _read_cache(place, key)
        if parts:
            return parts
    mesh = load_mesh(path)
    ext = np.ptp(np.asarray(mesh.vertices), axis=0)
    if ext.min() <= 1e-6 * max(float(ext.max()), 1e-12):
        raise ConfigError(f"mesh {path!r}: cannot be decomposed: it is flat (extents {ext.tolist()}), with no volume to fill; "
                          "give it a thickness, or use collision: hull")
    parts = _run_vhacd(path, mesh, prm)
    for place in places:
        if _write_cache(place, key, parts):
            break
    return parts


VHACD_TIMEOUT_S = 1200.0  # one decomposition; the shipped plate took about 400 s on a loaded 2-core machine

_VHACD_CHILD = "import json, sys, pybullet as pb; pb.vhacd(sys.argv[1], sys.argv[2], sys.argv[3], **json.loads(sys.argv[4]))"


def _run_vhacd(path: str, mesh, prm: Mapping[str, Any]) -> list[np.ndarray]:
    """PyBullet's V-HACD in a child process: a mesh that crashes it or runs it past
    ``VHACD_TIMEOUT_S`` is an error naming the file, and nothing it does to its own memory can
    reach the caller (an episode, a test worker)."""
    import subprocess
    import sys

    with tempfile.TemporaryDirectory(prefix="fgs_vhacd_") as tmp:
        src, out, log = (os.path.join(tmp, n) for n in ("in.obj", "out.obj", "log.txt"))
        # V-HACD reads OBJ only: any format trimesh reads goes through a plain OBJ
        with open(src, "w", encoding="utf-8") as f:
            f.writelines(f"v {x:.9g} {y:.9g} {z:.9g}\n" for x, y, z in np.asarray(mesh.vertices))
            f.writelines(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in np.asarray(mesh.faces))
        kw = {_PB_NAMES[k]: (int(v) if VHACD_RANGES[k][2] else float(v)) for k, v in prm.items()}
        try:
            done = subprocess.run([sys.executable, "-c", _VHACD_CHILD, src, out, log, json.dumps(kw)],
                                  capture_output=True, text=True, timeout=VHACD_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            raise ConfigError(f"mesh {path!r}: V-HACD did not finish in {VHACD_TIMEOUT_S:.0f} s; simplify the mesh, "
                              "lower vhacd.resolution, or use collision: hull") from None
        if done.returncode != 0:
            why = (done.stderr.strip().splitlines() or [f"exit status {done.returncode}"])[-1]
            raise ConfigError(f"mesh {path!r}: V-HACD failed ({why}); check that it is a closed surface, or use collision: hull")
        try:
            with open(out, encoding="utf-8") as f:
                parts = _parse_parts(f)
        except OSError:
            parts = []
    if not parts:
        raise ConfigError(
            f"mesh {path!r}: V-HACD made no convex parts of it (is it a closed surface with a volume?); "
            "repair the mesh, or use collision: hull"
        )
    return parts
