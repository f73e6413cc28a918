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
