"""fgs_core.names_file: the names a person gave in ``fgs view RUN_DIR --name``, read back and
applied to a new observation of the same scene by nearest centroid."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from fgs_core.interfaces import ConfigError
from fgs_core.names_file import FORMAT, NameEntry, apply_names, instance_centroids, read_names, write_names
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
