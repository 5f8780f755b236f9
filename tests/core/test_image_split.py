import numpy as np
import pytest

from topics.errors import DataError
from topics.image_split import check_step_coverage, split_holdout, step_images
from topics.protocol import load_protocol, plan_protocol
from topics.taxonomy import load_taxonomy


def presence_matrix(rows):
    presence = np.zeros((len(rows), 256), dtype=bool)
    for i, ids in enumerate(rows):
        presence[i, list(ids)] = True
    return presence


def test_holdout_is_a_fifth_disjoint_and_reproducible():
    pool, holdout = split_holdout(100, seed=3)
    assert len(holdout) == 20 and len(pool) == 80
    assert not set(pool) & set(holdout)
    assert np.array_equal(split_holdout(100, seed=3)[1], holdout)
    assert not np.array_equal(split_holdout(100, seed=4)[1], holdout)


def test_background_steps_take_the_images_holding_their_classes():
    protocol = load_protocol("14-1", "cityscapes")
    steps = plan_protocol(protocol, load_taxonomy("h6", "cityscapes"))
    presence = presence_matrix([{0, 7}, {0}, {7, 27}, {27, 28}, {33}])
    subsets = step_images(protocol, steps, presence, np.arange(5))
    assert subsets[0].tolist() == [0, 2], "void alone does not qualify an image for the base step"
    assert subsets[1].tolist() == [2, 3]  # truck
    assert subsets[2].tolist() == [3]  # bus
    assert subsets[5].tolist() == [4]  # bicycle


def test_hierarchical_steps_get_disjoint_random_shares():
    protocol = load_protocol("7-5-4h", "cityscapes")
    steps = plan_protocol(protocol, load_taxonomy("h6", "cityscapes"))
    pool = np.arange(200)
    subsets = step_images(protocol, steps, presence_matrix([{7}] * 200), pool, seed=1)
    assert len(subsets[0]) == 100 and [len(s) for s in subsets[1:]] == [25, 25, 25, 25]
    assert sorted(np.concatenate(subsets).tolist()) == pool.tolist()
    assert subsets[0].tolist() != list(range(100)), "shares are random, not the first files"


def test_a_step_whose_class_is_missing_is_refused_naming_the_class():
    protocol = load_protocol("14-1", "cityscapes")
    steps = plan_protocol(protocol, load_taxonomy("h6", "cityscapes"))
    base = {0, 7, 8, 11, 12, 13, 17, 19, 20, 21, 22, 23, 24, 25, 26}
    presence = presence_matrix([base | {27}, {7, 28}, {7, 31}, {7, 32}])  # no bicycle anywhere
    subsets = step_images(protocol, steps, presence, np.arange(4))
    with pytest.raises(DataError, match="step 5 contains class 'bicycle'"):
        check_step_coverage(steps, subsets, presence, "data/")


def test_a_hierarchical_share_missing_a_class_borrows_one_image_that_has_it():
    protocol = load_protocol("7-18h", "cityscapes")
    steps = plan_protocol(protocol, load_taxonomy("h6", "cityscapes"))
    everything = {i for i in range(256) if steps[1].train_lut[i] not in (0, 255)} | {7}
    rows = [{7}] * 98 + [everything, everything]  # only images 98 and 99 hold the rarer classes
    moved = 0
    for seed in range(8):
        subsets = step_images(protocol, steps, presence_matrix(rows), np.arange(100), seed=seed)
        assert all({98, 99} & set(share.tolist()) for share in subsets), "each share keeps one of the two"
        assert sorted(np.concatenate(subsets).tolist()) == list(range(100)), "shares stay disjoint and complete"
        moved += len(subsets[0]) != 50
    assert moved, "in some seeds the random cut put both images in one share and one had to move"
