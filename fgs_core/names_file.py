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
guessed. A person's name wins over a labeller's. Numpy only.
"""

from __future__ import annotations

import dataclasses
import json
import os
from typing import Any, Sequence

import numpy as np

from fgs_core.interfaces import ConfigError
from fgs_core.types import Observation

__all__ = ["FORMAT", "NameEntry", "read_names", "write_names", "instance_centroids", "apply_names"]

FORMAT = "fgs-names/1"


@dataclasses.dataclass(frozen=True)
class NameEntry:
    """One named instance: the id it had when named, the name, and its centroid (world, m)."""

    id: str
    name: str
    centroid: tuple[float, float, float]


def write_names(path: str, entries: Sequence[NameEntry], source: str = "") -> str:
    """Write ``entries`` to ``path`` (atomically: a temporary file, then a rename); returns the path."""
    doc = {
        "format": FORMAT,
        "source": source,
        "names": [{"id": e.id, "name": e.name, "centroid": [round(float(v), 5) for v in e.centroid]} for e in entries],
    }
    tmp = f"{path}.tmp"
    with open(tmp, "w") as fh:
        json.dump(doc, fh, indent=1)
        fh.write("\n")
    os.replace(tmp, path)
    return path


def read_names(path: str) -> list[NameEntry]:
    """The entries of a names file; ``ConfigError`` saying what is wrong with it otherwise."""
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
            name = " ".join(str(e["name"]).split()).lower()
            c = tuple(float(v) for v in e["centroid"])
            if not name or len(c) != 3 or not all(np.isfinite(c)):
                raise ValueError
        except (KeyError, TypeError, ValueError):
            raise ConfigError(f"{where}: entry {k} needs a non-empty \"name\" and a finite 3-vector \"centroid\" (metres, world frame), got {e!r}") from None
        out.append(NameEntry(str(e.get("id", f"entry_{k}")), name, c))  # type: ignore[arg-type]
    return out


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
    from fgs_core.geometry import backproject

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
