import numpy as np
import pytest

from topics.data.augment import IMAGENET_MEAN, IMAGENET_STD, AugmentConfig, augment, normalize
from topics.errors import ConfigError


def sample(height=64, width=128):
    label = np.zeros((height, width), np.uint8)
    label[40:44, 100:104] = 5  # a rare class in one corner
    image = np.dstack([label * 40] * 3).astype(np.uint8)
    return image, label


def test_output_has_the_crop_size_and_padding_is_ignored():
    image, label = sample(20, 30)
    out_img, out_lab = augment(image, label, np.random.default_rng(0), AugmentConfig(crop=(32, 48), scale=(1.0, 1.0), hflip=False))
    assert out_img.shape == (32, 48, 3) and out_lab.shape == (32, 48)
    assert (out_lab[20:, :] == 255).all() and (out_lab[:, 30:] == 255).all()


def test_crop_is_placed_around_the_focus_class():
    image, label = sample()
    focus = np.zeros(256, bool)
    focus[5] = True
    config = AugmentConfig(crop=(16, 16), scale=(1.0, 1.0), hflip=False)
    hits = [(augment(image, label, np.random.default_rng(s), config, focus)[1] == 5).any() for s in range(50)]
    assert all(hits)
    blind = [(augment(image, label, np.random.default_rng(s), config)[1] == 5).any() for s in range(50)]
    assert sum(blind) < 25, "without focus the rare class is mostly cropped away"


def test_image_and_label_stay_aligned_through_crop_and_flip():
    image, label = sample()
    focus = np.zeros(256, bool)
    focus[5] = True
    for seed in range(20):
        out_img, out_lab = augment(image, label, np.random.default_rng(seed), AugmentConfig(crop=(32, 64), scale=(1.0, 1.0)), focus)
        assert np.array_equal(out_img[..., 0] > 100, out_lab == 5)


def test_image_and_label_stay_aligned_through_scaling():
    image, label = sample()
    focus = np.zeros(256, bool)
    focus[5] = True
    for seed in range(20):
        out_img, out_lab = augment(image, label, np.random.default_rng(seed), AugmentConfig(crop=(32, 64), scale=(0.5, 2.0)), focus)
        bright = np.argwhere(out_img[..., 0] > 100).mean(axis=0)
        labelled = np.argwhere(out_lab == 5).mean(axis=0)
        assert np.abs(bright - labelled).max() < 1.5


def test_same_seed_gives_the_same_sample():
    image, label = sample()
    a = augment(image, label, np.random.default_rng(7), AugmentConfig())
    b = augment(image, label, np.random.default_rng(7), AugmentConfig())
    assert all(np.array_equal(x, y) for x, y in zip(a, b))


def test_normalize_uses_imagenet_statistics():
    image = np.full((2, 2, 3), 255, np.uint8)
    out = normalize(image)
    assert out.shape == (3, 2, 2) and out.dtype == np.float32
    np.testing.assert_allclose(out[:, 0, 0], (1 - IMAGENET_MEAN) / IMAGENET_STD, rtol=1e-6)


def test_bad_crop_is_a_config_error():
    with pytest.raises(ConfigError, match="crop"):
        AugmentConfig(crop=(4, 4))
