"""Tests for the procedural street-scene renderer (``topics.data.scene``), as drawn for Cityscapes
(the Mapillary-only detail is tested in test_mapillary_scene.py)."""

from __future__ import annotations

import hashlib

import cv2
import numpy as np
import pytest

from topics.data import scene

# Cityscapes facts used by the checks (the 19 evaluated classes and their categories).
EVAL_IDS = (7, 8, 11, 12, 13, 17, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 31, 32, 33)
CLASS_NAMES = {
    7: "road", 8: "sidewalk", 11: "building", 12: "wall", 13: "fence", 17: "pole", 19: "traffic light",
    20: "traffic sign", 21: "vegetation", 22: "terrain", 23: "sky", 24: "person", 25: "rider", 26: "car",
    27: "truck", 28: "bus", 31: "train", 32: "motorcycle", 33: "bicycle",
}
PARENT_OF = {7: 0, 8: 0, 11: 1, 12: 1, 13: 1, 17: 2, 19: 2, 20: 2, 21: 3, 22: 3, 23: 4, 24: 5, 25: 5,
             26: 6, 27: 6, 28: 6, 31: 6, 32: 6, 33: 6}
CITYSCAPES_NAMES = {
    "unlabeled": 0, "ego vehicle": 1, "rectification border": 2, "out of roi": 3, "static": 4, "dynamic": 5,
    "ground": 6, "road": 7, "sidewalk": 8, "parking": 9, "rail track": 10, "building": 11, "wall": 12,
    "fence": 13, "guard rail": 14, "bridge": 15, "tunnel": 16, "pole": 17, "polegroup": 18,
    "traffic light": 19, "traffic sign": 20, "vegetation": 21, "terrain": 22, "sky": 23, "person": 24,
    "rider": 25, "car": 26, "truck": 27, "bus": 28, "caravan": 29, "trailer": 30, "train": 31,
    "motorcycle": 32, "bicycle": 33,
}
INSTANCE_IDS = set(range(24, 34))
# Which Mapillary v2.0 indices may sit under each Cityscapes id.
ALLOWED_MAPILLARY = {
    0: {123}, 1: {120}, 2: {123}, 4: {122}, 7: {21, 35, 36, 45}, 8: {24, 4}, 9: {17}, 10: {20}, 11: {27},
    12: {12}, 13: {5}, 14: {6}, 17: {85}, 19: {90}, 20: {100, 97}, 21: {64}, 22: {63}, 23: {61}, 24: {30},
    25: {32, 33}, 26: {108}, 27: {114}, 28: {107}, 29: {109}, 30: {113}, 31: {111}, 32: {110}, 33: {105},
}

SMALL = (64, 128)
N_SCENES = 200
N_TRAIN = 150


@pytest.fixture(scope="module")
def small_scenes():
    """200 small scenes with fixed seeds, shared by the statistics tests."""
    return [scene.render_scene(np.random.default_rng((2024, i)), *SMALL) for i in range(N_SCENES)]


def _leaf_index_lut() -> np.ndarray:
    """Cityscapes id -> index among the 19 evaluated classes, 255 elsewhere."""
    lut = np.full(256, 255, np.int64)
    lut[list(EVAL_IDS)] = np.arange(len(EVAL_IDS))
    return lut


def _mean_iou(conf: np.ndarray) -> float:
    """Mean IoU over classes that occur in the ground truth."""
    tp = np.diag(conf).astype(float)
    union = conf.sum(0) + conf.sum(1) - tp
    present = conf.sum(1) > 0
    return float((tp[present] / union[present]).mean())


def _fit_and_score(scenes, features, n_bins: int) -> tuple[float, float]:
    """Majority-class-per-bin classifier: (leaf mIoU, parent mIoU) on held-out scenes."""
    lut, n = _leaf_index_lut(), len(EVAL_IDS)
    counts = np.zeros((n_bins, n), np.int64)
    for s in scenes[:N_TRAIN]:
        y, f = lut[s.cityscapes_ids.ravel()], features(s)
        keep = y != 255
        np.add.at(counts, (f[keep], y[keep]), 1)
    predict = counts.argmax(1)
    predict[counts.sum(1) == 0] = counts.sum(0).argmax()
    parent = np.array([PARENT_OF[i] for i in EVAL_IDS])
    leaf_conf, parent_conf = np.zeros((n, n), np.int64), np.zeros((7, 7), np.int64)
    for s in scenes[N_TRAIN:]:
        y, f = lut[s.cityscapes_ids.ravel()], features(s)
        keep = y != 255
        t, p = y[keep], predict[f[keep]]
        leaf_conf += np.bincount(t * n + p, minlength=n * n).reshape(n, n)
        parent_conf += np.bincount(parent[t] * 7 + parent[p], minlength=49).reshape(7, 7)
    return _mean_iou(leaf_conf), _mean_iou(parent_conf)


def _colour_bins(s) -> np.ndarray:
    """RGB quantised into 16x16x16 bins."""
    q = (s.image // 16).astype(np.int64)
    return (q[..., 0] * 256 + q[..., 1] * 16 + q[..., 2]).ravel()


def _coarse_colour_bins(s) -> np.ndarray:
    """RGB quantised into 8x8x8 bins."""
    q = (s.image // 32).astype(np.int64)
    return (q[..., 0] * 64 + q[..., 1] * 8 + q[..., 2]).ravel()


def _colour_position_bins(s) -> np.ndarray:
    """8x8x8 colour bins crossed with an 8x8 grid of image positions."""
    h, w = s.cityscapes_ids.shape
    rows, cols = np.mgrid[0:h, 0:w]
    cell = (rows * 8 // h) * 8 + cols * 8 // w
    return _coarse_colour_bins(s) * 64 + cell.ravel()


def _check_scene(s, height: int, width: int) -> None:
    """Shapes, dtypes and id validity of one scene."""
    assert s.image.shape == (height, width, 3) and s.image.dtype == np.uint8
    assert s.cityscapes_ids.shape == (height, width) and s.cityscapes_ids.dtype == np.uint8
    assert s.mapillary_ids.shape == (height, width) and s.mapillary_ids.dtype == np.uint8
    assert s.instance_ids.shape == (height, width) and s.instance_ids.dtype == np.uint16
    assert s.cityscapes_ids.max() <= 33
    assert s.mapillary_ids.max() <= 123
    pairs = set(zip(s.cityscapes_ids.ravel().tolist(), s.mapillary_ids.ravel().tolist()))
    for cs_id, mp_id in pairs:
        assert mp_id in ALLOWED_MAPILLARY[cs_id], (cs_id, mp_id)


# ---------------------------------------------------------------------------


def test_same_seed_gives_identical_scene():
    a = scene.render_scene(np.random.default_rng(123), 96, 192)
    b = scene.render_scene(np.random.default_rng(123), 96, 192)
    for field in ("image", "cityscapes_ids", "mapillary_ids", "instance_ids"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field))
    assert len(a.polygons) == len(b.polygons)
    for (na, pa), (nb, pb) in zip(a.polygons, b.polygons):
        assert na == nb
        np.testing.assert_array_equal(pa, pb)


def test_different_seeds_give_different_scenes():
    a = scene.render_scene(np.random.default_rng(1), 64, 128)
    b = scene.render_scene(np.random.default_rng(2), 64, 128)
    assert not np.array_equal(a.image, b.image)


@pytest.mark.parametrize("size", [(32, 64), (64, 128), (100, 150), (256, 512)])
def test_shapes_dtypes_and_ids(size):
    for seed in range(3):
        _check_scene(scene.render_scene(np.random.default_rng(seed), *size), *size)


def test_every_pixel_valid_over_many_scenes(small_scenes):
    for s in small_scenes:
        _check_scene(s, *SMALL)


def test_instance_encoding(small_scenes):
    for s in small_scenes[:60]:
        cs, inst = s.cityscapes_ids.astype(np.int64), s.instance_ids.astype(np.int64)
        is_instance = np.isin(cs, list(INSTANCE_IDS))
        np.testing.assert_array_equal(inst[~is_instance], cs[~is_instance])
        np.testing.assert_array_equal(inst[is_instance] // 1000, cs[is_instance])
        for cls in np.unique(cs[is_instance]):
            ks = np.unique(inst[cs == cls] % 1000)
            np.testing.assert_array_equal(ks, np.arange(len(ks)))  # k = 0, 1, 2, ... per class


def test_polygons_redraw_the_label_map(small_scenes):
    agreement = []
    for s in small_scenes[:40]:
        redrawn = np.zeros(SMALL, np.uint8)
        for name, points in s.polygons:
            assert name in CITYSCAPES_NAMES
            assert points.dtype == np.int32 and points.ndim == 2 and points.shape[1] == 2
            cv2.fillPoly(redrawn, [points], CITYSCAPES_NAMES[name])
        agreement.append(np.mean(redrawn == s.cityscapes_ids))
    assert np.mean(agreement) > 0.97
    assert min(agreement) > 0.9


def _presence(scenes, min_pixels: int = 4) -> dict[int, float]:
    """Fraction of scenes in which each Cityscapes id has at least ``min_pixels`` pixels."""
    counts = np.array([np.bincount(s.cityscapes_ids.ravel(), minlength=34) for s in scenes])
    return {cls: float(np.mean(counts[:, cls] >= min_pixels)) for cls in range(34)}


PRESENCE_BOUNDS = {
    "road": (0.8, 1.0), "sidewalk": (0.8, 1.0), "building": (0.8, 1.0), "vegetation": (0.8, 1.0),
    "sky": (0.8, 1.0), "car": (0.8, 1.0), "pole": (0.4, 0.85), "traffic sign": (0.3, 0.8),
    "traffic light": (0.25, 0.8), "person": (0.35, 0.8), "terrain": (0.4, 0.85), "fence": (0.3, 0.8),
    "wall": (0.3, 0.8), "rider": (0.12, 0.4), "bicycle": (0.2, 0.5), "motorcycle": (0.08, 0.3),
    "truck": (0.06, 0.25), "bus": (0.05, 0.22), "train": (0.03, 0.16),
}


def test_presence_rates(small_scenes):
    presence = _presence(small_scenes)
    names = {v: k for k, v in CITYSCAPES_NAMES.items()}
    for cls in EVAL_IDS:
        low, high = PRESENCE_BOUNDS[names[cls]]
        assert low <= presence[cls] <= high, (names[cls], presence[cls])


def test_riders_sit_on_matching_two_wheelers(small_scenes):
    """Bicyclist pixels (Mapillary 32) come with a bicycle, motorcyclists (33) with a motorcycle."""
    for rider_mp, vehicle_cs in ((32, 33), (33, 32)):
        with_rider = [s for s in small_scenes if np.count_nonzero(s.mapillary_ids == rider_mp) >= 4]
        assert with_rider, rider_mp
        paired = np.mean([np.any(s.cityscapes_ids == vehicle_cs) for s in with_rider])
        assert paired >= 0.9, (rider_mp, paired)


def test_void_and_rare_ids_occur(small_scenes):
    presence = _presence(small_scenes, min_pixels=1)
    for cls in (0, 1, 2, 4, 9, 10, 14):
        assert presence[cls] > 0.0, cls
    assert presence[29] + presence[30] > 0.0  # caravan or trailer


def test_pixel_shares_are_long_tailed(small_scenes):
    counts = sum(np.bincount(s.cityscapes_ids.ravel(), minlength=34) for s in small_scenes)
    share = counts / counts.sum()
    dominant = [7, 11, 21]  # road, building, vegetation
    assert share[dominant].sum() > 0.5
    assert share[23] > 0.02  # sky
    for cls in (17, 19, 20, 24, 25, 27, 28, 31, 32, 33):
        assert share[cls] < min(share[d] for d in dominant) / 5, cls
    for cls in (24, 25, 26, 27, 28, 31, 32, 33):
        assert share[cls] > 0.0005, cls  # rare classes still have learnable pixel counts


def test_colour_only_classifier_separates_parents_not_leaves(small_scenes):
    leaf, parent = _fit_and_score(small_scenes, _colour_bins, 4096)
    assert parent - leaf >= 0.15, (leaf, parent)
    assert leaf < 0.4, leaf


def test_position_adds_information_beyond_colour(small_scenes):
    colour_only, _ = _fit_and_score(small_scenes, _coarse_colour_bins, 512)
    with_position, _ = _fit_and_score(small_scenes, _colour_position_bins, 512 * 64)
    assert with_position > colour_only + 0.03, (colour_only, with_position)


# What the renderer gave for Cityscapes before the Mapillary-only classes were added: they must not
# change a single Cityscapes label, instance or polygon (the image means are checked to a tolerance
# so that other CPUs' float rounding cannot fail the test).
PINNED_LABEL_SHA256 = "c2cf968b761c6f0d2d66e30d27a06592a7d79113ee91c06ba9ff7684f6916966"
PINNED_IMAGE_MEAN = (107.73355, 105.06711, 99.10172)


def test_cityscapes_output_is_pinned():
    digest, means = hashlib.sha256(), []
    for i in range(4):
        s = scene.render_scene(np.random.default_rng((2025, i)), 64, 128)
        digest.update(s.cityscapes_ids.tobytes())
        digest.update(s.instance_ids.tobytes())
        for name, points in s.polygons:
            digest.update(name.encode())
            digest.update(points.tobytes())
        means.append(s.image.reshape(-1, 3).mean(0))
    assert digest.hexdigest() == PINNED_LABEL_SHA256
    np.testing.assert_allclose(np.mean(means, 0), PINNED_IMAGE_MEAN, atol=0.05)


def test_full_resolution_scene():
    s = scene.render_scene(np.random.default_rng(7), 1024, 2048)
    _check_scene(s, 1024, 2048)
    present = set(np.unique(s.cityscapes_ids).tolist())
    assert {7, 23}.issubset(present) or {7, 11}.issubset(present)


def test_rejects_bad_arguments():
    with pytest.raises(ValueError):
        scene.render_scene(np.random.default_rng(0), 8, 64)
    with pytest.raises(TypeError):
        scene.render_scene(0, 64, 128)
