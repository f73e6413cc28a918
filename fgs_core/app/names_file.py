"""Names a person gave to detected instances, kept in a file and applied to a later run.

``fgs view RUN_DIR --name`` lets a person name the instances of a saved run that nothing
named (``object_<k>``) and writes ``names.json`` into the run directory; ``fgs run ...
detection.names=RUN_DIR/names.json`` applies those names after the detection stage of a new
run of the same scene. The file (``FORMAT``)::

    {"format": "fgs-names/1", "source": "<run dir>",
     "names": [{"id": "object_0_0", "name": "apple", "centroid": [x, y, z]}, ...]}

``centroid``: the mean of the instance's points, metres, world frame. An entry is matched to
the instance of the new run whose centroid is nearest, within ``match_m``, each instance and
entry used at most once (nearest pairs first); entries without a match are reported, never
guessed. A person's name wins over a labeller's.

The page can also fix what the detector got wrong; the file then holds, besides ``names``::

    "added":  [{"id": "added_0", "name": "box" | null, "from": null | "object_3",
                "points": [[x, y, z], ...], "radius_m": 0.008}, ...],
    "merged": [{"ids": ["object_1", "object_2"], "centroids": [[x, y, z], ...], "name": "drill" | null}, ...]

An ``added`` entry is an instance of its own: a missed object a person selected (``from``
null), or the part of an instance they split off (``from`` its id). On the rerun its
``points`` (world, metres) are carved out of every view: the valid-depth pixels whose
back-projected point lies within ``radius_m`` of them, not below their lowest point, become a
new instance (a new ``instance_id``, the ``name`` or ``object_<id>``), taken from any
detection that held them. A ``merged`` entry joins the instances nearest each of its
``centroids`` (within ``match_m``, after the added ones are carved) into one, per view one
detection with the union of their masks, named ``name`` or keeping the first one's label.
``apply_edits`` does both, before ``apply_names``; the ``names`` entries' centroids are those
of the instances as the person left them (after their splits and merges). Numpy and scipy.
"""

from __future__ import annotations

import dataclasses
import json
import os
from typing import Any, Sequence

import numpy as np

from fgs_core.errors import ConfigError
from fgs_core.geometry.points import backproject
from fgs_core.safe_text import printable
from fgs_core.types import UNNAMED_PREFIX, Detection, Observation

__all__ = ["FORMAT", "NameEntry", "AddedEntry", "MergedEntry", "NamesFile", "read_names", "read_names_file", "write_names",
           "instance_centroids", "apply_names", "apply_edits"]

FORMAT = "fgs-names/1"


@dataclasses.dataclass(frozen=True)
class NameEntry:
    """One named instance: the id it had when named, the name, and its centroid (world, m)."""

    id: str
    name: str
    centroid: tuple[float, float, float]


@dataclasses.dataclass(frozen=True)
class AddedEntry:
    """An instance a person added (``source`` None) or split off instance ``source``: its
    points (M,3, world, m), carved from the views within ``radius_m`` of them; its name or None."""

    id: str
    name: str | None
    points: np.ndarray
    radius_m: float = 0.008
    source: str | None = None


@dataclasses.dataclass(frozen=True)
class MergedEntry:
    """Instances a person merged: the ids they had and their centroids (world, m), and the
    merged instance's name or None."""

    ids: tuple[str, ...]
    centroids: tuple[tuple[float, float, float], ...]
    name: str | None = None


@dataclasses.dataclass(frozen=True)
class NamesFile:
    """Everything a names file holds."""

    names: list[NameEntry]
    added: list[AddedEntry] = dataclasses.field(default_factory=list)
    merged: list[MergedEntry] = dataclasses.field(default_factory=list)


def _r(v: Any) -> float:
    return round(float(v), 5)


def write_names(path: str, entries: Sequence[NameEntry], source: str = "", added: Sequence[AddedEntry] = (),
                merged: Sequence[MergedEntry] = ()) -> str:
    """Write ``entries`` (and the ``added`` and ``merged`` instances) to ``path`` (atomically:
    a temporary file, then a rename); returns the path."""
    doc: dict[str, Any] = {
        "format": FORMAT,
        "source": source,
        "names": [{"id": e.id, "name": e.name, "centroid": [_r(v) for v in e.centroid]} for e in entries],
    }
    if added:
        doc["added"] = [{"id": a.id, "name": a.name, "from": a.source, "radius_m": _r(a.radius_m),
                         "points": [[_r(v) for v in p] for p in np.asarray(a.points, float).reshape(-1, 3)]} for a in added]
    if merged:
        doc["merged"] = [{"ids": list(m.ids), "centroids": [[_r(v) for v in c] for c in m.centroids], "name": m.name} for m in merged]
    from fgs_core.app.atomic import write_text

    return write_text(path, json.dumps(doc, indent=1) + "\n")


def read_names(path: str) -> list[NameEntry]:
    """The entries of a names file; ``ConfigError`` saying what is wrong with it otherwise."""
    return read_names_file(path).names


def _clean(name: Any, where: str = "detection.names") -> str | None:
    """A name of the file, normalised by ``fgs_core.safe_text.clean_text`` (lower-case; None when
    absent or empty); ``ConfigError`` for one holding a control character."""
    from fgs_core.safe_text import clean_text

    if name is None:
        return None
    return clean_text(name if isinstance(name, str) else str(name), f"name in {where}", ConfigError).lower() or None


def read_names_file(path: str) -> NamesFile:
    """The names, added and merged instances of a names file; ``ConfigError`` saying what is
    wrong with it otherwise."""
    where = f"detection.names={path}"
    if not os.path.isfile(path):
        raise ConfigError(f"{where}: no such file; write one with `fgs view RUN_DIR --name` (it saves RUN_DIR/names.json)")
    try:
        with open(path) as fh:
            doc = json.load(fh)
    except (OSError, ValueError) as exc:
        raise ConfigError(f"{where}: not a readable JSON file ({exc})") from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT or not isinstance(doc.get("names"), list):
        raise ConfigError(f"{where}: not a names file (expected an object with \"format\": \"{FORMAT}\" and a \"names\" list)")
    out: list[NameEntry] = []
    for k, e in enumerate(doc["names"]):
        try:
            name = _clean(e["name"], where) or ""
            c = tuple(float(v) for v in e["centroid"])
            if not name or len(c) != 3 or not all(np.isfinite(c)):
                raise ValueError
        except (KeyError, TypeError, ValueError):
            raise ConfigError(f"{where}: entry {k} needs a non-empty \"name\" and a finite 3-vector \"centroid\" (metres, world frame), got {e!r}") from None
        out.append(NameEntry(printable(e.get("id", f"entry_{k}")), name, c))  # type: ignore[arg-type]
    added: list[AddedEntry] = []
    for k, e in enumerate(doc.get("added") or []):
        try:
            pts = np.asarray(e["points"], float).reshape(-1, 3)
            radius = float(e.get("radius_m", 0.008))
            if not len(pts) or not np.all(np.isfinite(pts)) or not radius > 0:
                raise ValueError
        except (KeyError, TypeError, ValueError):
            raise ConfigError(f"{where}: added entry {k} needs \"points\", a non-empty list of finite [x, y, z] (metres, world frame), "
                              "and a \"radius_m\" > 0") from None
        added.append(AddedEntry(printable(e.get("id", f"added_{k}")), _clean(e.get("name"), where), pts, radius,
                                None if e.get("from") is None else printable(e["from"])))
    merged: list[MergedEntry] = []
    for k, e in enumerate(doc.get("merged") or []):
        try:
            cs = tuple(tuple(float(v) for v in c) for c in e["centroids"])
            if len(cs) < 2 or not all(len(c) == 3 and all(np.isfinite(c)) for c in cs):
                raise ValueError
        except (KeyError, TypeError, ValueError):
            raise ConfigError(f"{where}: merged entry {k} needs \"centroids\", two or more finite [x, y, z] (metres, world frame)") from None
        ids = tuple(printable(i) for i in (e.get("ids") or [f"part_{j}" for j in range(len(cs))]))
        merged.append(MergedEntry(ids, cs, _clean(e.get("name"), where)))  # type: ignore[arg-type]
    return NamesFile(out, added, merged)


def _groups(obs: Observation) -> tuple[list[list[tuple[int, int]]], list[int | None]]:
    """The detections of one physical instance, as (frame, detection) index pairs, and each
    group's scope: those sharing an ``instance_id`` >= 0 form one group (scope None: the whole
    observation); a detection with id -1 (a per-image detector) is a group of its own, scoped
    to its frame."""
    by_id: dict[int, list[tuple[int, int]]] = {}
    alone: list[list[tuple[int, int]]] = []
    scopes: list[int | None] = []
    for fi, frame in enumerate(obs.frames):
        for di, d in enumerate(frame.detections or ()):
            if d.instance_id >= 0:
                by_id.setdefault(int(d.instance_id), []).append((fi, di))
            else:
                alone.append([(fi, di)])
                scopes.append(fi)
    return [by_id[k] for k in sorted(by_id)] + alone, [None] * len(by_id) + scopes


def instance_centroids(obs: Observation) -> tuple[list[list[tuple[int, int]]], np.ndarray]:
    """The observation's instances (see ``_groups``) and the centroid of each one's masked,
    valid-depth pixels back-projected to the world frame ((K,3), NaN for an instance with no
    valid pixel)."""
    groups, _ = _groups(obs)
    cents = np.full((len(groups), 3), np.nan)
    for k, members in enumerate(groups):
        pts = [backproject(obs.frames[fi].depth, obs.frames[fi].camera, np.asarray(obs.frames[fi].detections[di].mask, bool))[0]
               for fi, di in members]
        pts = [p for p in pts if len(p)]
        if pts:
            cents[k] = np.concatenate(pts).mean(axis=0)
    return groups, cents


def apply_names(obs: Observation, entries: Sequence[NameEntry], match_m: float = 0.04) -> tuple[Observation, dict[str, Any]]:
    """Relabel the instances of ``obs`` that ``entries`` name (see the module doc); returns the
    observation and a record: ``applied`` (one ``{id, name, was, distance_m}`` per match) and
    ``unmatched`` (the entries no instance was within ``match_m`` of, with the nearest distance)."""
    if not float(match_m) > 0:
        raise ConfigError(f"detection.name_match_m must be > 0 metres, got {match_m}")
    groups, cents = instance_centroids(obs)
    scopes = _groups(obs)[1]
    E = np.array([e.centroid for e in entries], float).reshape(-1, 3)
    D = np.linalg.norm(cents[:, None, :] - E[None, :, :], axis=2) if len(groups) and len(E) else np.zeros((len(groups), len(E)))
    D = np.where(np.isfinite(D), D, np.inf)
    # nearest pairs first; cross-view instances (scope None) before per-image detections
    pairs = sorted(((scopes[i] is not None, D[i, j], i, j) for i in range(D.shape[0]) for j in range(D.shape[1]) if D[i, j] <= match_m))
    used_i: set[int] = set()
    used_j: set[tuple[int | None, int]] = set()  # (scope, entry): an entry names one instance, or one detection per frame
    global_j: set[int] = set()
    frames = [list(f.detections or ()) for f in obs.frames]
    applied = []
    for _, dist, i, j in pairs:
        if i in used_i or j in global_j or (scopes[i], j) in used_j:
            continue
        used_i.add(i)
        used_j.add((scopes[i], j))
        if scopes[i] is None:
            global_j.add(j)
        fi, di = groups[i][0]
        was = frames[fi][di].label
        for fi, di in groups[i]:
            frames[fi][di] = dataclasses.replace(frames[fi][di], label=entries[j].name, confidence=1.0)
        applied.append({"id": entries[j].id, "name": entries[j].name, "was": was, "distance_m": round(float(dist), 4)})
    unmatched = [
        {"id": e.id, "name": e.name, "nearest_m": None if not D.shape[0] or not np.isfinite(D[:, j].min()) else round(float(D[:, j].min()), 4)}
        for j, e in enumerate(entries) if not any(jj == j for _, jj in used_j)
    ]
    out = dataclasses.replace(obs, frames=tuple(dataclasses.replace(f, detections=tuple(d)) for f, d in zip(obs.frames, frames)))
    return out, {"applied": applied, "unmatched": unmatched, "match_m": float(match_m)}


def _carve(obs: Observation, entry: AddedEntry, instance_id: int, min_px: int) -> tuple[list[list], list[int], list[str]]:
    """The detections of every frame after carving ``entry`` out as instance ``instance_id``,
    the pixels it got per frame and the labels of the detections it took pixels from."""
    from scipy.spatial import cKDTree

    pts = np.asarray(entry.points, float).reshape(-1, 3)
    tree = cKDTree(pts)
    floor = float(pts[:, 2].min()) - 0.5 * float(entry.radius_m)
    label = entry.name or f"{UNNAMED_PREFIX}{instance_id}"
    frames, counts, took = [], [], []
    for frame in obs.frames:
        dets = list(frame.detections or ())
        world, pix = backproject(frame.depth, frame.camera)
        near = np.zeros(len(pix), bool)
        if len(pix):
            cand = world[:, 2] >= floor
            d, _ = tree.query(world[cand], distance_upper_bound=float(entry.radius_m))
            near[np.flatnonzero(cand)[np.isfinite(d)]] = True
        H, W = np.asarray(frame.depth).shape
        mask = np.zeros(H * W, bool)
        mask[pix[near]] = True
        mask = mask.reshape(H, W)
        if int(mask.sum()) < min_px:
            frames.append(dets)
            counts.append(0)
            continue
        kept = []
        for d in dets:
            m = np.asarray(d.mask, bool)
            if (m & mask).any():
                took.append(d.label)
                m = m & ~mask
                if not m.any():
                    continue
                d = dataclasses.replace(d, mask=m)
            kept.append(d)
        kept.append(Detection(mask=mask, label=label, confidence=1.0 if entry.name else 0.5, instance_id=instance_id))
        frames.append(kept)
        counts.append(int(mask.sum()))
    return frames, counts, sorted(set(took))


def apply_edits(obs: Observation, added: Sequence[AddedEntry] = (), merged: Sequence[MergedEntry] = (), match_m: float = 0.04,
                min_px: int = 20) -> tuple[Observation, dict[str, Any]]:
    """Carve the ``added`` instances out of the views, then join the ``merged`` ones (see the
    module doc); returns the observation and a record: ``added`` (one ``{id, name,
    instance_id, pixels, took_from}`` per entry; ``pixels`` per frame, all 0 when its points
    met no view, the instance then not made) and ``merged`` (``{ids, name, instance_id}``, or
    ``unmatched`` with the nearest distance of each centroid). ``min_px``: fewer pixels in a
    view give it no mask there."""
    if not float(match_m) > 0:
        raise ConfigError(f"detection.name_match_m must be > 0 metres, got {match_m}")
    ids = [int(d.instance_id) for f in obs.frames for d in (f.detections or ()) if d.instance_id >= 0]
    next_id = max(ids) + 1 if ids else 0
    rec_added, rec_merged = [], []
    for entry in added:
        frames, counts, took = _carve(obs, entry, next_id, int(min_px))
        made = any(counts)
        rec_added.append({"id": entry.id, "name": entry.name, "instance_id": next_id if made else None, "pixels": counts,
                          "took_from": took, **({"from": entry.source} if entry.source else {})})
        if made:
            obs = dataclasses.replace(obs, frames=tuple(dataclasses.replace(f, detections=tuple(d)) for f, d in zip(obs.frames, frames)))
            next_id += 1
    for entry in merged:
        groups, cents = instance_centroids(obs)
        D = np.linalg.norm(cents[:, None, :] - np.asarray(entry.centroids, float)[None], axis=2) if len(groups) else np.zeros((0, len(entry.centroids)))
        D = np.where(np.isfinite(D), D, np.inf)
        chosen: list[int] = []
        for j in range(D.shape[1]):
            order = [i for i in np.argsort(D[:, j]) if D[i, j] <= match_m and i not in chosen]
            if order:
                chosen.append(int(order[0]))
        if len(chosen) < 2 or len(chosen) < D.shape[1]:
            near = [None if not D.shape[0] else round(float(D[:, j].min()), 4) for j in range(D.shape[1])]
            rec_merged.append({"ids": list(entry.ids), "name": entry.name, "unmatched": True, "nearest_m": near})
            continue
        first = groups[chosen[0]]
        fi0, di0 = first[0]
        d0 = obs.frames[fi0].detections[di0]
        target = int(d0.instance_id) if d0.instance_id >= 0 else next_id
        if d0.instance_id < 0:
            next_id += 1
        label = entry.name or d0.label
        members = {(fi, di) for k in chosen for fi, di in groups[k]}
        frames = []
        for fi, f in enumerate(obs.frames):
            dets = list(f.detections or ())
            mine = [d for di, d in enumerate(dets) if (fi, di) in members]
            rest = [d for di, d in enumerate(dets) if (fi, di) not in members]
            if mine:
                mask = np.logical_or.reduce([np.asarray(d.mask, bool) for d in mine])
                conf = 1.0 if entry.name else max(float(d.confidence) for d in mine)
                rest.append(Detection(mask=mask, label=label, confidence=conf, instance_id=target))
            frames.append(dataclasses.replace(f, detections=tuple(rest)))
        obs = dataclasses.replace(obs, frames=tuple(frames))
        rec_merged.append({"ids": list(entry.ids), "name": label, "instance_id": target})
    return obs, {"added": rec_added, "merged": rec_merged}
