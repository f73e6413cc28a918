"""`fgs capture` then `env=recorded` on the written capture forecasts what the sim run forecast.

The sim episode (env=sim, seed 0) and the recorded one (env=recorded on the capture of the same
seed) must ground the same task, and their selected candidates must put the object within
1 cm of each other; with lossless depth, at the same place. The shipped sample capture must load and ground too.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
SAMPLE = os.path.join(REPO, "docs", "examples", "sample_capture")


def _env():
    env = dict(os.environ)
    mods = [m for m in env.get("FGS_PLUGINS", "").split(",") if m]
    env["FGS_PLUGINS"] = ",".join(mods + ["fgs_recorded.plugin"])
    env["PYTHONPATH"] = os.pathsep.join([os.path.join(REPO, "plugins"), REPO, env.get("PYTHONPATH", "")])
    env.setdefault("HF_HUB_OFFLINE", "1")
    return env


def _fgs(*args, cwd):
    cmd = [sys.executable, "-c", "from fgs_core.app.cli import main; main()", *args]
    return subprocess.run(cmd, cwd=cwd, env=_env(), capture_output=True, text=True, timeout=400)


def _episode(overrides, run_dir, system):
    from hydra import compose, initialize_config_module
    from hydra.core.global_hydra import GlobalHydra

    from fgs_core.app.pipeline import build_components, run_episode

    GlobalHydra.instance().clear()
    with initialize_config_module(config_module="fgs_conf", version_base="1.3"):
        cfg = compose("config", overrides=overrides)
    GlobalHydra.instance().clear()
    comps = build_components(cfg)
    try:
        return run_episode(cfg, comps, int(cfg.seed), str(run_dir), system=system)
    finally:
        comps.close()


def _forecast_position(result) -> np.ndarray:
    """Where the selected candidate puts the moved object's centroid (world, metres)."""
    c = result.forecast.candidates[result.forecast.selected]
    centroid = np.asarray([o for o in result.scene["objects"] if o["id"] == c.object_id][0]["centroid"])
    return c.T[:3, :3] @ centroid + c.T[:3, 3]


@pytest.fixture(scope="module")
def system():
    from fgs_core.registry import build_plugin_system, register_configs

    s = build_plugin_system(extra_modules=["fgs_recorded.plugin"])
    register_configs(s)
    return s


@pytest.mark.sim
@pytest.mark.slow
# Seed 4 is one where the 16-bit depth's rounding changes the bowl's floor polygon (another
# vertex count and first vertex): the candidates must not move with it.
# The default representation (Gaussians) once; the point cloud on both seeds, faster.
@pytest.mark.parametrize("representation,seed", [("pointcloud", 0), ("pointcloud", 4), ("gaussian", 0)])
def test_capture_then_recorded_matches_the_sim_run(tmp_path, system, representation, seed):
    pytest.importorskip("pybullet")
    cap = tmp_path / "cap"
    proc = _fgs("capture", "task=apple_to_bowl", f"seed={seed}", f"hydra.run.dir={cap}", cwd=str(tmp_path))
    assert proc.returncode == 0, proc.stderr[-3000:]
    manifest = json.loads((cap / "capture.json").read_text())
    assert manifest["format"] == "fgs-capture" and len(manifest["cameras"]) == 3
    assert manifest["instruction"] and manifest["robot"]["positions"]

    # One thread: the Gaussian fit's multi-threaded gradient sums are not bit-reproducible,
    # and under a loaded test run that once changed which objects the two runs found.
    rep = [f"representation={representation}"] + (["representation.num_threads=1"] if representation == "gaussian" else [])
    sim = _episode(["task=apple_to_bowl", f"seed={seed}", "env=sim", *rep, "save_images=false"], tmp_path / "sim", system)
    rec = _episode(["task=apple_to_bowl", f"seed={seed}", "env=recorded", f"+observation={cap}", *rep], tmp_path / "rec", system)

    for run in (sim, rec):
        assert run.task_spec is not None, f"{run.failure_reason}: {run.error}"
    assert sim.instruction == rec.instruction == manifest["instruction"]
    a, b = sim.task_spec.to_json(), rec.task_spec.to_json()
    assert (a["object"], a["references"]) == (b["object"], b["references"])
    assert [(r["kind"], r["subject"], r["reference"]) for r in a["relations"]] == [(r["kind"], r["subject"], r["reference"]) for r in b["relations"]]
    assert sim.forecast.selected is not None and rec.forecast.selected is not None
    gap = float(np.linalg.norm(_forecast_position(sim) - _forecast_position(rec)))
    assert gap < 0.01, f"selected candidates {100 * gap:.2f} cm apart"
    assert rec.plan is not None and rec.plan.status == "ok"
    # A recording plans but never moves: either the pipeline skips execution for an env that
    # cannot execute, or the env's refusal is what stops the episode.
    assert rec.outcome is None or rec.outcome.details.get("executed") is False
    assert rec.failure_reason is None or "cannot execute" in (rec.error or "")
    assert not rec.success
    saved = json.loads((tmp_path / "rec" / "episode.json").read_text())
    assert saved["plan"]["status"] == "ok" and saved["selected"] == rec.forecast.selected
    if (representation, seed) != ("pointcloud", 0):
        return

    # With lossless depth (float32 .npy) nothing but float rounding separates the two runs:
    # the 16-bit PNG's 0.1 mm steps above are the only loss of the capture format.
    lossless = tmp_path / "cap_npy"
    proc = _fgs("capture", "task=apple_to_bowl", "seed=0", "+depth_format=npy", f"hydra.run.dir={lossless}", cwd=str(tmp_path))
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert (lossless / "depth" / "cam0.npy").is_file()
    exact = _episode(["task=apple_to_bowl", "seed=0", "env=recorded", f"+observation={lossless}", "save_images=false", "representation=pointcloud"], tmp_path / "exact", system)
    assert exact.forecast.selected == sim.forecast.selected
    assert float(np.linalg.norm(_forecast_position(sim) - _forecast_position(exact))) < 1e-4


def test_the_sample_capture_loads_and_grounds():
    from fgs_recorded.env import RecordedEnv

    env = RecordedEnv(observation=SAMPLE)
    obs = env.reset(0)
    assert len(obs.frames) == 3 and all(f.rgb.shape == (240, 320, 3) for f in obs.frames)
    assert obs.robot is not None and len(obs.robot.positions) == 6
    assert not obs.metadata["warnings"]
    total = sum(os.path.getsize(os.path.join(dp, f)) for dp, _, fs in os.walk(SAMPLE) for f in fs)
    assert total < 600_000
    labels = {d.label for f in obs.frames for d in f.detections}
    assert {"apple", "bowl"} <= labels
    assert "apple" in env.instruction(0) and "bowl" in env.instruction(0)
