import json

import numpy as np
import pytest
from PIL import Image

from topics.data.label_index import build_label_index
from topics.data.layout import find_samples
from topics.errors import DataError


def test_cityscapes_pairs_images_and_labels_and_ignores_other_gt_files(cityscapes_root):
    samples = find_samples(cityscapes_root, "cityscapes", "train")
    assert [s.name for s in samples] == ["aachen_000000_000019", "aachen_000001_000019", "bremen_000002_000019"]
    assert all(s.label.name.endswith("_gtFine_labelIds.png") for s in samples)


def test_cityscapes_test_split_is_listed_without_labels(cityscapes_root):
    samples = find_samples(cityscapes_root, "cityscapes", "test", labels=False)
    assert [s.label for s in samples] == [None]


def test_cityscapes_index_counts_pixels_per_label_id(cityscapes_root):
    index = build_label_index(cityscapes_root, "cityscapes", "train", workers=1)
    assert index.counts.shape == (3, 256)
    assert index.counts.sum(axis=1).tolist() == [32 * 64] * 3
    assert index.presence[:, 26].all() and index.presence[:, 1].all()
    assert index.sizes.tolist() == [[32, 64]] * 3


def test_full_size_2048x1024_cityscapes_image_is_read(cityscapes_root, cityscapes_writer):
    write_cityscapes, make_label = cityscapes_writer
    write_cityscapes(cityscapes_root, "val", "lindau", 7, make_label(1024, 2048, 3))
    index = build_label_index(cityscapes_root, "cityscapes", "val", workers=1)
    assert index.sizes.tolist()[-1] == [1024, 2048]
    assert index.counts[-1].sum() == 1024 * 2048


def test_index_cache_is_reused_and_invalidated(cityscapes_root, tmp_path):
    first = build_label_index(cityscapes_root, "cityscapes", "val", workers=1, cache_dir=tmp_path / "cache")
    assert len(list((tmp_path / "cache").glob("*.npz"))) == 1
    again = build_label_index(cityscapes_root, "cityscapes", "val", workers=1, cache_dir=tmp_path / "cache")
    assert np.array_equal(first.counts, again.counts)
    label = sorted((cityscapes_root / "gtFine" / "val").glob("*/*_labelIds.png"))[0]
    Image.fromarray(np.full((32, 64), 7, np.uint8)).save(label)
    changed = build_label_index(cityscapes_root, "cityscapes", "val", workers=1, cache_dir=tmp_path / "cache")
    assert changed.counts[0, 7] == 32 * 64


def test_image_without_label_is_refused(cityscapes_root):
    next((cityscapes_root / "gtFine" / "train").glob("*/*_labelIds.png")).unlink()
    with pytest.raises(DataError, match="image has no label file"):
        find_samples(cityscapes_root, "cityscapes", "train")


def test_label_without_image_is_refused(cityscapes_root):
    next((cityscapes_root / "leftImg8bit" / "train").glob("*/*.png")).unlink()
    with pytest.raises(DataError, match="label file has no image"):
        find_samples(cityscapes_root, "cityscapes", "train")


def test_corrupt_and_empty_files_are_named(cityscapes_root):
    label = sorted((cityscapes_root / "gtFine" / "train").glob("*/*_labelIds.png"))[1]
    label.write_bytes(label.read_bytes()[:40])
    with pytest.raises(DataError, match=label.name):
        build_label_index(cityscapes_root, "cityscapes", "train", workers=1)
    label.write_bytes(b"")
    with pytest.raises(DataError, match=r"file is empty \(0 bytes\)"):
        build_label_index(cityscapes_root, "cityscapes", "train", workers=1)


def test_label_id_outside_the_dataset_is_refused(cityscapes_root):
    label = sorted((cityscapes_root / "gtFine" / "train").glob("*/*_labelIds.png"))[0]
    ids = np.array(Image.open(label))
    ids[5, 5] = 40
    Image.fromarray(ids).save(label)
    with pytest.raises(DataError, match=rf"{label.name}: label id 40 is not a cityscapes label id"):
        build_label_index(cityscapes_root, "cityscapes", "train", workers=1)


def test_missing_and_empty_data_dirs_are_refused(tmp_path):
    with pytest.raises(DataError, match="data directory does not exist"):
        find_samples(tmp_path / "nope", "cityscapes", "train")
    (tmp_path / "empty").mkdir()
    with pytest.raises(DataError, match=r"missing leftImg8bit/train/"):
        find_samples(tmp_path / "empty", "cityscapes", "train")
    (tmp_path / "empty" / "leftImg8bit" / "train").mkdir(parents=True)
    (tmp_path / "empty" / "gtFine" / "train").mkdir(parents=True)
    with pytest.raises(DataError, match="no train images found"):
        find_samples(tmp_path / "empty", "cityscapes", "train")


def test_mapillary_reads_palette_indices_never_colours(mapillary_root):
    index = build_label_index(mapillary_root, "mapillary", "train", workers=1)
    assert len(index) == 2
    # ids 35 and 36 share the colour (255, 255, 255): only indices can tell them apart
    assert index.counts[0, 35] == 40 and index.counts[0, 36] == 40


def test_mapillary_config_out_of_order_is_refused(mapillary_root):
    path = mapillary_root / "config_v2.0.json"
    config = json.loads(path.read_text())
    config["labels"][90], config["labels"][91] = config["labels"][91], config["labels"][90]
    path.write_text(json.dumps(config))
    with pytest.raises(DataError, match="label 90 is 'object--traffic-light--pedestrians'"):
        find_samples(mapillary_root, "mapillary", "train")


def test_mapillary_without_config_is_refused(mapillary_root):
    (mapillary_root / "config_v2.0.json").unlink()
    with pytest.raises(DataError, match="missing config_v2.0.json"):
        find_samples(mapillary_root, "mapillary", "val")
