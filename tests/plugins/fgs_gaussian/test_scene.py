"""The Gaussian scene: conformance suite, objects, query, editing, rendering."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from fgs_core.testing import RepresentationSuite
from fgs_core.types import make_transform


class TestGaussianRepresentation(RepresentationSuite):
    @pytest.fixture
    def component(self, small_cfg):
        from fgs_gaussian.representation import GaussianRepresentation

        return GaussianRepresentation(**small_cfg)

    @pytest.fixture
    def observation(self, small_observation):
        return small_observation

    @pytest.fixture
    def built(self, small_built):  # fitted once per session
        return small_built


def _precision_recall(obj, gt_scene, label, tol=0.012):
    """Fraction of the object's points within ``tol`` of the true object, and fraction of the
    true object's upper half (seen by the cameras) within ``tol`` of the object's points. The
    true objects are 4 mm Gaussian blobs: the observed surface lies a few mm off their centres."""
    from scipy.spatial import cKDTree

    truth = gt_scene.means[gt_scene.instance == gt_scene.labels.index(label)]
    precision = float(np.mean(cKDTree(truth).query(obj.points)[0] < tol))
    upper = truth[truth[:, 2] > np.median(truth[:, 2])]
    recall = float(np.mean(cKDTree(obj.points).query(upper)[0] < tol))
    return precision, recall


def test_objects_found_with_labels_and_supports(small_built, gt_scene):
    labels = sorted(o.label for o in small_built.objects)
    assert labels == ["apple", "block", "bowl"]
    bowl = small_built.object("bowl_0")
    assert bowl.supports and bowl.supports[0].kind == "container"
    s = bowl.supports[0]
    assert s.height < 0.03 and 0.025 < s.wall_height < 0.08  # a hemispherical bowl: its floor is curved
    assert not small_built.object("apple_0").supports
    apple = small_built.object("apple_0")
    assert apple.label_scores["apple"] > 0.8 and list(apple.label_scores)[0] == "apple"
    # the object's points are its Gaussians' means; the table is background
    assert np.allclose(apple.points, small_built.model.means[apple.indices])
    assert np.all(apple.points[:, 2] > 0.0)
    bg = small_built.background
    assert len(np.intersect1d(bg.indices, apple.indices)) == 0
    assert np.median(bg.points[:, 2]) < 0.005
    for o in small_built.objects:
        precision, recall = _precision_recall(o, gt_scene, o.label)
        assert precision > 0.85 and recall > 0.75, (o.id, precision, recall)


def test_transform_moves_means_and_rotates_covariances(small_built):
    obj = small_built.object("apple_0")
    R = Rotation.from_euler("z", 40, degrees=True).as_matrix()
    T = make_transform(R, [0.1, 0.05, 0.0])
    before = small_built.model.means.copy()
    moved = small_built.transform("apple_0", T)
    idx = obj.indices
    assert np.allclose(moved.model.means[idx], before[idx] @ R.T + T[:3, 3], atol=1e-5)
    assert np.array_equal(small_built.model.means, before)  # original untouched

    def cov(model, i):
        Rq = Rotation.from_quat(model.quats[i][[1, 2, 3, 0]]).as_matrix()
        S = np.diag(np.exp(model.log_scales[i]) ** 2)
        return Rq @ S @ Rq.T

    i = idx[0]
    assert np.allclose(cov(moved.model, i), R @ cov(small_built.model, i) @ R.T, atol=1e-9)
    other = small_built.object("bowl_0").indices
    assert np.array_equal(moved.model.means[other], before[other])
    with pytest.raises(ValueError, match="rigid"):
        small_built.transform("apple_0", np.diag([2.0, 1, 1, 1]))
    with pytest.raises(KeyError):
        small_built.transform("pear_0", np.eye(4))


def test_render_of_a_moved_object_shows_it_elsewhere(small_built, small_observation):
    cam = small_observation.frames[0].camera
    r0 = small_built.render(cam)
    i0 = r0.object_ids.index("apple_0")
    moved = small_built.transform("apple_0", make_transform(None, [0.0, 0.2, 0.0]))
    r1 = moved.render(cam)
    m0, m1 = r0.instance == i0, r1.instance == r1.object_ids.index("apple_0")
    assert m0.sum() > 50 and m1.sum() > 50
    c0 = np.argwhere(m0).mean(0)
    c1 = np.argwhere(m1).mean(0)
    assert np.linalg.norm(c1 - c0) > 10  # pixels
    # rendered depth on the object is close to the observed depth
    f = small_observation.frames[0]
    ok = m0 & np.isfinite(f.depth)
    assert np.median(np.abs(r0.depth[ok] - f.depth[ok])) < 0.005


def test_query_uses_feature_similarity(small_built):
    q = small_built.query("bowl")
    assert max(q, key=q.get) == "bowl_0"
    assert all(0.0 <= v <= 1.0 for v in q.values())


def test_query_with_text_embeddings(small_observation, small_cfg):
    pytest.importorskip("fgs_features.text")
    from fgs_features.sim_detector import SimDetectorFeatures
    from fgs_gaussian.representation import GaussianRepresentation

    fx = SimDetectorFeatures(text_encoder="hash")
    feats = [fx.extract(f) for f in small_observation.frames]
    scene = GaussianRepresentation(**{**small_cfg, "iterations": 3}).build(small_observation, feats)
    q = scene.query("the bowl")
    assert max(q, key=q.get) == "bowl_0"
    q = scene.query("a green block")
    assert max(q, key=q.get) == "block_0"


def test_a_text_query_on_features_of_another_space_falls_back_to_the_labels(small_observation, small_cfg):
    # no feature extractor: the features are one-hot labels of the detections (3 dimensions),
    # which a text encoder's 384-dimensional embedding cannot be compared with
    pytest.importorskip("fgs_features.text")
    from fgs_gaussian.representation import GaussianRepresentation

    scene = GaussianRepresentation(**{**small_cfg, "iterations": 3, "text_encoder": "hash"}).build(small_observation)
    q = scene.query("bowl")
    assert max(q, key=q.get) == "bowl_0" and all(0.0 <= v <= 1.0 for v in q.values())


def _labelled_model(points_by_label: dict[str, np.ndarray], vocabulary: tuple[str, ...]):
    """A model whose Gaussians carry one-hot features of their label ('' for none)."""
    from fgs_gaussian.model import GaussianModel

    pts = np.concatenate(list(points_by_label.values())).astype(np.float32)
    feats = np.concatenate([np.tile(np.eye(len(vocabulary))[vocabulary.index(k)] if k else np.zeros(len(vocabulary)), (len(v), 1))
                            for k, v in points_by_label.items()]).astype(np.float32)
    n = len(pts)
    return GaussianModel(
        means=pts, quats=np.tile([1.0, 0, 0, 0], (n, 1)).astype(np.float32), log_scales=np.full((n, 3), np.log(0.003), np.float32),
        opacity_logits=np.full(n, 3.0, np.float32), f_dc=np.zeros((n, 3), np.float32), features=feats,
        feature_basis=np.eye(len(vocabulary), dtype=np.float32), vocabulary=vocabulary, text_embeddings=np.eye(len(vocabulary), dtype=np.float32),
    )


def test_a_container_floor_within_the_table_noise_joins_the_container_and_a_ring_hole_does_not():
    """A box's base 2 mm above the table (under the height cut) is the box's, and a patch of it
    above the cut is no second box; the table seen through a tape roll's hole is not the
    roll's, though it lies inside the roll's hull."""
    from fgs_core.types import Bounds
    from fgs_gaussian.scene import extract_objects

    g = np.stack(np.meshgrid(np.arange(0.0, 0.2, 0.005), np.arange(0.0, 0.12, 0.005), indexing="ij"), -1).reshape(-1, 2)
    rim = g[(g[:, 0] < 0.01) | (g[:, 0] > 0.185) | (g[:, 1] < 0.01) | (g[:, 1] > 0.105)]
    walls = np.concatenate([np.c_[rim, np.full(len(rim), z)] for z in np.arange(0.005, 0.06, 0.005)])
    # the base 2 mm up, but for a patch 4.5 mm up (noise): above the cut, cut off from the walls
    patch = (np.abs(g[:, 0] - 0.1) <= 0.02) & (np.abs(g[:, 1] - 0.06) <= 0.02)
    floor = np.c_[g, np.where(patch, 0.0045, 0.002)]
    th = np.linspace(0, 2 * np.pi, 60, endpoint=False)
    ring = np.concatenate([np.c_[0.45 + r * np.cos(th), 0.05 + r * np.sin(th), np.full(60, z)] for r in (0.03, 0.0375, 0.045) for z in np.arange(0.004, 0.03, 0.004)])
    hole = np.stack(np.meshgrid(np.arange(0.43, 0.47, 0.005), np.arange(0.03, 0.07, 0.005), indexing="ij"), -1).reshape(-1, 2)
    hole = np.c_[hole, np.full(len(hole), 0.001)]
    model = _labelled_model({"box": np.concatenate([walls, floor]), "tape": ring, "": hole}, ("box", "tape"))
    objects, background = extract_objects(model, Bounds((-0.1, -0.1, -0.05), (0.6, 0.3, 0.3)), 0.0)
    assert sorted(o.label for o in objects) == ["box", "tape"], [o.id for o in objects]
    by_label = {o.label: o for o in objects}
    box_floor = np.nonzero(np.isclose(model.means[:, 2], 0.002) | np.isclose(model.means[:, 2], 0.0045))[0]
    assert np.mean(np.isin(box_floor, by_label["box"].indices)) > 0.5  # all but a 1 cm band along the walls
    hole_idx = np.arange(len(model.means) - len(hole), len(model.means))
    assert not np.isin(hole_idx, by_label["tape"].indices).any()
    assert np.isin(hole_idx, background).all()


def _sphere(center, radius, spacing=0.004):
    n = int(4 * np.pi * radius**2 / spacing**2)
    k = np.arange(n) + 0.5
    phi, theta = np.arccos(1 - 2 * k / n), np.pi * (1 + 5**0.5) * k  # a Fibonacci sphere
    return np.asarray(center) + radius * np.stack([np.cos(theta) * np.sin(phi), np.sin(theta) * np.sin(phi), np.cos(phi)], 1)


def _frame_of_points(camera, groups: dict[str, np.ndarray], labels=None):
    """An RGBDFrame of point sets seen by ``camera``: a z-buffered depth image (each point
    covers 3x3 pixels) and one detection per named set (its visible pixels), labelled by its
    name or by ``labels`` (one per set)."""
    from fgs_core.types import Detection, RGBDFrame

    K, T = np.asarray(camera.K), np.linalg.inv(np.asarray(camera.T_world_cam))
    H, W = camera.height, camera.width
    depth = np.full((H, W), np.inf)
    owner = np.full((H, W), -1)
    names = list(groups)
    for gi, name in enumerate(names):
        pc = groups[name] @ T[:3, :3].T + T[:3, 3]
        u = np.round(K[0, 0] * pc[:, 0] / pc[:, 2] + K[0, 2]).astype(int)
        v = np.round(K[1, 1] * pc[:, 1] / pc[:, 2] + K[1, 2]).astype(int)
        for du in (-1, 0, 1):
            for dv in (-1, 0, 1):
                uu, vv = np.clip(u + du, 0, W - 1), np.clip(v + dv, 0, H - 1)
                for a, b, z in zip(vv, uu, pc[:, 2]):
                    if z < depth[a, b]:
                        depth[a, b], owner[a, b] = z, gi
    depth[~np.isfinite(depth)] = 0.0
    labels = list(labels) if labels is not None else names
    dets = tuple(Detection(mask=owner == gi, label=labels[gi]) for gi in range(len(names)))
    return RGBDFrame(rgb=np.zeros((H, W, 3), np.uint8), depth=depth.astype(np.float32), camera=camera, detections=dets)


def test_a_patch_with_another_label_joins_its_object_but_an_apple_in_a_bowl_stays_apart():
    """A wrong label can claim a patch of an apple (a second 'cup' on its surface) while the
    apple's detection covers the whole apple: the patch is the apple's. An apple resting in a
    bowl has its own detection and stays its own object."""
    from fgs_core.types import Bounds
    from fgs_gaussian.scene import extract_objects
    from fgs_gaussian.synthetic import look_at

    bowl = _sphere([0.5, 0.0, 0.08], 0.075)
    bowl = bowl[(bowl[:, 2] < 0.07) & (bowl[:, 2] > 0.01)]  # an open shell
    apple = _sphere([0.5, 0.0, 0.05], 0.035)
    apple = apple[apple[:, 2] > 0.035]  # the part above the bowl's base
    patch = (apple[:, 0] - 0.5) > 0.02  # one side of the apple, with the features of 'cup'
    model = _labelled_model({"bowl": bowl, "apple": apple[~patch], "cup": apple[patch]}, ("bowl", "apple", "cup"))
    frames = [_frame_of_points(look_at(f"c{i}", eye, [0.5, 0.0, 0.04], 160, 120), {"bowl": bowl, "apple": apple})
              for i, eye in enumerate([[0.85, 0.0, 0.35], [0.5, -0.35, 0.4], [0.5, 0.35, 0.4]])]
    ws = Bounds((0.2, -0.3, -0.05), (0.8, 0.3, 0.3))
    alone, _ = extract_objects(model, ws, 0.0, min_cluster_size=20)
    assert sorted(o.label for o in alone) == ["apple", "bowl", "cup"]  # the features alone split the apple
    objects, _ = extract_objects(model, ws, 0.0, min_cluster_size=20, frames=frames)
    assert sorted(o.label for o in objects) == ["apple", "bowl"], [(o.id, len(o.points)) for o in objects]
    (a,) = [o for o in objects if o.label == "apple"]
    assert len(a.points) == len(apple)


def test_pieces_of_one_label_under_one_detection_join_and_two_detected_apples_stay_two():
    """Views a centimetre out of calibration leave an apple in two pieces of the same label,
    further apart than the linking distance; each view's mask covers both, so they are one
    apple. Two apples, each with its own mask, stay two."""
    from fgs_core.types import Bounds
    from fgs_gaussian.scene import extract_objects
    from fgs_gaussian.synthetic import look_at

    apple = _sphere([0.45, 0.0, 0.04], 0.035)
    apple = apple[apple[:, 2] > 0.01]
    gap = np.abs(apple[:, 0] - 0.45) < 0.015  # a 3 cm band with no Gaussians: two caps
    other = _sphere([0.6, 0.0, 0.04], 0.035)
    other = other[other[:, 2] > 0.01]
    model = _labelled_model({"apple": np.concatenate([apple[~gap], other])}, ("apple",))
    frames = [_frame_of_points(look_at(f"c{i}", eye, [0.52, 0.0, 0.04], 160, 120), {"a": apple, "b": other}, labels=["apple", "apple"])
              for i, eye in enumerate([[0.52, -0.45, 0.4], [0.52, 0.45, 0.4], [0.52, 0.0, 0.6]])]
    ws = Bounds((0.2, -0.3, -0.05), (0.8, 0.3, 0.3))
    alone, _ = extract_objects(model, ws, 0.0, min_cluster_size=20)
    assert len(alone) == 3  # the features and the distances alone: two caps and the other apple
    objects, _ = extract_objects(model, ws, 0.0, min_cluster_size=20, frames=frames)
    assert sorted(len(o.points) for o in objects) == sorted([int((~gap).sum()), len(other)]), [(o.id, len(o.points)) for o in objects]


def test_a_view_whose_box_mask_spills_over_a_cutter_does_not_merge_them_when_other_views_tell_them_apart():
    """A cutter lying against a box: one view misses the cutter and its box mask spills over
    it; the two other views detect each on its own. They stay two objects."""
    import dataclasses

    from fgs_core.types import Bounds, Detection
    from fgs_gaussian.scene import extract_objects
    from fgs_gaussian.synthetic import look_at

    g = np.stack(np.meshgrid(np.arange(0.40, 0.60, 0.005), np.arange(-0.10, 0.10, 0.005), indexing="ij"), -1).reshape(-1, 2)
    rim = g[(g[:, 0] < 0.41) | (g[:, 0] > 0.59) | (g[:, 1] < -0.09) | (g[:, 1] > 0.09)]
    box = np.concatenate([np.c_[rim, np.full(len(rim), z)] for z in np.arange(0.005, 0.06, 0.005)])
    c = np.stack(np.meshgrid(np.arange(0.44, 0.57, 0.004), np.arange(0.108, 0.132, 0.004), indexing="ij"), -1).reshape(-1, 2)
    cutter = np.concatenate([np.c_[c, np.full(len(c), z)] for z in (0.008, 0.016)])  # 1.3 cm from the box's wall
    model = _labelled_model({"box": box, "cutter": cutter}, ("box", "cutter"))
    cams = [look_at(f"c{i}", eye, [0.5, 0.02, 0.03], 160, 120) for i, eye in enumerate([[0.5, 0.45, 0.45], [0.9, 0.1, 0.4], [0.1, 0.1, 0.45]])]
    frames = [_frame_of_points(cam, {"box": box, "cutter": cutter}) for cam in cams]
    spilled = Detection(mask=frames[2].detections[0].mask | frames[2].detections[1].mask, label="box")
    frames[2] = dataclasses.replace(frames[2], detections=(spilled,))
    ws = Bounds((0.2, -0.3, -0.05), (0.8, 0.3, 0.3))
    objects, _ = extract_objects(model, ws, 0.0, min_cluster_size=20, frames=frames)
    assert sorted((o.label, len(o.points)) for o in objects) == [("box", len(box)), ("cutter", len(cutter))]
    # with the spilling view alone, one mask over both is all the evidence there is: one object
    merged, _ = extract_objects(model, ws, 0.0, min_cluster_size=20, frames=frames[2:])
    assert [len(o.points) for o in merged] == [len(box) + len(cutter)]
