"""hydra/launcher=fgs_ray against Hydra's own conformance suite for launchers
(hydra.test_utils.launcher_common_tests, the suite every Hydra launcher plugin runs): sweeps of
one and two jobs, overrides, strict configs and a bad key, custom resolvers, and the apps of
its integration tests. One local Ray serves the whole module: the launcher joins a Ray that is
already running instead of starting its own."""

import pytest

ray = pytest.importorskip("ray", reason="the cluster extra: pip install 'forecast-gs[cluster]'")

from hydra.test_utils.launcher_common_tests import IntegrationTestSuite, LauncherTestSuite  # noqa: E402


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
    from fgs_core.commands import register_ray_launcher

    register_ray_launcher()


@pytest.mark.parametrize("launcher_name, overrides", [("fgs_ray", [])])
class TestFgsRayLauncher(LauncherTestSuite):
    pass
