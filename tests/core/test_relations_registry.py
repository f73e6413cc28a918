"""The relation registry: kinds come from plugins through the ``fgs_relations`` hook."""

import numpy as np
import pytest

from fgs_core.errors import ConfigError
from fgs_core.registry import build_plugin_system
from fgs_core.relations import (
    Param,
    RelationKind,
    check_kinds,
    placement_kinds,
    primary_relation,
    relation_kind,
    relation_kinds,
    relation_plugins,
    validate_relation,
)
from fgs_core.types import Relation, TaskSpec


def _zero(cand, ref, p, ctx):
    return np.zeros(len(cand))


def test_first_party_kinds_are_registered_by_their_plugin_like_any_other():
    kinds = relation_kinds()
    assert set(relation_plugins().values()) == {"fgs_relations.plugin"}
    assert kinds["inside"].support == "inside" and kinds["on"].support == "on"
    assert kinds["left_of"].direction == "left" and kinds["behind"].direction == "back"
    assert not kinds["upright"].needs_reference
    assert set(placement_kinds()) == {"inside", "on"}
    assert {k for k, v in kinds.items() if v.holds is None} == {"aligned_with"}  # every other kind can be a task's goal


def test_an_unknown_kind_is_refused_naming_the_registered_ones():
    with pytest.raises(ConfigError, match=r"unknown relation kind\(s\) \['insde'\] \(did you mean 'inside'\?\); registered kinds: inside, on"):
        check_kinds(["insde"])
    with pytest.raises(ConfigError, match="registered kinds"):
        validate_relation(Relation("levitating", "a", "b"))


def test_a_plugin_module_adds_a_kind_that_resolves_and_validates():
    system = build_plugin_system(extra_modules=["relation_plugin_fixture"])
    kinds = relation_kinds(system)
    assert "far_from_base" in kinds and "inside" in kinds
    assert relation_plugins(system)["far_from_base"] == "relation_plugin_fixture"
    assert relation_kind("far_from_base", system).params["distance"].default == 0.5
    assert "far_from_base" not in relation_kinds()  # the process-wide system is not touched


def test_two_plugins_registering_one_kind_is_an_error_naming_both():
    system = build_plugin_system(extra_modules=["relation_plugin_clash"])
    with pytest.raises(ConfigError, match="'inside' registered twice: by fgs_relations.plugin and by relation_plugin_clash"):
        relation_kinds(system)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"kind": "Left Of"}, "lower-case identifier"),
        ({"energy": None}, "energy must be a function"),
        ({"support": "under"}, "support must be None, 'inside' or 'on'"),
        ({"direction": "up", "params": {"frame": Param("robot", "-", "frame")}}, "direction must be None or one of"),
        ({"direction": "left"}, "needs a 'frame' parameter"),
        ({"params": {"gap": 0.1}}, "must be a fgs_core.relations.Param"),
        ({"support": "on", "needs_reference": False}, "needs one"),
    ],
)
def test_a_malformed_kind_is_refused_when_it_is_defined(kwargs, message):
    args = {"kind": "my_kind", "summary": "s", "energy": _zero, **kwargs}
    with pytest.raises(ConfigError, match=message):
        RelationKind(**args)


def test_primary_relation_prefers_a_kind_with_a_support():
    near = Relation("near", "a", "c")
    on = Relation("on", "a", "b")
    task = TaskSpec("t", "a", ("c", "b"), (near, on))
    assert primary_relation(task) is on
    assert primary_relation(TaskSpec("t", "a", ("c",), (near,))) is near
    assert primary_relation(TaskSpec("t", "a", (), (Relation("upright", "a"),))) is None


def test_configured_relation_params_reach_every_grounded_relation_of_their_kind():
    from fgs_core.relations import with_configured_params
    from fgs_core.types import TaskSpec

    task = TaskSpec("put a next to b", "a", ("b",), (Relation("next_to", "a", "b", {}), Relation("near", "a", "b", {"max_gap": 0.1})))
    out = with_configured_params(task, {"next_to": {"max_gap": 0.06}, "near": {"max_gap": 0.2, "min_gap": 0.01}})
    assert out.relations[0].params == {"max_gap": 0.06}
    assert out.relations[1].params == {"max_gap": 0.1, "min_gap": 0.01}  # the relation's own value wins
    assert with_configured_params(task, None) is task


@pytest.mark.parametrize("configured,needle", [
    ({"nextto": {"max_gap": 0.1}}, "registered: inside, on"),
    ({"next_to": {"min_gap": 0.1}}, "min_gap 0.1 m is above max_gap 0.04"),
    ({"left_of": {"side": "up"}}, None),  # an unknown parameter: a warning, not an error
    ({"near": 3}, "must map parameter names"),
])
def test_configured_relation_params_are_checked(configured, needle):
    from fgs_core.relations import check_configured_params

    if needle is None:
        with pytest.warns(UserWarning, match="unknown parameter 'side'"):
            check_configured_params(configured)
        return
    with pytest.raises(ConfigError, match=needle):
        check_configured_params(configured)


def test_a_misnamed_relation_in_the_config_stops_the_run_before_anything_is_built(tmp_path):
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-m", "fgs_core.app.cli", "run", "+relations.nextto.max_gap=0.06", f"hydra.run.dir={tmp_path}"],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode != 0
    assert "relations.nextto" in out.stderr and "registered:" in out.stderr
    assert not (tmp_path / "episode.json").exists()
