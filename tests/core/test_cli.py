"""The fgs command's contract that needs no simulator: help, listing, clear errors."""

import json
import os
import subprocess
import sys

import pytest

FGS = [sys.executable, "-m", "fgs_core.app.cli"]


def fgs(*args, env=None, cwd=None):
    return subprocess.run([*FGS, *args], capture_output=True, text=True, env={**os.environ, **(env or {})}, cwd=cwd, timeout=300)


def test_top_level_help_lists_the_commands():
    out = fgs("--help")
    assert out.returncode == 0
    for cmd in ["run", "bench", "merge", "report", "ground", "plugins"]:
        assert cmd in out.stdout


@pytest.mark.parametrize("cmd", ["run", "bench", "ground", "merge", "report", "plugins"])
def test_every_command_has_help(cmd):
    out = fgs(cmd, "--help")
    assert out.returncode == 0, out.stderr
    assert "usage" in out.stdout.lower()


def test_unknown_command_is_a_clear_error():
    out = fgs("rnu")
    assert out.returncode != 0 and "unknown command 'rnu'" in out.stderr and "run" in out.stderr


def test_plugins_lists_every_kind_with_its_distribution():
    out = fgs("plugins", "--json")
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    kinds = {c["kind"] for c in data["components"]}
    assert kinds == {"env", "detector", "labeller", "features", "representation", "grounder", "sampler", "scorer", "selector", "planner"}
    assert all(c["distribution"] == "forecast-gs" for c in data["components"])


def test_unknown_component_names_the_valid_choices(tmp_path):
    out = fgs("run", "planner=plako", f"hydra.run.dir={tmp_path}")
    assert out.returncode != 0
    assert "plako" in out.stderr and "placo" in out.stderr
    assert "Traceback" not in out.stderr


def test_typo_in_an_override_is_a_clear_error(tmp_path):
    out = fgs("run", "seeed=3", f"hydra.run.dir={tmp_path}")
    assert out.returncode != 0 and "seeed" in out.stderr and "Traceback" not in out.stderr


def test_report_of_an_empty_directory_is_a_clear_error(tmp_path):
    out = fgs("report", str(tmp_path))
    assert out.returncode != 0 and "no summary.json" in out.stderr


def test_options_and_overrides_may_come_in_any_order():
    from fgs_core.app.cli import _options_then_overrides

    assert _options_then_overrides(["a=1", "-m", "b=2", "--cfg", "job", "c=3"]) == ["-m", "--cfg", "job", "a=1", "b=2", "c=3"]
    assert _options_then_overrides(["--info", "x=1"]) == ["--info", "x=1"]


def test_cfg_job_prints_the_composed_config_after_overrides():
    out = fgs("run", "experiment=oracle", "--cfg", "job")
    assert out.returncode == 0, out.stderr
    assert "variant: oracle" in out.stdout


@pytest.mark.sim
def test_the_oracle_is_refused_outside_the_simulator_before_any_episode(tmp_path):
    sample = os.path.join(os.path.dirname(__file__), "..", "..", "docs", "examples", "sample_capture")
    out = fgs("run", "env=recorded", f"observation={os.path.abspath(sample)}", "selector=oracle", f"hydra.run.dir={tmp_path}")
    assert out.returncode != 0 and "oracle" in out.stderr and "Traceback" not in out.stderr
    assert not (tmp_path / "episode.json").exists()


def test_merge_of_an_empty_directory_is_a_clear_error(tmp_path):
    out = fgs("merge", str(tmp_path), "--out", str(tmp_path / "pooled"))
    assert out.returncode != 0 and "no results.jsonl" in out.stderr and "Traceback" not in out.stderr


def test_the_episode_line_says_what_a_run_did():
    from fgs_core.app.cli import episode_summary
    from fgs_core.types import EpisodeResult, Outcome, Plan

    def result(**kw):
        r = EpisodeResult(task="apple_to_bowl", seed=3, instruction="put the apple in the bowl")
        r.timings_s = {"total": 2.5}
        for k, v in kw.items():
            setattr(r, k, v)
        return r

    ok = result(outcome=Outcome(success=True, forecast_error_cm=0.123), plan=Plan(status="ok"))
    assert episode_summary(ok) == "apple_to_bowl seed 3: success; instruction 'put the apple in the bowl'; forecast error 0.12 cm; 2.5 s"
    failed = result(outcome=Outcome(success=False, failure_reason="outside_target"), failure_reason="outside_target")
    assert "seed 3: failure (outside_target);" in episode_summary(failed)
    recorded = result(outcome=Outcome(success=False, details={"executed": False, "measured": False}), plan=Plan(status="ok"))
    line = episode_summary(recorded)
    assert "plan ok; not executed" in line and "failure" not in line and "forecast error" not in line
    real_arm = result(outcome=Outcome(success=False, details={"executed": True, "measured": False}), plan=Plan(status="ok"))
    assert "plan ok; executed, not measured" in episode_summary(real_arm)
    grounding = result(failure_reason="grounding")
    assert "failure (grounding)" in episode_summary(grounding)


def test_the_episode_is_named_after_what_the_observation_shows():
    from fgs_core.app.pipeline import observed_task
    from fgs_core.types import Observation

    def obs(meta):
        return Observation(frames=(), robot=None, workspace=None, metadata=meta)

    assert observed_task(obs({"source": "sim", "task": "cutter_to_box"}), "apple_to_bowl") == "cutter_to_box"
    assert observed_task(obs({"source": "/data/captures/kitchen_01/", "task": None}), "apple_to_bowl") == "kitchen_01"
    assert observed_task(obs({"source": "/data/captures/kitchen_01", "task": "banana_on_box"}), "apple_to_bowl") == "banana_on_box"
    assert observed_task(obs({}), "apple_to_bowl") == "apple_to_bowl"


@pytest.mark.parametrize("override, message", [
    ("num_candidates=0", "num_candidates=0: candidates to forecast must be at least 1"),
    ("num_candidates=-3", "num_candidates=-3"),
    ("max_plan_attempts=0", "max_plan_attempts=0: candidates to try planning for must be at least 1"),
    ('instruction=""', 'instruction="" is empty'),
    ("seed=-1", "seed=-1: the trial index must be at least 0"),
])
def test_values_that_mean_nothing_are_refused_before_anything_runs(tmp_path, override, message):
    out = fgs("run", override, f"hydra.run.dir={tmp_path}")
    assert out.returncode == 2 and f"fgs: error: {message}" in out.stderr, out.stderr[-500:]
    assert not (tmp_path / "episode.json").exists()


@pytest.mark.parametrize("args, line", [
    (["run", "seed=abc"], "fgs: error: seed=abc: Value 'abc' of type 'str' could not be converted to Integer (option seed of RootConfig)"),
    (["bench", "trials=abc"], "fgs: error: trials=abc: Value 'abc' of type 'str' could not be converted to Integer"),
    (["run", "planner.dt=abc"], "fgs: error: planner.dt=abc: Value 'abc' of type 'str' could not be converted to Float (option planner.dt of"),
    (["run", "env.near_m=[1,2]"], "fgs: error: env.near_m=[1,2]: Value '[1, 2]' of type 'list' could not be converted to Float"),
    (["run", "-m", "seed=1,abc", "task=apple_to_bowl,cutter_to_box"], "fgs: error: seed=abc: Value 'abc'"),  # a sweep's values too
    (["run", "planner=plako"], "fgs: error: In 'config': Could not find 'planner/plako'; available options in 'planner': ompl, placo, placo_ompl"),
])
def test_a_value_hydra_cannot_compose_is_one_line_naming_the_key(tmp_path, args, line):
    out = fgs(*args, f"hydra.run.dir={tmp_path}", f"hydra.sweep.dir={tmp_path / 'sweep'}")
    assert out.returncode == 2 and out.stderr.strip().startswith(line) and len(out.stderr.strip().splitlines()) == 1, out.stderr[-600:]
    assert not os.listdir(tmp_path)


def test_a_users_error_inside_a_stage_is_one_line_without_error_error(tmp_path):
    (tmp_path / "empty").mkdir()
    out = fgs("run", "env=recorded", f"observation={tmp_path / 'empty'}", f"hydra.run.dir={tmp_path / 'run'}")
    assert out.returncode == 2
    last = out.stderr.strip().splitlines()[-1]
    assert last.startswith("fgs: error: no observation loader recognises") and "error: error" not in last
    assert "traceback" not in last
