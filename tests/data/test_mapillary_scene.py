"""The renderer with the Mapillary-only detail (``render_scene(..., mapillary_detail=True)``): every
evaluated Mapillary v2.0 class is drawn, the protocols find training images for every step, siblings
share a colour family, and the detail leaves the shared scene and its Cityscapes ids alone."""

from __future__ import annotations

import numpy as np
import pytest

from topics.data import scene
from topics.data.colour_baseline import colour_classifier_iou, fit_colour_classifier
from topics.data.scene import labels
from topics.data.stats import leaf_and_parent_groups
from topics.image_split import check_step_coverage, split_holdout, step_images
from topics.label_specs import MAPILLARY
from topics.protocol import load_protocol, plan_protocol
from topics.taxonomy import load_taxonomy

SIZE = (128, 256)
N_SCENES = 120
EVALUATED = [label.id for label in MAPILLARY.labels if label.evaluated]  # 111 classes + 5 void ids


@pytest.fixture(scope="module")
def scenes():
    """120 Mapillary scenes with fixed seeds (about 3 s), shared by the tests below."""
    return [scene.render_scene(np.random.default_rng((2024, 1, i)), *SIZE, mapillary_detail=True)
            for i in range(N_SCENES)]


@pytest.fixture(scope="module")
def presence(scenes):
    """(N, 256) bool: scene i holds Mapillary id v."""
    return np.stack([np.bincount(s.mapillary_ids.ravel(), minlength=256) > 0 for s in scenes])


def test_every_evaluated_class_and_void_id_is_drawn(presence):
    assert len(EVALUATED) == 116
    share = presence[:, EVALUATED].mean(axis=0)
    missing = [MAPILLARY.label_name(i) for i, s in zip(EVALUATED, share) if s == 0]
    assert not missing
    assert share.min() >= 0.03, "every class in a useful share of the images"


def test_frequencies_are_long_tailed(presence):
    share = dict(zip(range(256), presence.mean(axis=0)))
    for common in (21, 27, 61, 64, 108):  # road, building, sky, vegetation, car
        assert share[common] > 0.85, MAPILLARY.label_name(common)
    for rare in (0, 1, 76, 106):  # bird, ground animal, phone booth, boat
        assert share[rare] < 0.3, MAPILLARY.label_name(rare)


@pytest.mark.parametrize("name", ["51-30", "71-10", "39-84h", "39-21h"])
def test_every_protocol_step_has_training_images(presence, name):
    protocol = load_protocol(name, "mapillary")
    steps = plan_protocol(protocol, load_taxonomy("h6", "mapillary"))
    pool, _ = split_holdout(len(presence))
    check_step_coverage(steps, step_images(protocol, steps, presence, pool), presence, name)


@pytest.fixture(scope="module")
def histograms(scenes) -> np.ndarray:
    """(256, 512) per Mapillary id: share of its pixels in each 8 x 8 x 8 RGB bin."""
    hist = np.zeros((256, 512))
    for s in scenes:
        q = (s.image // 32).astype(np.int64).reshape(-1, 3)
        np.add.at(hist, (s.mapillary_ids.ravel(), q[:, 0] * 64 + q[:, 1] * 8 + q[:, 2]), 1)
    return hist / np.maximum(hist.sum(axis=1, keepdims=True), 1)


# (sibling, sibling, unrelated class): a Mapillary-only class and a sibling under the same tree node
SIBLINGS = [
    (85, 88, 64),  # support: pole, utility pole | vegetation
    (100, 99, 64),  # traffic sign: front, direction front | vegetation
    (21, 23, 61),  # flat: road, service lane | sky
    (108, 112, 64),  # vehicle: car, other vehicle | vegetation
    (12, 3, 64),  # barrier: wall, concrete block | vegetation
    (92, 93, 64),  # traffic light: upright, horizontal | vegetation
    (44, 39, 27),  # arrow: straight, left | building
]


@pytest.mark.parametrize(("a", "b", "other"), SIBLINGS)
def test_siblings_share_a_colour_family(histograms, a, b, other):
    hist = histograms
    overlap = np.minimum(hist[a], hist[b]).sum()
    unrelated = max(np.minimum(hist[a], hist[other]).sum(), np.minimum(hist[b], hist[other]).sum())
    assert overlap > unrelated + 0.15, (overlap, unrelated)


def test_colour_only_classifier_separates_parents_far_better_than_leaves(scenes):
    leaf_lut, leaf_names, parent_lut, parent_names = leaf_and_parent_groups(MAPILLARY)
    miou = {}
    for level, lut, names in (("leaf", leaf_lut, leaf_names), ("parent", parent_lut, parent_names)):
        table = fit_colour_classifier(((s.image, lut[s.mapillary_ids]) for s in scenes[:90]), len(names))
        iou = colour_classifier_iou(table, ((s.image, lut[s.mapillary_ids]) for s in scenes[90:]), len(names))
        miou[level] = np.nanmean(iou)
    assert miou["parent"] > 3 * miou["leaf"], miou


def _cityscapes_of() -> dict[int, set[int]]:
    """Mapillary id -> the Cityscapes ids its scene labels carry."""
    table: dict[int, set[int]] = {}
    for value in vars(labels).values():
        if isinstance(value, labels.SceneLabel):
            table.setdefault(value.mp_id, set()).add(value.cs_id)
    return table


def test_every_pixel_keeps_its_labels_cityscapes_id(scenes):
    allowed = _cityscapes_of()
    for s in scenes[:40]:
        for cs_id, mp_id in set(zip(s.cityscapes_ids.ravel().tolist(), s.mapillary_ids.ravel().tolist())):
            assert cs_id in allowed[mp_id], (cs_id, mp_id)


def test_detail_is_drawn_over_the_same_scene():
    """The shared scene draws from the scene's stream exactly as for Cityscapes: most pixels agree."""
    agreement = []
    for i in range(8):
        plain = scene.render_scene(np.random.default_rng((9, i)), *SIZE)
        detailed = scene.render_scene(np.random.default_rng((9, i)), *SIZE, mapillary_detail=True)
        agreement.append(np.mean(plain.cityscapes_ids == detailed.cityscapes_ids))
    assert np.mean(agreement) > 0.8, agreement


def test_same_seed_same_mapillary_scene_and_other_seeds_differ():
    a, b, c = (scene.render_scene(np.random.default_rng(seed), 96, 192, mapillary_detail=True) for seed in (5, 5, 6))
    np.testing.assert_array_equal(a.image, b.image)
    np.testing.assert_array_equal(a.mapillary_ids, b.mapillary_ids)
    assert not np.array_equal(a.mapillary_ids, c.mapillary_ids)
