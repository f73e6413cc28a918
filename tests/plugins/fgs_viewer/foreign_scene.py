"""A 3DGS PLY as another tool leaves one: y-down (COLMAP's frame, as nerfstudio and INRIA 3DGS
scenes often are), far from the origin, small (a 20 cm scene), SH degree 3, and a few
floaters metres away.

The scene, in its own z-up frame: a grey 20 x 20 cm floor, a 4 cm ball on it whose colour
depends on the view (red seen from +x, blue seen from -x: degree-1 coefficients, with small
degree-2 and 3 ones), and a green 3 cm cube beside the ball. The file's frame is that one
turned so its -y is up, shifted to ``OFFSET``.
"""

from __future__ import annotations

import numpy as np

from fgs_core.geometry.ply import write_vertices

SH_C0 = 0.28209479177387814
C1 = 0.4886025119029199  # sqrt(3 / (4 pi))
#: file frame <- scene frame (x stays, scene up +z becomes file -y)
R_FILE = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
OFFSET = np.array([3.0, 1.5, 6.0])
BALL = np.array([0.0, 0.0, 0.045])  # scene frame
BALL_R = 0.04


def scene_to_file(p: np.ndarray) -> np.ndarray:
    return np.asarray(p, float) @ R_FILE.T + OFFSET


def write_foreign_scene(path: str, seed: int = 0, floaters: int = 12) -> dict:
    """Write the scene to ``path``; returns what a test checks against: ``ball`` (file
    frame), ``n`` (Gaussians), ``n_scene`` (those not floaters), ``rest`` (45)."""
    rng = np.random.default_rng(seed)
    g = np.linspace(-0.1, 0.1, 40)
    fx, fy = np.meshgrid(g, g)
    floor = np.c_[fx.ravel(), fy.ravel(), np.zeros(fx.size)]
    d = rng.normal(size=(1500, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    ball = BALL + BALL_R * d
    c = rng.uniform(-0.015, 0.015, (500, 3))
    c[np.arange(500), rng.integers(0, 3, 500)] = rng.choice([-0.015, 0.015], 500)  # on the faces
    cube = c + [0.06, 0.05, 0.0151]
    far = rng.uniform(-3.0, 3.0, (floaters, 3))
    pts = np.concatenate([floor, ball, cube, far])
    n = len(pts)
    rgb = np.concatenate([np.full((len(floor), 3), 0.55), np.full((len(ball), 3), 0.5), np.tile([0.15, 0.75, 0.2], (len(cube), 1)),
                          np.full((floaters, 3), 0.8)])
    f_dc = (rgb - 0.5) / SH_C0
    rest = np.zeros((n, 3, 15))  # channel, basis 1..15
    b = slice(len(floor), len(floor) + len(ball))
    # basis 3 is -c1 x of the direction camera -> Gaussian: +c1 seen from +x (looking towards -x)
    rest[b, 0, 2] = 0.45 / C1
    rest[b, 2, 2] = -0.45 / C1
    rest[b, 1, 2] = -0.1 / C1
    rest[:, :, 3:] = rng.normal(0.0, 0.01, (n, 3, 12))  # degrees 2 and 3, small
    # x is the same axis in both frames, so the colour's dependence on x needs no turning
    log_s = np.log(np.concatenate([np.full((len(floor), 3), [0.003, 0.003, 0.0008]), np.full((len(ball), 3), 0.004),
                                   np.full((len(cube), 3), 0.0025), np.full((floaters, 3), 0.05)]))
    q = np.tile([np.sqrt(0.5), np.sqrt(0.5), 0.0, 0.0], (n, 1))  # w x y z of R_FILE: the scales are the scene's axes
    fp = scene_to_file(pts)
    props = {k: fp[:, i].astype(np.float32) for i, k in enumerate("xyz")}
    props.update({f"f_dc_{i}": f_dc[:, i].astype(np.float32) for i in range(3)})
    flat = rest.reshape(n, 45)
    props.update({f"f_rest_{i}": flat[:, i].astype(np.float32) for i in range(45)})
    props["opacity"] = np.full(n, 3.0, np.float32)
    props.update({f"scale_{i}": log_s[:, i].astype(np.float32) for i in range(3)})
    props.update({f"rot_{i}": q[:, i].astype(np.float32) for i in range(4)})
    write_vertices(path, props)
    return {"ball": scene_to_file(BALL), "n": n, "n_scene": n - floaters, "rest": 45,
            "ball_slice": b, "points": fp}
