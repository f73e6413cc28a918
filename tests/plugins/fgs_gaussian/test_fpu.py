"""The Gaussian fit and renders flush denormals while they run and give the calling thread its
own floating-point mode back: a mode left behind made scipy's KD-tree build recurse until the
stack overflowed, later in the same process (fgs_gaussian._fpu, the rasterizer's guard)."""

from __future__ import annotations

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from fgs_gaussian._fpu import flushed_denormals, flushes_denormals  # noqa: E402


def test_the_block_flushes_and_the_mode_comes_back_also_after_an_error():
    assert not flushes_denormals()
    with flushed_denormals():
        assert flushes_denormals()
    assert not flushes_denormals()
    with pytest.raises(RuntimeError):
        with flushed_denormals():
            raise RuntimeError("inside")
    assert not flushes_denormals()


def test_a_mode_the_caller_chose_is_kept():
    torch.set_flush_denormal(True)
    try:
        with flushed_denormals():
            pass
        assert flushes_denormals()  # the caller's own choice is given back, not the default
    finally:
        torch.set_flush_denormal(False)
    assert not flushes_denormals()


def test_a_fit_a_render_and_a_kernel_call_leave_the_thread_as_it_was(small_observation, small_cfg):
    from fgs_gaussian import _ext
    from fgs_gaussian.representation import GaussianRepresentation

    scene = GaussianRepresentation(**small_cfg).build(small_observation)
    assert not flushes_denormals()
    scene.render(small_observation.frames[0].camera)
    assert not flushes_denormals()
    # the kernel's own guard, called as the fit's optimiser calls it
    m = scene.model
    view = _ext.load().View()
    cam = small_observation.frames[0].camera
    K = np.asarray(cam.K, dtype=float)
    viewmat = torch.from_numpy(np.linalg.inv(np.asarray(cam.T_world_cam, dtype=float)))
    args = [torch.from_numpy(np.ascontiguousarray(a, dtype=np.float32)) for a in (m.means, m.quats, np.exp(m.log_scales),
                                                                                 1 / (1 + np.exp(-m.opacity_logits)), m.f_dc)]
    args[1] = torch.nn.functional.normalize(args[1], dim=-1)
    vals, depth, alpha = view.forward(*args, viewmat, K[0, 0], K[1, 1], K[0, 2], K[1, 2], cam.width, cam.height, 0.01)
    assert float(alpha.max()) > 0.5  # it rendered something
    view.backward(torch.ones_like(vals), torch.zeros_like(depth), torch.zeros_like(alpha))
    assert not flushes_denormals()
