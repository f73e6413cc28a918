"""fgs_core.app.names_file: the names a person gave in ``fgs view RUN_DIR --name``, read back and
applied to a new observation of the same scene by nearest centroid."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from fgs_core.app.names_file import FORMAT, NameEntry, apply_names, instance_centroids, read_names, write_names
from fgs_core.errors import ConfigError
from fgs_core.testing.frames import make_observation


def _unnamed(obs, with_ids: bool):
    """The observation with its detections renamed object_<k> (one k per shape), as a
    class-agnostic detector leaves them; with instance ids across views when ``with_ids``."""
    order = {"apple": 0, "bowl": 1, "sponge": 2}
    frames = []
    for f in obs.frames:
        dets = tuple(dataclasses.replace(d, label=f"object_{order[d.label]}", instance_id=order[d.label] if with_ids else -1)
                     for d in f.detections)
        frames.append(dataclasses.replace(f, detections=dets))
    return dataclasses.replace(obs, frames=tuple(frames))


@pytest.fixture(scope="module")
def observed():
    obs, _ = make_observation()
    return obs


def _labels(obs):
    return [[d.label for d in f.detections] for f in obs.frames]


def test_a_file_round_trips_and_bad_files_say_what_is_wrong(tmp_path):
    path = str(tmp_path / "names.json")
    entries = [NameEntry("object_0_0", "apple", (0.4, -0.1, 0.04)), NameEntry("object_2_0", "red mug", (0.6, 0.1, 0.05))]
    assert write_names(path, entries, source="/runs/a") == path
    doc = json.loads((tmp_path / "names.json").read_text())
    assert doc["format"] == FORMAT and doc["source"] == "/runs/a" and not (tmp_path / "names.json.tmp").exists()
    assert read_names(path) == entries
    with pytest.raises(ConfigError, match="no such file.*fgs view RUN_DIR --name"):
        read_names(str(tmp_path / "missing.json"))
    (tmp_path / "torn.json").write_text('{"format": "fgs-names/1", "na')
    with pytest.raises(ConfigError, match="not a readable JSON file"):
        read_names(str(tmp_path / "torn.json"))
    (tmp_path / "other.json").write_text('{"names": []}')
    with pytest.raises(ConfigError, match="not a names file"):
        read_names(str(tmp_path / "other.json"))
    for bad in ({"name": "", "centroid": [0, 0, 0]}, {"name": "apple", "centroid": [0, 0]}, {"name": "apple", "centroid": [0, "nan", 0]},
                {"centroid": [0, 0, 0]}):
        (tmp_path / "bad.json").write_text(json.dumps({"format": FORMAT, "names": [bad]}))
        with pytest.raises(ConfigError, match="entry 0 needs"):
            read_names(str(tmp_path / "bad.json"))


@pytest.mark.parametrize("with_ids", [True, False], ids=["across-views", "per-image"])
def test_names_go_to_the_instance_with_the_nearest_centroid(observed, with_ids):
    obs = _unnamed(observed, with_ids)
    groups, cents = instance_centroids(obs)
    assert len(groups) == (3 if with_ids else sum(len(f.detections) for f in obs.frames)) and np.isfinite(cents).all()
    true = _unnamed(observed, True)
    _, c3 = instance_centroids(true)
    # entries given a little off (a person named them on another run of the same scene)
    entries = [NameEntry("object_1", "bowl", tuple(c3[1] + [0.01, -0.005, 0.0])), NameEntry("object_0", "red apple", tuple(c3[0] + [0.0, 0.01, 0.0]))]
    out, rec = apply_names(obs, entries, match_m=0.04)
    expect = {"object_0": "red apple", "object_1": "bowl", "object_2": "object_2"}
    assert _labels(out) == [[expect[d.label] for d in f.detections] for f in obs.frames]
    assert rec["unmatched"] == [] and {a["name"] for a in rec["applied"]} == {"bowl", "red apple"}
    assert all(a["distance_m"] <= 0.04 for a in rec["applied"])
    assert all(d.confidence == 1.0 for f in out.frames for d in f.detections if d.label in ("bowl", "red apple"))
    assert _labels(obs)[0][0].startswith("object_")  # the input is not changed


def test_an_entry_far_from_everything_is_reported_never_guessed(observed):
    obs = _unnamed(observed, True)
    _, c = instance_centroids(obs)
    entries = [NameEntry("object_0", "apple", tuple(c[0])), NameEntry("object_9", "lemon", (0.3, 0.3, 0.05)),
               NameEntry("object_5", "second apple", tuple(c[0] + [0.005, 0, 0]))]
    out, rec = apply_names(obs, entries, match_m=0.04)
    assert [u["name"] for u in rec["unmatched"]] == ["lemon", "second apple"]  # one instance takes one name, the nearest
    assert rec["unmatched"][0]["nearest_m"] > 0.04
    assert sum(d.label == "apple" for f in out.frames for d in f.detections) == sum(d.label == "object_0" for f in obs.frames for d in f.detections)
    assert not any(d.label in ("lemon", "second apple") for f in out.frames for d in f.detections)
    with pytest.raises(ConfigError, match="name_match_m must be > 0"):
        apply_names(obs, entries, match_m=0)


# ----------------------------------------------------------------------------- added, split, merged


def _iou(a, b) -> float:
    a, b = np.asarray(a, bool), np.asarray(b, bool)
    return float((a & b).sum() / max((a | b).sum(), 1))


def _true_points(obs, truth, k: int, above: float = 0.006, every: int = 3):
    """Shape k's surface points from every view, above the table band (as the naming page
    selects them), thinned."""
    from fgs_core.geometry.points import backproject

    pts = np.concatenate([backproject(f.depth, f.camera, t == k)[0] for f, t in zip(obs.frames, truth)])
    return pts[pts[:, 2] > above][::every]


def _by_id(obs, iid):
    return {fi: d for fi, f in enumerate(obs.frames) for d in f.detections if d.instance_id == iid}


def test_added_split_and_merged_instances_round_trip_and_become_instances_in_every_view(tmp_path):
    from fgs_core.app.names_file import AddedEntry, MergedEntry, apply_edits, read_names_file
    from fgs_core.types import Detection

    obs0, truth = make_observation()
    apple, bowl, sponge = 0, 1, 2
    # what a detector left: the sponge missed, the bowl in two pieces (object_1, object_4), and
    # the apple merged with ... nothing yet: kept whole as object_0
    frames = []
    for f, t in zip(obs0.frames, truth):
        dets = [Detection(mask=t == apple, label="object_0", confidence=0.5, instance_id=0)] if (t == apple).any() else []
        if (t == bowl).any():
            cols = np.nonzero((t == bowl).any(axis=0))[0]
            half = np.zeros_like(t, bool)
            half[:, : (cols.min() + cols.max()) // 2] = True
            dets += [Detection(mask=(t == bowl) & half, label="object_1", confidence=0.5, instance_id=1),
                     Detection(mask=(t == bowl) & ~half, label="object_4", confidence=0.5, instance_id=4)]
        frames.append(dataclasses.replace(f, detections=tuple(d for d in dets if d.mask.any())))
    obs = dataclasses.replace(obs0, frames=tuple(frames))
    groups, cents = instance_centroids(obs)
    ids = sorted({d.instance_id for f in obs.frames for d in f.detections})
    c1, c4 = cents[ids.index(1)], cents[ids.index(4)]
    sponge_pts = _true_points(obs0, truth, sponge)
    path = str(tmp_path / "names.json")
    write_names(path, [NameEntry("object_0", "apple", tuple(cents[ids.index(0)]))], source="run",
                added=[AddedEntry("added_0", "Yellow  Sponge", sponge_pts, 0.008)],
                merged=[MergedEntry(("object_1", "object_4"), (tuple(c1), tuple(c4)), "bowl")])
    doc = read_names_file(path)
    assert [a.name for a in doc.added] == ["yellow sponge"] and doc.added[0].source is None
    assert np.allclose(doc.added[0].points, sponge_pts, atol=1e-5) and doc.merged[0].name == "bowl"
    assert read_names(path) == doc.names  # the old reader still reads the names

    out, rec = apply_edits(obs, doc.added, doc.merged)
    out, _ = apply_names(out, doc.names)
    # the added sponge: a new instance with a mask in every view that sees it, close to the truth
    new_id = rec["added"][0]["instance_id"]
    assert new_id == 5 and rec["added"][0]["took_from"] == []
    dets = _by_id(out, new_id)
    seen = [fi for fi, t in enumerate(truth) if (t == sponge).sum() > 50]
    assert sorted(dets) == seen and all(dets[fi].label == "yellow sponge" for fi in seen)
    assert min(_iou(dets[fi].mask, truth[fi] == sponge) for fi in seen) > 0.75
    # the bowl's two pieces: one instance, one detection per view, its whole mask
    assert rec["merged"][0]["instance_id"] == 1 and not _by_id(out, 4)
    bowls = [[d for d in f.detections if d.label == "bowl"] for f in out.frames]
    assert all(len(b) == 1 for b, t in zip(bowls, truth) if (t == bowl).any())
    assert min(_iou(b[0].mask, t == bowl) for b, t in zip(bowls, truth) if b) > 0.95
    assert {d.label for f in out.frames for d in f.detections} == {"apple", "bowl", "yellow sponge"}

    # a split: the apple and the sponge came as one instance; the person carved the sponge off it
    merged_frames = []
    for f, t in zip(obs0.frames, truth):
        m = (t == apple) | (t == sponge)
        merged_frames.append(dataclasses.replace(f, detections=(Detection(mask=m, label="object_0", confidence=0.5, instance_id=0),)))
    both = dataclasses.replace(obs0, frames=tuple(merged_frames))
    out, rec = apply_edits(both, [AddedEntry("split_0", None, sponge_pts, 0.008, source="object_0")])
    assert rec["added"][0]["took_from"] == ["object_0"] and rec["added"][0]["from"] == "object_0"
    rest, piece = _by_id(out, 0), _by_id(out, 1)
    assert all(piece[fi].label == "object_1" for fi in piece)  # unnamed: object_<its instance id>
    assert min(_iou(piece[fi].mask, truth[fi] == sponge) for fi in seen) > 0.75
    assert min(_iou(rest[fi].mask, truth[fi] == apple) for fi in rest) > 0.8


def test_bad_added_and_merged_entries_say_what_is_wrong(tmp_path):
    for bad, what in (({"added": [{"points": []}]}, "added entry 0 needs"), ({"added": [{"points": [[0, 0, 0]], "radius_m": 0}]}, "added entry 0"),
                      ({"merged": [{"centroids": [[0, 0, 0]]}]}, "merged entry 0 needs")):
        (tmp_path / "bad.json").write_text(json.dumps({"format": FORMAT, "names": [], **bad}))
        with pytest.raises(ConfigError, match=what):
            read_names(str(tmp_path / "bad.json"))
