"""Synthetic scenes and observations for tests of plugins (no simulator needed).

Everything is in the world frame of ``fgs_core.types``: table top at z = 0, robot base at the
origin, objects in front of it (x forward).
"""

from __future__ import annotations

import numpy as np

from fgs_core.types import Bounds, CameraInfo, Candidate, Relation, Scene, SceneObject, SupportSurface, TaskSpec

WORKSPACE = Bounds(lower=np.array([0.15, -0.45, -0.02]), upper=np.array([0.85, 0.45, 0.45]))


def sphere_points(center, radius: float, n: int = 400, rng: np.random.Generator | None = None) -> np.ndarray:
    """``n`` points on a sphere's surface (metres)."""
    rng = rng or np.random.default_rng(0)
    v = rng.normal(size=(n, 3))
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    return np.asarray(center, dtype=float) + radius * v


def box_points(center, size, n: int = 600, rng: np.random.Generator | None = None) -> np.ndarray:
    """``n`` points on the surface of an axis-aligned box of full extents ``size``."""
    rng = rng or np.random.default_rng(0)
    size = np.asarray(size, dtype=float)
    p = rng.uniform(-0.5, 0.5, size=(n, 3))
    axis = rng.integers(0, 3, size=n)
    sign = rng.choice([-0.5, 0.5], size=n)
    p[np.arange(n), axis] = sign
    return np.asarray(center, dtype=float) + p * size


def bowl_points(center_xy, radius: float = 0.08, height: float = 0.06, n: int = 800, rng: np.random.Generator | None = None) -> np.ndarray:
    """Points on an open bowl-like cylinder wall plus its floor, standing on the table."""
    rng = rng or np.random.default_rng(0)
    n_wall = int(n * 0.7)
    th = rng.uniform(0, 2 * np.pi, n_wall)
    z = rng.uniform(0.0, height, n_wall)
    wall = np.stack([radius * np.cos(th), radius * np.sin(th), z], axis=1)
    r = radius * np.sqrt(rng.uniform(0, 1, n - n_wall))
    th2 = rng.uniform(0, 2 * np.pi, n - n_wall)
    floor = np.stack([r * np.cos(th2), r * np.sin(th2), np.full(n - n_wall, 0.008)], axis=1)
    pts = np.concatenate([wall, floor])
    pts[:, :2] += np.asarray(center_xy, dtype=float)
    return pts


def circle_polygon(center_xy, radius: float, n: int = 16) -> np.ndarray:
    th = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return np.asarray(center_xy, dtype=float) + radius * np.stack([np.cos(th), np.sin(th)], axis=1)


def _obj(obj_id: str, label: str, points: np.ndarray, rgb, offset: int, supports=(), synonyms=()) -> SceneObject:
    colors = np.tile(np.asarray(rgb, dtype=float), (len(points), 1))
    return SceneObject(
        id=obj_id,
        label=label,
        points=points,
        colors=colors,
        indices=np.arange(offset, offset + len(points)),
        label_scores={label: 1.0, **{s: 0.9 for s in synonyms}},
        supports=tuple(supports),
    )


def make_tabletop_scene(distractor: bool = True, seed: int = 0) -> Scene:
    """An apple (r = 4 cm) at (0.5, 0.15), a bowl (r = 8 cm, 6 cm tall) at (0.5, -0.12), and
    optionally a red cube distractor at (0.38, 0.0). Table top at z = 0."""
    rng = np.random.default_rng(seed)
    apple = sphere_points([0.5, 0.15, 0.04], 0.04, rng=rng)
    bowl = bowl_points([0.5, -0.12], rng=rng)
    objects = [
        _obj("apple_0", "apple", apple, [0.8, 0.1, 0.1], 0),
        _obj(
            "bowl_0",
            "bowl",
            bowl,
            [0.9, 0.9, 0.85],
            len(apple),
            supports=[SupportSurface(polygon=circle_polygon([0.5, -0.12], 0.07), height=0.008, wall_height=0.052, kind="container")],
        ),
    ]
    if distractor:
        cube = box_points([0.38, 0.0, 0.025], [0.05, 0.05, 0.05], rng=rng)
        objects.append(_obj("cube_0", "cube", cube, [0.1, 0.2, 0.9], len(apple) + len(bowl)))
    return Scene(objects=objects, background=None, workspace=WORKSPACE, table_height=0.0)


def apple_in_bowl_task(scene: Scene | None = None) -> TaskSpec:
    """The grounded task 'put the apple in the bowl' over ``make_tabletop_scene``."""
    return TaskSpec(
        instruction="put the apple in the bowl",
        object_id="apple_0",
        reference_ids=("bowl_0",),
        relations=(Relation(kind="inside", subject="apple_0", reference="bowl_0"),),
    )


def over_reference(scene: Scene, task: TaskSpec, lift: float = 0.012) -> Candidate:
    """The candidate that moves the task's object straight over its reference's centroid
    (x, y) and ``lift`` metres up: on ``make_tabletop_scene``, the apple over the bowl, the
    planner suites' reachable candidate."""
    obj, ref = scene.object(task.object_id), scene.object(task.reference_id)
    T = np.eye(4)
    T[:2, 3] = ref.centroid[:2] - obj.centroid[:2]
    T[2, 3] = lift
    return Candidate(object_id=task.object_id, T=T)


def look_at_camera(name: str, eye, target, width: int = 160, height: int = 120, fov_deg: float = 60.0, pixel_centers: bool = False) -> CameraInfo:
    """A pinhole camera at ``eye`` looking at ``target`` (OpenCV frame, world z up). The
    principal point is the image centre, ``(W/2, H/2)``, or with ``pixel_centers`` the centre
    pixel's centre, ``((W-1)/2, (H-1)/2)``."""
    eye = np.asarray(eye, dtype=float)
    z = np.asarray(target, dtype=float) - eye
    z /= np.linalg.norm(z)
    up = np.array([0.0, 0.0, 1.0])
    x = np.cross(z, up)
    if np.linalg.norm(x) < 1e-6:
        x = np.array([1.0, 0.0, 0.0])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    T = np.eye(4)
    T[:3, :3] = np.stack([x, y, z], axis=1)
    T[:3, 3] = eye
    f = 0.5 * width / np.tan(np.radians(fov_deg) / 2)
    c = 0.5 if pixel_centers else 0.0
    K = np.array([[f, 0, width / 2 - c], [0, f, height / 2 - c], [0, 0, 1.0]])
    return CameraInfo(name=name, K=K, width=width, height=height, T_world_cam=T)


def make_packed_scene(pocket_deg: float | None = 75.0, seed: int = 0) -> Scene:
    """A crowded table: the bowl of ``make_tabletop_scene`` at (0.5, 0), 6 cm cubes (``cube_0``
    ...) every 30 degrees on a ring of radius 0.125 m about it (1.5 cm from its rim), but for
    those within 20 degrees of ``pocket_deg`` (degrees from +x; two at 75; None: the ring is
    closed), and
    the apple (r = 4 cm) far off at (0.3, 0.3). The pocket is the only place next to the bowl
    that the apple fits."""
    import math

    rng = np.random.default_rng(seed)
    apple = sphere_points([0.3, 0.3, 0.04], 0.04, rng=rng)
    bowl = bowl_points([0.5, 0.0], rng=rng)
    objects = [
        _obj("apple_0", "apple", apple, [0.8, 0.1, 0.1], 0),
        _obj("bowl_0", "bowl", bowl, [0.9, 0.9, 0.85], len(apple),
             supports=[SupportSurface(polygon=circle_polygon([0.5, 0.0], 0.07), height=0.008, wall_height=0.052, kind="container")]),
    ]
    offset, k = len(apple) + len(bowl), 0
    for a in range(0, 360, 30):
        if pocket_deg is not None and abs((a - pocket_deg + 180) % 360 - 180) < 20:
            continue
        th = math.radians(a)
        pts = box_points([0.5 + 0.125 * math.cos(th), 0.125 * math.sin(th), 0.03], [0.06, 0.06, 0.06], rng=rng)
        objects.append(_obj(f"cube_{k}", "cube", pts, [0.1, 0.2, 0.9], offset))
        offset += len(pts)
        k += 1
    return Scene(objects=objects, background=None, workspace=WORKSPACE, table_height=0.0)


def next_to_task(obj: str = "apple_0", ref: str = "bowl_0", **params) -> TaskSpec:
    """The grounded task 'put the apple next to the bowl'."""
    return TaskSpec(instruction="put the apple next to the bowl", object_id=obj, reference_ids=(ref,),
                    relations=(Relation(kind="next_to", subject=obj, reference=ref, params=dict(params)),))


def with_finite_table(scene: Scene, x=(0.15, 0.62), y=(-0.3, 0.3), step: float = 0.005, beside: bool = True,
                      seed: int = 0) -> Scene:
    """``scene`` on a finite table: a background of points on the rectangle ``x`` by ``y`` (m)
    at the table's height, none under the objects (no camera sees there), and, with ``beside``,
    a chair seat at the same height 4 cm past the table's far edge (x) and a floor 0.75 m below,
    both inside the workspace's x,y box. The workspace is unchanged: it reaches past the table."""
    rng = np.random.default_rng(seed)
    th = float(scene.table_height)
    gx, gy = np.meshgrid(np.arange(x[0], x[1], step), np.arange(y[0], y[1], step), indexing="ij")
    table = np.c_[gx.ravel(), gy.ravel()]
    for o in scene.objects:  # occluded under each object
        b = o.bounds
        table = table[~np.all((table >= b.lower[:2]) & (table <= b.upper[:2]), axis=1)]
    parts = [np.c_[table, th + rng.normal(0.0, 0.001, len(table))]]
    if beside:
        sx, sy = np.meshgrid(np.arange(x[1] + 0.04, x[1] + 0.16, step), np.arange(-0.15, 0.15, step), indexing="ij")
        parts.append(np.c_[sx.ravel(), sy.ravel(), np.full(sx.size, th)])
        fx, fy = np.meshgrid(np.arange(x[1], x[1] + 0.2, step), np.arange(y[0], y[1], step), indexing="ij")
        parts.append(np.c_[fx.ravel(), fy.ravel(), np.full(fx.size, th - 0.75)])
    pts = np.concatenate(parts)
    n0 = max((int(np.max(o.indices)) + 1 for o in scene.objects if len(o.indices)), default=0)
    background = SceneObject(id="background", label="background", points=pts, colors=np.full((len(pts), 3), 0.5),
                             indices=np.arange(n0, n0 + len(pts)))
    return Scene(objects=scene.objects, background=background, workspace=scene.workspace, table_height=th)
