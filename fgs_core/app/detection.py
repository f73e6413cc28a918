"""The detection stage: instance masks for frames that came without them.

The pipeline calls ``run_detection`` between ``observe`` and ``representation``. It decides
which frames need a detector (those without detections, or all of them with
``detection.replace_existing=true``), builds the vocabulary the detector may name instances
from, runs the detector, and returns the observation with the new detections plus a record
for ``episode.json``. Numpy only; the detector and labeller are whatever the config built.

A detector may also say what it took as the table and what it dropped, for ``detections.png``
(``fgs_core.app.detection_image``): the observation it returns carries, in
``metadata[GEOMETRY_KEY]`` (``"detection_geometry"``), a mapping with any of

* ``"table"``: ``{"point": [x, y, z], "normal": [nx, ny, nz], "polygon": [[x, y], ...] or
  None}``: the chosen table plane (world frame, metres, unit normal) and the outline of its
  extent (world xy, at the plane's height);
* ``"dropped_points"``: (N,3) world points it dropped as outside the table.

``run_detection`` keeps that entry in the observation it returns; nothing else reads it.
"""

from __future__ import annotations

import dataclasses
import re
from typing import Any, Sequence

from fgs_core.errors import ConfigError, ObservationError
from fgs_core.types import UNNAMED_PREFIX, Observation

__all__ = ["GEOMETRY_KEY", "detection_vocabulary", "frames_needing_detection", "run_detection", "detection_record", "unnamed_labels", "distinct_unnamed", "is_unnamed"]

GEOMETRY_KEY = "detection_geometry"


def frames_needing_detection(obs: Observation, replace_existing: bool = False) -> list[int]:
    """Indices of the frames the detector must fill: those without detections (all of them
    with ``replace_existing``)."""
    return [i for i, f in enumerate(obs.frames) if replace_existing or not tuple(f.detections or ())]


def _clean(word: str) -> str:
    return re.sub(r"\s+", " ", str(word).strip().lower())


def detection_vocabulary(obs: Observation, instruction: str, nouns: Sequence[str] = (), labels: Sequence[str] = ()) -> list[str]:
    """What a detector may name instances from, in order, without repeats: the instruction's
    ``nouns`` (from the grounder), the user's ``labels`` (``detection.labels``), then the
    observation's own vocabulary and synonyms (``obs.metadata``: a task's object names, a
    capture's label list)."""
    meta = dict(obs.metadata or {})
    words: list[str] = [*nouns, *labels, *list(meta.get("vocabulary") or [])]
    for name, syns in dict(meta.get("synonyms") or {}).items():
        words.append(name)
        words.extend(syns or [])
    out: list[str] = []
    for w in words:
        c = _clean(w)
        if c and c not in out:
            out.append(c)
    return out


_UNNAMED_RE = re.compile(rf"^{re.escape(UNNAMED_PREFIX)}(\d+)$")


def is_unnamed(label: str, bare: str = "object") -> bool:
    """Whether ``label`` says nothing named the object: ``object_<k>``, or the bare ``bare``."""
    return label == bare or bool(_UNNAMED_RE.match(label))


def distinct_unnamed(labels: Sequence[str], sizes: Sequence[float], bare: str = "object") -> list[str]:
    """``labels`` with every unnamed one made unique, the named ones unchanged.

    An ``object_<k>`` held by several entries stays with the largest (``sizes``: points,
    voxels; the first of equal ones) and the others take new numbers; a bare ``bare`` label
    (a representation's "no detection saw it") takes a new number too. New numbers follow the
    highest ``<k>`` among ``labels``, given in list order, so the labels are stable for a
    given detection (an instance the representation keeps whole keeps its detector's
    ``object_<instance id>``)."""
    labels = [str(v) for v in labels]
    nums = [int(m.group(1)) for m in map(_UNNAMED_RE.match, labels) if m]
    nxt = max(nums) + 1 if nums else 0
    keeper: dict[str, int] = {}
    for i, lab in enumerate(labels):
        if _UNNAMED_RE.match(lab) and (lab not in keeper or float(sizes[i]) > float(sizes[keeper[lab]])):
            keeper[lab] = i
    out = list(labels)
    for i, lab in enumerate(labels):
        if lab == bare or (_UNNAMED_RE.match(lab) and keeper[lab] != i):
            out[i] = f"{UNNAMED_PREFIX}{nxt}"
            nxt += 1
    return out


def _instance_labels(obs: Observation, frames: Sequence[int]) -> dict[int, str]:
    ids: dict[int, str] = {}
    for i in frames:
        for d in tuple(obs.frames[i].detections or ()):
            if d.instance_id >= 0:
                ids[int(d.instance_id)] = d.label
    return ids


def unnamed_labels(obs: Observation, frames: Sequence[int] | None = None) -> list[str]:
    """The labels of the cross-view instances (``instance_id`` >= 0) of ``frames`` (all when
    None) that nothing named (``object_<k>``), sorted."""
    return _unnamed(_instance_labels(obs, range(len(obs.frames)) if frames is None else frames))


def _unnamed(ids: dict[int, str]) -> list[str]:
    return sorted({lab for lab in ids.values() if lab.startswith(UNNAMED_PREFIX)})


def detection_record(obs: Observation, frames: Sequence[int], detector_name: str, vocabulary: Sequence[str]) -> dict:
    """What ``episode.json`` says about the stage: the frames it ran on, the instances found
    per frame with their labels, and how many instances stayed unnamed."""
    per_frame = []
    for i in frames:
        dets = tuple(obs.frames[i].detections or ())
        per_frame.append({"frame": i, "camera": obs.frames[i].camera.name, "labels": [d.label for d in dets]})
    ids = _instance_labels(obs, frames)
    unnamed = _unnamed(ids)
    return {
        "detector": detector_name,
        "frames": per_frame,
        "instances": len(ids) if ids else None,
        "unnamed": unnamed,
        "vocabulary": list(vocabulary),
    }


def run_detection(
    obs: Observation,
    detector: Any,
    instruction: str,
    *,
    nouns: Sequence[str] = (),
    labels: Sequence[str] = (),
    replace_existing: bool = False,
    needs_detections: bool = False,
    detector_name: str = "",
    available: Sequence[str] = (),
) -> tuple[Observation, dict | None]:
    """Fill the frames that need detections; returns ``(obs, record)``.

    Frames that already carry detections keep them unless ``replace_existing``. With no
    frame to fill, or no detector, the observation comes back unchanged and the record is
    None, except that a missing detector raises ``ConfigError`` (naming the ``available``
    detectors) when ``needs_detections``: the features stage cannot work without masks.
    """
    todo = frames_needing_detection(obs, replace_existing)
    if not todo:
        return obs, None
    if detector is None:
        if needs_detections:
            cams = ", ".join(obs.frames[i].camera.name for i in todo)
            raise ConfigError(
                f"frames of {cams} came without instance masks and no detector is configured; choose one with "
                f"detector=<name> (installed: {', '.join(available) or 'none'}), or '~features' to cluster "
                "the point cloud without labels"
            )
        return obs, None
    vocabulary = detection_vocabulary(obs, instruction, nouns, labels)
    detected = detector.detect(obs, vocabulary)
    if not isinstance(detected, Observation) or len(detected.frames) != len(obs.frames):
        raise ObservationError(
            f"detector {detector_name or type(detector).__name__} returned {type(detected).__name__} "
            f"with {len(getattr(detected, 'frames', ()))} frames for an observation of {len(obs.frames)}"
        )
    frames = list(obs.frames)
    for i in todo:
        frames[i] = dataclasses.replace(obs.frames[i], detections=tuple(detected.frames[i].detections or ()))
    out = dataclasses.replace(obs, frames=tuple(frames))
    geometry = dict(detected.metadata or {}).get(GEOMETRY_KEY)
    if geometry is not None:
        out = dataclasses.replace(out, metadata={**dict(obs.metadata or {}), GEOMETRY_KEY: geometry})
    return out, detection_record(out, todo, detector_name, vocabulary)
