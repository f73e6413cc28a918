"""The example relation package in docs/examples/fgs-relation-centered: installed with pip, its
kind is grounded, sampled, scored and judged with no first-party file knowing it."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

EXAMPLE = Path(__file__).resolve().parents[2] / "docs" / "examples" / "fgs-relation-centered"


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """The example installed by pip (not editable) into a folder put on PYTHONPATH."""
    target = tmp_path_factory.mktemp("site")
    build = tmp_path_factory.mktemp("src")
    src = build / "pkg"
    import shutil

    shutil.copytree(EXAMPLE, src)  # pip builds in the source folder: keep the checkout clean
    subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--no-build-isolation", "--target", str(target), str(src)],
                   check=True)
    return {**os.environ, "PYTHONPATH": os.pathsep.join([str(target), os.environ.get("PYTHONPATH", "")])}


def _python(env, code):
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300)
    assert out.returncode == 0, out.stderr[-3000:]
    return out.stdout


def test_the_installed_kind_is_listed_with_its_distribution(installed):
    out = subprocess.run([sys.executable, "-m", "fgs_core.app.cli", "plugins", "--json"], capture_output=True, text=True, env=installed)
    assert out.returncode == 0, out.stderr
    rel = {r["kind"]: r for r in json.loads(out.stdout)["relations"]}
    assert rel["centered_on"]["distribution"] == "fgs-relation-centered" and rel["centered_on"]["judged"]
    assert rel["inside"]["distribution"] == "forecast-gs"


def test_the_llm_grounders_schema_and_prompt_offer_it_and_a_reply_using_it_validates(installed):
    out = _python(installed, """
import json
from fgs_core.testing import scenes
from fgs_grounders.llm import task_schema, system_prompt, validate_reply
kinds = task_schema()["properties"]["relations"]["items"]["properties"]["kind"]["enum"]
scene = scenes.make_tabletop_scene()
obj, rels, _, _ = validate_reply({"object": "apple_0", "object_phrase": "apple", "error": None, "relations": [
    {"kind": "centered_on", "reference": "bowl_0", "reference_phrase": "bowl", "side": None, "frame": None, "weight": None}]},
    scene, "put the apple centred in the bowl")
print(json.dumps({"kinds": kinds, "prompt": system_prompt(), "relation": rels[0].kind}))
""")
    got = json.loads(out)
    assert "centered_on" in got["kinds"] and "inside" in got["kinds"]
    assert '"centered_on": resting on the reference' in got["prompt"]
    assert got["relation"] == "centered_on"


def test_the_rule_grounder_reads_its_phrases_and_the_sampler_draws_from_its_region(installed):
    out = _python(installed, """
import json
import numpy as np
from fgs_core.testing import scenes
from fgs_grounders.rule import RuleGrounder
from fgs_samplers.region import target_region
from fgs_scorers.constraints import ConstraintsScorer
from fgs_core.types import Candidate
scene = scenes.make_tabletop_scene()
spec = RuleGrounder().ground("put the apple centred in the bowl", scene)
region, obj = target_region(scene, spec)
xy = region.map_unit(np.random.default_rng(0).random((64, 2)))
middle = region.center
from fgs_core.geometry.placement import yaw_transforms
def at(p):
    return Candidate("apple_0", yaw_transforms(obj.centroid, np.array([[p[0], p[1], region.rest_z]]), np.zeros(1))[0])
s_in, s_out = ConstraintsScorer().score(scene, spec, [at(middle), at(middle + [0.05, 0.0])])
print(json.dumps({"kinds": [r.kind for r in spec.relations], "region": region.kind, "r_max": region.r_max,
                  "far": float(np.max(np.linalg.norm(xy - region.center, axis=1))),
                  "e_in": s_in.terms["E_centered_on"], "e_out": s_out.terms["E_centered_on"]}))
""")
    got = json.loads(out)
    assert got["kinds"] == ["centered_on"]
    assert got["region"] == "band" and got["r_max"] == pytest.approx(0.015) and got["far"] <= 0.015 + 1e-9
    assert got["e_in"] < 0.005 and got["e_out"] > 0.03


def test_its_success_test_tells_centred_from_off_centre():
    sys.path.insert(0, str(EXAMPLE))
    try:
        from fgs_relation_centered.relation import CENTERED_ON

        from fgs_core.relations import FinalState

        region = {"kind": "cylinder", "center": [0.0, 0.0], "radius": 0.07, "z_floor": 0.006, "z_rim": 0.06}
        hull = np.array([[x, y, z] for x in (-0.04, 0.04) for y in (-0.04, 0.04) for z in (-0.035, 0.035)])
        ref = np.eye(4)
        ref[:3, 3] = [0.5, 0.1, 0.0]

        def state(dx):
            T = np.eye(4)
            T[:3, 3] = [0.5 + dx, 0.1, 0.04]
            return FinalState(T, hull, ref, hull, region)

        params = {"radius": 0.015, "tolerance": 0.005}
        assert CENTERED_ON.holds(state(0.01), params)
        assert not CENTERED_ON.holds(state(0.03), params)
    finally:
        sys.path.remove(str(EXAMPLE))
        sys.modules.pop("fgs_relation_centered.relation", None)
        sys.modules.pop("fgs_relation_centered", None)


@pytest.mark.slow
@pytest.mark.sim
def test_a_task_that_names_the_kind_runs_an_episode_judged_by_it(installed, tmp_path):
    out_dir = tmp_path / "run"
    out = subprocess.run(
        [sys.executable, "-m", "fgs_core.app.cli", "run", "hydra.searchpath=[pkg://fgs_relation_centered.conf]",
         "task=apple_centered_in_bowl", "representation=pointcloud", "save_scene=false", f"hydra.run.dir={out_dir}"],
        capture_output=True, text=True, env=installed, timeout=600,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    ep = json.loads((out_dir / "episode.json").read_text())
    assert [r["kind"] for r in ep["task_spec"]["relations"]] == ["centered_on"]
    assert ep["candidates"] and all("E_centered_on" in c["terms"] for c in ep["candidates"])
    assert ep["outcome_details"]["relation"] == "centered_on"
    # success is the simulator's measurement through the kind's own test: the apple's true
    # final centre within 2 cm of the bowl's middle
    centre = np.asarray(ep["final_position"])[:2]
    middle = np.asarray(ep["outcome_details"]["region"]["center_world"])[:2]
    assert ep["success"] == (np.linalg.norm(centre - middle) <= 0.02 and ep["outcome_details"]["stable"]) or not ep["outcome_details"]["stable"]
    assert ep["success"], ep["failure_reason"]
