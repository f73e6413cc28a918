"""Small synthetic RGB-D observations (Gaussian tabletops rendered by the kernel) shared by the
Gaussian representation's tests."""

import pytest

pytest.importorskip("torch")

from fgs_gaussian import synthetic  # noqa: E402

SMALL_CFG = dict(iterations=15, max_gaussians=12000, init_stride=1, init_voxel=0.004, min_cluster_size=15, densify=False,
                 num_threads=1)


@pytest.fixture(scope="session")
def small_cfg():
    """Options of a fast fit on the small observation."""
    return dict(SMALL_CFG)


@pytest.fixture(scope="session")
def gt_scene():
    return synthetic.make_scene(seed=1)


@pytest.fixture(scope="session")
def small_observation(gt_scene):
    return synthetic.render_observation(gt_scene, synthetic.default_cameras(128, 96))


@pytest.fixture(scope="session")
def small_built(small_observation):
    from fgs_gaussian.representation import GaussianRepresentation

    rep = GaussianRepresentation(**SMALL_CFG)
    return rep.build(small_observation)
