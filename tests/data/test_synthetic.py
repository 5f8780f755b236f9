import json
import re

import numpy as np
import pytest
from PIL import Image

from topics.data import scene, synthetic
from topics.data.label_index import build_label_index
from topics.data.synthetic import DataFormat, SyntheticConfig, generate_synthetic
from topics.errors import ConfigError, DataError

CITYSCAPES_FILE = re.compile(
    r"^(leftImg8bit|gtFine)/(train|val)/([a-z]+)/\3_\d{6}_\d{6}_"
    r"(leftImg8bit|gtFine_labelIds|gtFine_color|gtFine_instanceIds)\.png$|"
    r"^gtFine/(train|val)/([a-z]+)/\6_\d{6}_\d{6}_gtFine_polygons\.json$"
)


def mode_of(path):
    with Image.open(path) as image:
        return image.mode


def small(**kw):
    return SyntheticConfig(**{"train": 12, "val": 4, "height": 64, "width": 128, "seed": 3, **kw})


def test_cityscapes_layout_is_exact(tmp_path):
    out = generate_synthetic(tmp_path / "cs", small(), workers=1)
    files = sorted(str(p.relative_to(out)) for p in out.rglob("*") if p.is_file())
    assert "synthetic.json" in files
    data_files = [f for f in files if f != "synthetic.json"]
    assert len(data_files) == 16 * 5
    assert all(CITYSCAPES_FILE.match(f) for f in data_files), [f for f in data_files if not CITYSCAPES_FILE.match(f)][:3]
    cities = {f.split("/")[2] for f in data_files if f.startswith("leftImg8bit/train")}
    assert len(cities) >= 3, "several cities per split"
    assert mode_of(next(out.glob("gtFine/train/*/*_labelIds.png"))) == "L"
    assert mode_of(next(out.glob("gtFine/train/*/*_color.png"))) == "RGBA"
    assert mode_of(next(out.glob("gtFine/train/*/*_instanceIds.png"))) in ("I;16", "I")


def test_polygons_stay_inside_the_image(tmp_path):
    out = generate_synthetic(tmp_path / "cs", small(), workers=1)
    for path in out.glob("gtFine/train/*/*_polygons.json"):
        record = json.loads(path.read_text())
        for obj in record["objects"]:
            xy = np.array(obj["polygon"])
            assert xy[:, 0].min() >= 0 and xy[:, 0].max() < record["imgWidth"]
            assert xy[:, 1].min() >= 0 and xy[:, 1].max() < record["imgHeight"]


def test_same_seed_same_dataset_whatever_the_workers(tmp_path):
    a = generate_synthetic(tmp_path / "a", small(), workers=1)
    b = generate_synthetic(tmp_path / "b", small(), workers=2)
    c = generate_synthetic(tmp_path / "c", small(seed=4), workers=1)
    names = sorted(p.relative_to(a) for p in a.rglob("*_labelIds.png"))
    assert names == sorted(p.relative_to(b) for p in b.rglob("*_labelIds.png"))
    assert all((a / n).read_bytes() == (b / n).read_bytes() for n in names)
    assert any((a / n).read_bytes() != (c / n).read_bytes() for n in names)


def test_generated_labels_are_real_cityscapes_ids_with_void(tmp_path):
    out = generate_synthetic(tmp_path / "cs", small(train=24), workers=1)
    index = build_label_index(out, "cityscapes", "train", workers=1)
    present = set(np.flatnonzero(index.counts.sum(axis=0)))
    assert {7, 8, 11, 21, 23, 26} <= present
    assert present & {0, 1, 2}, "void ids appear"


def test_mapillary_format_writes_the_same_scenes(tmp_path):
    out = generate_synthetic(tmp_path / "mv", small(format=DataFormat.MAPILLARY), workers=1)
    config = json.loads((out / "config_v2.0.json").read_text())
    assert len(config["labels"]) == 124 and config["version"] == "2.0"
    assert len(list((out / "training" / "images").glob("*.jpg"))) == 12
    keys = [p.stem for p in (out / "training" / "images").glob("*.jpg")]
    assert all(len(k) == 22 for k in keys)
    index = build_label_index(out, "mapillary", "train", workers=1)
    first = scene.render_scene(np.random.default_rng((3, 0, 0)), 64, 128, mapillary_detail=True)
    key = synthetic.mapillary_key(3, "train", 0)
    row = [i for i, s in enumerate(index.samples) if s.name == key][0]
    assert np.array_equal(index.counts[row], np.bincount(first.mapillary_ids.ravel(), minlength=256))
    assert mode_of(out / "training" / "v2.0" / "labels" / f"{key}.png") == "P"


def test_existing_folder_is_kept_unless_overwrite(tmp_path):
    out = tmp_path / "cs"
    generate_synthetic(out, small(), workers=1)
    before = (out / "synthetic.json").read_text()
    with pytest.raises(DataError, match="already exists"):
        generate_synthetic(out, small(seed=9), workers=1)
    generate_synthetic(out, small(seed=9), workers=1, overwrite=True)
    assert (out / "synthetic.json").read_text() != before
    assert [p.name for p in tmp_path.iterdir()] == ["cs"], "no staging folders are left behind"


def test_failed_generation_leaves_the_old_dataset_intact(tmp_path, monkeypatch):
    out = tmp_path / "cs"
    generate_synthetic(out, small(), workers=1)
    before = sorted(p.relative_to(out) for p in out.rglob("*"))
    calls = {"n": 0}
    original = scene.render_scene

    def failing(rng, height, width, **options):
        calls["n"] += 1
        if calls["n"] == 5:
            raise RuntimeError("disk full")
        return original(rng, height, width, **options)

    monkeypatch.setattr(scene, "render_scene", failing)
    with pytest.raises(RuntimeError):
        generate_synthetic(out, small(seed=5), workers=1, overwrite=True)
    assert sorted(p.relative_to(out) for p in out.rglob("*")) == before
    assert [p.name for p in tmp_path.iterdir()] == ["cs"]


@pytest.mark.parametrize(("field", "value"), [("train", 0), ("height", 8), ("width", 100_000)])
def test_out_of_range_sizes_are_config_errors(field, value):
    with pytest.raises(ConfigError, match=field):
        small(**{field: value})
