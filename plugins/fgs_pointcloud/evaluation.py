"""Ground truth for evaluating the point cloud against the simulator (benchmarks and tests)."""

from __future__ import annotations

import numpy as np

from fgs_pointcloud.geometry import backproject


def true_surfaces(env) -> dict[str, np.ndarray]:
    """Each object's visible surface in all observation cameras of a ``SimEnv``, noise-free.

    Reads the simulator's renderer and bodies (``_render``, ``_objects``, ``_cameras``); raises
    AttributeError when the env does not expose them.
    """
    out: dict[str, list] = {}
    for cam in env._cameras:
        _, depth, seg = env._render(cam)
        for name, o in env._objects.items():
            m = seg == o.body
            if m.any():
                out.setdefault(name, []).append(backproject(depth, cam, m)[0])
    return {k: np.concatenate(v) for k, v in out.items()}


def surface_iou(points: np.ndarray, truth: np.ndarray, tau: float = 0.01) -> tuple[float, float, float]:
    """(IoU, precision, recall) of a reconstructed point set against a true surface sample,
    both (N,3) metres: precision is the share of ``points`` within ``tau`` of ``truth``, recall
    the share of ``truth`` within ``tau`` of ``points``, IoU = 1 / (1/P + 1/R - 1) (the IoU of
    the two sets when each point stands for the surface within ``tau`` of it). Unlike an IoU
    of occupied voxels it does not depend on how densely either set samples the surface."""
    from scipy.spatial import cKDTree

    P = float((cKDTree(truth).query(points)[0] < tau).mean())
    R = float((cKDTree(points).query(truth)[0] < tau).mean())
    return 1.0 / (1.0 / max(P, 1e-9) + 1.0 / max(R, 1e-9) - 1.0), P, R


def object_ious(scene, env, tau: float = 0.01) -> dict[str, tuple[float, float, float]]:
    """``surface_iou`` of every simulated object (task objects and distractors) against the
    scene's object of its label; (0, 0, 0) unless exactly one object has that label."""
    truth = true_surfaces(env)
    labels = {n: o.label for n, o in env._objects.items()}
    out = {}
    for name, pts in truth.items():
        objs = [o for o in scene.objects if o.label == labels[name]]
        out[name] = surface_iou(np.asarray(objs[0].points), pts, tau) if len(objs) == 1 else (0.0, 0.0, 0.0)
    return out
