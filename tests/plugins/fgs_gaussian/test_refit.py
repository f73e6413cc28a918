"""The refit of an updated scene (``fgs_gaussian.fit.refit``, ``sequence.refit_iterations``):
after the apple is moved in the world and the scene updated by the same transform, a few more
steps on the new views bring the rendering closer to them, with the same Gaussians and indices."""

import dataclasses

import numpy as np

from fgs_gaussian import synthetic
from fgs_gaussian.synthetic import psnr


def test_a_refit_on_the_new_views_brings_the_updated_scene_closer_and_keeps_its_gaussians(gt_scene, small_built, small_cfg):
    from fgs_core.app.sequence import RefitsScene
    from fgs_gaussian.representation import GaussianRepresentation

    rep = GaussianRepresentation(**small_cfg)
    assert isinstance(rep, RefitsScene)
    shift = np.array([0.0, 0.07, 0.0])  # the apple moved 7 cm in the world
    moved = dataclasses.replace(gt_scene, means=gt_scene.means + (gt_scene.instance == 0)[:, None] * shift)
    after = synthetic.render_observation(moved, synthetic.default_cameras(128, 96))
    apple = next(o for o in small_built.objects if o.label == "apple")
    T = np.eye(4)
    T[:3, 3] = shift
    updated = small_built.transform(apple.id, T)
    refitted = rep.refit(updated, after, 15)
    assert len(refitted.model) == len(updated.model) and [o.id for o in refitted.objects] == [o.id for o in updated.objects]
    assert all(np.array_equal(a.indices, b.indices) for a, b in zip(refitted.objects, updated.objects))
    before_db, after_db = psnr(updated, after), psnr(refitted, after)
    assert after_db > before_db + 0.3, (before_db, after_db)
    info = refitted.model.info["refit"]
    assert info["iterations"] == 15 and info["seconds"] > 0
    assert np.mean(info["psnr_views_after"]) > np.mean(info["psnr_views_before"])
    moved_apple = refitted.object(apple.id)
    assert np.allclose(moved_apple.points, np.asarray(refitted.model.means, float)[moved_apple.indices])
    assert np.array_equal(updated.model.means, small_built.transform(apple.id, T).model.means)  # the updated scene is untouched
