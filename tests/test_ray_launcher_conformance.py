"""hydra/launcher=fgs_ray against Hydra's own conformance suite for launchers
(hydra.test_utils.launcher_common_tests, the suite every Hydra launcher plugin runs): sweeps of
one and two jobs, overrides, strict configs and a bad key, custom resolvers, and the apps of
its integration tests. One local Ray serves the whole module: the launcher joins a Ray that is
already running instead of starting its own."""

import pytest
import ray  # the cluster extra, in dev: CI runs these
from hydra.test_utils.launcher_common_tests import LauncherTestSuite


@pytest.fixture(scope="module", autouse=True)
def local_ray():
    import os

    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    ray.init(num_cpus=2, object_store_memory=100_000_000, include_dashboard=False)
    yield
    ray.shutdown()


@pytest.fixture(autouse=True)
def registered():
    """As fgs does before every Hydra app: Hydra's own scan of its plugin namespace misses the
    launcher in an editable install (and the suite's fixtures rescan between tests)."""
    from fgs_core.app.commands import register_ray_launcher

    register_ray_launcher()


@pytest.fixture(autouse=True)
def hydra_compat_version_base():
    """The suite's apps give no version_base, so they expect Hydra's compatibility defaults (a
    job runs in its own output folder); an earlier test in the same process that composed with
    version_base=None (as fgs does) leaves Hydra's process-wide version base at 1.3. Set it for
    each test, and put back what was there."""
    from hydra import version

    base = version.VersionBase.instance()
    saved = base.getbase()
    base.setbase(version.__compat_version__)
    yield
    base.version_base = saved


@pytest.mark.parametrize("launcher_name, overrides", [("fgs_ray", [])])
class TestFgsRayLauncher(LauncherTestSuite):
    pass


@pytest.mark.usefixtures("hydra_restore_singletons")
def test_a_job_that_exits_with_an_error_ends_the_sweep_in_one_line_and_is_not_retried(hydra_sweep_runner, tmpdir):
    """fgs's one-line errors end a job with sys.exit; in a Ray worker that would kill the worker,
    and Ray would run the job again three times. The launcher makes it the job's failure: the
    other job ends as usual, then the sweep raises the failure in one line."""
    import sys

    from hydra_plugins.fgs_ray_launcher.ray_launcher import RayLauncherError

    calls = tmpdir / "calls"

    def task(cfg):
        with open(calls, "a") as f:
            f.write(f"{cfg.a}\n")
        if cfg.a == 1:
            sys.exit(2)
        return cfg.a

    sweep = hydra_sweep_runner(calling_file=None, calling_module="hydra.test_utils.a_module", task_function=task,
                               config_path="configs", config_name="compose", overrides=["hydra/launcher=fgs_ray", "+a=0,1"],
                               temp_dir=tmpdir)
    with pytest.raises(RayLauncherError, match=r"job #1 \(\+a=1\) stopped with exit status 2; its error is printed above"):
        with sweep:
            pass
    assert sorted(calls.read_text("utf-8").split()) == ["0", "1"]  # each job ran once
