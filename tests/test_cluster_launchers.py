"""The cluster launchers of docs/multirun.md, really run: one small grid through
``hydra/launcher=submitit_local`` (killed mid-way, then resumed) and through a local Ray
(``hydra/launcher=fgs_ray``, ``ray.init`` on this machine), pooled with ``fgs merge`` and set
trial by trial against the same grid run by the joblib launcher. Also: the SLURM and
Ray-cluster configs of the docs, validated without a cluster, and the line that names the
extra when a launcher is not installed."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FAST = ["save_images=false", "save_scene=false", "num_candidates=32", "representation=pointcloud"]
GRID = ["task=apple_to_bowl,cutter_to_box", *FAST]  # two jobs, about 4 s a trial once started
JOBLIB = ["hydra/launcher=joblib", "hydra.launcher.n_jobs=2"]
SUBMITIT = ["hydra/launcher=submitit_local", "hydra.launcher.timeout_min=20"]
RAY = ["hydra/launcher=fgs_ray", "hydra.launcher.init.num_cpus=2", "hydra.launcher.init.object_store_memory=100000000",
       "hydra.launcher.init.include_dashboard=false"]
EXTRA_LINE = "pip install 'forecast-gs[cluster]'"
ENV = {**os.environ, "RAY_USAGE_STATS_ENABLED": "0"}

# the fields of a trial that the launcher must not change (the rest are timings)
OUTCOME = ("seed", "task", "variant", "config_digest", "instruction", "success", "failure_reason", "selected", "ranking")
MEASURED = ("forecast_error_cm", "target_error_cm", "final_position")


def _fgs(*args: str) -> list[str]:
    return [sys.executable, "-m", "fgs_core.app.cli", *args]


def _bench(launcher: list[str], sweep_dir: Path, trials: int, first_seed: int = 0) -> list[str]:
    return _fgs("bench", "-m", *launcher, f"hydra.sweep.dir={sweep_dir}", f"trials={trials}", f"first_seed={first_seed}", *GRID)


def _run(cmd: list[str], timeout: float = 900) -> subprocess.CompletedProcess:
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=ENV, cwd=ROOT)
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-3000:]
    return out


def _lines(job_dir: Path) -> list[str]:
    """The complete lines of a job's results.jsonl (a kill mid-write leaves a torn last line,
    which the rerun cuts off and writes again)."""
    path = job_dir / "results.jsonl"
    text = path.read_text() if path.exists() else ""
    return text[: text.rfind("\n") + 1].splitlines()


def _jobs(sweep_dir: Path) -> dict[str, Path]:
    """The job directories of a sweep by task (job numbers follow the sweep's order)."""
    out = {}
    for d in sorted(p for p in sweep_dir.iterdir() if p.is_dir() and p.name.isdigit()):
        out[json.loads((d / "summary.json").read_text())["task"]] = d
    return out


def _trials(job_dir: Path) -> dict[int, dict]:
    rows = [json.loads(line) for line in _lines(job_dir)]
    by_seed = {r["seed"]: r for r in rows}
    assert len(by_seed) == len(rows), f"a seed written twice in {job_dir}"
    return by_seed


def _same_trial(a: dict, b: dict, where: str) -> None:
    for k in OUTCOME:
        assert a[k] == b[k], f"{where}: {k} {a[k]!r} != {b[k]!r}"
    for k in MEASURED:  # torch's thread count (Ray gives each task one) moves the last bits of a float
        assert a[k] == pytest.approx(b[k], rel=1e-9, abs=1e-12), f"{where}: {k} {a[k]!r} != {b[k]!r}"


def _same_summary(a: dict, b: dict, where: str) -> None:
    for k, v in b.items():
        if k in ("timings_s_median", "merged_from", "notes", "dir") or k not in a:
            continue
        if isinstance(v, float):
            assert a[k] == pytest.approx(v, rel=1e-9, abs=1e-12), f"{where}: {k}"
        else:
            assert a[k] == v, f"{where}: {k} {a[k]!r} != {v!r}"


def _same_grid(sweep_dir: Path, reference: dict, seeds: list[int], launcher: str) -> None:
    """Each job of ``sweep_dir`` holds exactly ``seeds``, each trial and the summary as the reference grid's."""
    from fgs_core.app.bench import summarize

    for task, d in _jobs(sweep_dir).items():
        got = _trials(d)
        assert sorted(got) == seeds
        for seed in seeds:
            _same_trial(got[seed], reference[task][seed], f"{launcher} {task} seed {seed}")
        _same_summary(json.loads((d / "summary.json").read_text()), summarize([reference[task][s] for s in seeds], task, "default"),
                      f"{launcher} {task}")


@pytest.mark.sim
@pytest.mark.slow
def test_submitit_local_killed_and_resumed_and_local_ray_give_the_joblib_grid(tmp_path):
    # the reference: seeds 0..3 of both tasks through the joblib launcher
    _run(_bench(JOBLIB, tmp_path / "joblib", trials=4))
    reference = {task: _trials(d) for task, d in _jobs(tmp_path / "joblib").items()}
    assert set(reference) == {"apple_to_bowl", "cutter_to_box"}

    # submitit_local, seeds 0 and 1: SIGKILL the whole launcher (its job processes too) once a
    # first trial is written, then the same command again
    sub = tmp_path / "submitit"
    proc = subprocess.Popen(_bench(SUBMITIT, sub, trials=2), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True, env=ENV, cwd=ROOT)
    deadline = time.time() + 600
    while time.time() < deadline and proc.poll() is None and not any(_lines(d) for d in sub.glob("[0-9]*")):
        time.sleep(0.2)
    os.killpg(proc.pid, signal.SIGKILL)  # as a lost node: no chance to clean up
    proc.wait()
    before = {d.name: _lines(d) for d in sub.glob("[0-9]*")}
    written = sum(len(v) for v in before.values())
    assert 1 <= written < 4, f"the kill came too late to be mid-way: {written} trials written"
    _run(_bench(SUBMITIT, sub, trials=2))
    for name, lines in before.items():  # the trials written before the kill are kept, not rerun
        assert _lines(sub / name)[: len(lines)] == lines
    _same_grid(sub, reference, [0, 1], "submitit_local")

    # a local Ray, seeds 2 and 3
    ray_dir = tmp_path / "ray"
    _run(_bench(RAY, ray_dir, trials=2, first_seed=2))
    _same_grid(ray_dir, reference, [2, 3], "fgs_ray")

    # the two grids pooled by fgs merge: the joblib grid's summaries, seeds 0..3
    _run(_fgs("merge", str(sub), str(ray_dir), "--out", str(tmp_path / "pooled")), timeout=300)
    pooled = {json.loads((p / "summary.json").read_text())["task"]: p for p in (tmp_path / "pooled").iterdir() if p.is_dir()}
    assert set(pooled) == set(reference)
    for task, d in _jobs(tmp_path / "joblib").items():
        merged = json.loads((pooled[task] / "summary.json").read_text())
        assert merged["seeds"] == [0, 1, 2, 3]
        _same_summary(merged, json.loads((d / "summary.json").read_text()), f"pooled {task}")


def _hidden(tmp_path: Path, *, submitit: bool = True, ray: bool = True) -> dict:
    """An environment in which Hydra's plugin namespace lacks the submitit launcher and/or
    ``import ray`` fails, as on a machine where the cluster extra was not installed: a
    ``hydra_plugins`` package of its own, first on the path, holding only the other plugins."""
    import importlib

    root = tmp_path / "hidden"
    (root / "hydra_plugins").mkdir(parents=True)
    (root / "hydra_plugins" / "__init__.py").write_text("")
    # modules, not attributes of the namespace package: Hydra's plugin scan may have put another
    # `hydra_plugins` object in sys.modules by now
    keep = [importlib.import_module("hydra_plugins.hydra_joblib_launcher"), importlib.import_module("hydra_plugins.fgs_ray_launcher")]
    if not submitit:
        keep.append(importlib.import_module("hydra_plugins.hydra_submitit_launcher"))
    for mod in keep:
        (root / "hydra_plugins" / mod.__name__.split(".")[-1]).symlink_to(Path(mod.__file__).parent)
    if ray:
        (root / "ray").mkdir()
        (root / "ray" / "__init__.py").write_text("raise ModuleNotFoundError(\"No module named 'ray'\", name='ray')\n")
    return {**ENV, "PYTHONPATH": os.pathsep.join([str(root), *filter(None, [os.environ.get("PYTHONPATH")])])}


@pytest.mark.parametrize("launcher", ["submitit_local", "submitit_slurm", "fgs_ray", "ray"])
def test_a_launcher_not_installed_gets_a_line_naming_the_extra(tmp_path, launcher):
    env = _hidden(tmp_path)
    out = subprocess.run(_fgs("bench", "-m", f"hydra/launcher={launcher}", "trials=1", f"hydra.sweep.dir={tmp_path / 'out'}"),
                         capture_output=True, text=True, timeout=300, env=env, cwd=tmp_path)
    assert out.returncode != 0
    lines = out.stderr.strip().splitlines()
    if launcher == "fgs_ray":  # the launcher is ours: Hydra's error is that Ray is missing
        assert "hydra/launcher=fgs_ray needs Ray, which is not installed" in out.stderr
    else:  # Hydra cannot find the launcher's config
        assert f"Could not find 'hydra/launcher/{launcher}'" in out.stderr
        assert "Traceback" not in out.stderr
    assert lines[-1].startswith(f"fgs: hydra/launcher={launcher} ") and lines[-1].endswith(EXTRA_LINE)
    assert sum(EXTRA_LINE in line for line in lines) == 1
    if launcher == "ray":
        assert "hydra/launcher=fgs_ray" in lines[-1]
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").rglob("results.jsonl"))


def test_an_installed_launcher_gets_no_added_line(tmp_path):
    """The same hidden environment with the submitit launcher kept: a failure of something else
    (an unknown task) is Hydra's error alone."""
    env = _hidden(tmp_path, submitit=False)
    out = subprocess.run(_fgs("bench", "-m", "hydra/launcher=submitit_local", "task=no_such_task", f"hydra.sweep.dir={tmp_path / 'out'}"),
                         capture_output=True, text=True, timeout=300, env=env, cwd=tmp_path)
    assert out.returncode != 0 and "no_such_task" in out.stderr
    assert EXTRA_LINE not in out.stderr


# The configs docs/multirun.md shows, checked as it tells users to check them.
SLURM = ["hydra/launcher=submitit_slurm", "hydra.launcher.partition=cpu", "hydra.launcher.cpus_per_task=2",
         "hydra.launcher.mem_gb=8", "hydra.launcher.timeout_min=60", "hydra.launcher.array_parallelism=16",
         "hydra.sweep.dir=/shared/fgs/multirun/table1"]
RAY_CLUSTER = ["hydra/launcher=fgs_ray", "hydra.launcher.init.address=auto", "hydra.launcher.remote.num_cpus=2",
               "hydra.sweep.dir=/shared/fgs/multirun/table1"]


def _launcher_cfg(overrides: list[str]) -> dict:
    import yaml

    out = _run(_fgs("bench", *overrides, "task=apple_to_bowl", "--cfg", "hydra", "-p", "hydra.launcher"), timeout=300)
    return yaml.safe_load(out.stdout.split("\n", 1)[1])  # after "# @package hydra.launcher"


def test_the_docs_slurm_config_composes_and_submitit_renders_its_sbatch_script(tmp_path, monkeypatch):
    """Hydra composes the docs' SLURM overrides (a misspelt key fails here), and submitit's own
    SLURM executor takes the parameters, as the launcher hands them over, and writes the sbatch
    script it would submit. No SLURM here: submitit looks for ``srun`` on the PATH before it
    builds anything, so an ``srun`` that is never run stands in for the cluster's."""
    import submitit
    from omegaconf import OmegaConf

    from hydra_plugins.hydra_submitit_launcher.config import BaseQueueConf

    cfg = _launcher_cfg(SLURM)
    assert cfg["_target_"].endswith("SlurmLauncher") and cfg["partition"] == "cpu" and cfg["cpus_per_task"] == 2
    (tmp_path / "bin").mkdir()
    (tmp_path / "bin" / "srun").write_text("#!/bin/sh\nexit 1\n")
    (tmp_path / "bin" / "srun").chmod(0o755)
    monkeypatch.setenv("PATH", f"{tmp_path / 'bin'}{os.pathsep}{os.environ['PATH']}")
    # what SlurmLauncher.launch does before it submits: the folder and max_num_timeout go to the
    # executor, the queue's common keys stay as they are, the others get the "slurm_" prefix
    cfg.pop("_target_")
    folder = tmp_path / "submitit"
    executor = submitit.AutoExecutor(cluster="slurm", folder=folder, slurm_max_num_timeout=cfg.pop("max_num_timeout"))
    cfg.pop("submitit_folder")
    cfg["name"] = "bench"  # ${hydra.job.name}, resolved when the job runs
    common = set(OmegaConf.structured(BaseQueueConf).keys())
    executor.update_parameters(**{k if k in common else f"slurm_{k}": v for k, v in cfg.items()})
    script = executor._executor._make_submission_file_text("python -m fgs_core.app.cli bench", "uid")
    for line in ("#SBATCH --partition=cpu", "#SBATCH --cpus-per-task=2", "#SBATCH --mem=8GB", "#SBATCH --time=60",
                 "#SBATCH --job-name=bench"):
        assert line in script, script
    with pytest.raises(NameError, match="partitions"):  # and it refuses what SLURM would not take
        executor.update_parameters(slurm_partitions="cpu")


def test_the_docs_ray_cluster_config_composes_and_ray_accepts_its_options():
    """The Ray-cluster overrides compose, and the launcher's dry path (Ray's own checks of the
    ray.init and remote options, no Ray started) takes them; a wrong option it refuses in one line."""
    from hydra_plugins.fgs_ray_launcher.ray_launcher import RayLauncher, RayLauncherError, check

    cfg = _launcher_cfg(RAY_CLUSTER)
    launcher = RayLauncher(init=cfg["init"], remote=cfg["remote"])
    assert launcher.init == {"address": "auto"} and launcher.remote == {"num_cpus": 2}
    check(launcher.init, launcher.remote)
    with pytest.raises(RayLauncherError, match="ray.init takes no adress"):
        check({"adress": "auto"}, {})
    with pytest.raises(RayLauncherError, match="num_cpuz"):
        check({}, {"num_cpuz": 2})
