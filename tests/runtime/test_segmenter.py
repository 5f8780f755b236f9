"""The Python API: Segmenter on arrays, Result's maps, drawing and saving, input checks, and the
README's example run as written (paths pointed at the test's model and image)."""

import re
from pathlib import Path

import cv2
import numpy as np
import pytest

from topics.errors import DataError
from topics.runtime import Result, Segmenter
from topics.runtime.model import SegmentationModel

README = Path(__file__).resolve().parents[2] / "README.md"


@pytest.fixture(scope="module")
def segmenter(tiny_onnx):
    return Segmenter(tiny_onnx, threads=1, warmup=1)


@pytest.fixture(scope="module")
def street(tiny_synthetic):
    path = sorted((tiny_synthetic / "leftImg8bit" / "val").rglob("*.png"))[0]
    return cv2.cvtColor(cv2.imread(str(path)), cv2.COLOR_BGR2RGB)


def test_one_image_gives_maps_at_its_size_with_stage_timings(segmenter, street):
    result = segmenter(street)
    assert isinstance(result, Result)
    height, width = street.shape[:2]
    assert result.labels.shape == result.label_ids.shape == result.confidence.shape == result.hierarchy.shape == (height, width)
    assert result.labels.dtype == np.int64 and result.label_ids.dtype == np.uint8
    assert 0 <= result.labels.min() and result.labels.max() < len(result.class_names)
    ids = {c.output_id for c in segmenter.metadata.classes}
    assert set(np.unique(result.label_ids)) <= ids
    assert 0.0 <= result.confidence.min() and result.confidence.max() <= 1.0
    assert -1 <= result.hierarchy.min() and result.hierarchy.max() < len(result.node_names)
    assert set(result.timings) == {"preprocess", "inference", "postprocess"} and result.seconds > 0
    assert abs(sum(result.present().values()) - 1.0) < 1e-9


def test_results_match_the_model_outputs_and_a_list_matches_single_calls(segmenter, tiny_onnx, street):
    raw = SegmentationModel(tiny_onnx, threads=1)
    labels, confidence, _, _ = raw.run(raw.prepare(street)[None])
    single = segmenter(street)
    np.testing.assert_array_equal(single.labels, labels[0])
    np.testing.assert_allclose(single.confidence, confidence[0], atol=1e-6)
    small = cv2.resize(street, (48, 24))
    both = segmenter([street, small])
    assert isinstance(both, list) and [r.labels.shape for r in both] == [street.shape[:2], small.shape[:2]]
    np.testing.assert_array_equal(both[0].labels, single.labels)
    np.testing.assert_array_equal(both[1].labels, segmenter(small).labels)


def test_bgr_frames_are_converted(segmenter, street):
    np.testing.assert_array_equal(segmenter(street[..., ::-1].copy(), bgr=True).labels, segmenter(street).labels)


def test_drawing_and_saving(segmenter, street, tmp_path):
    result = segmenter(street)
    color = result.colorize()
    assert color.shape == street.shape and color.dtype == np.uint8
    np.testing.assert_array_equal(color[0, 0], segmenter.model.colors[result.labels[0, 0]])
    assert result.overlay(alpha=0.0).tolist() == street.tolist(), "alpha 0 is the image itself"
    names = result.save(tmp_path / "new" / "folder", "frame")
    assert names == {"labels": "frame_labels.png", "color": "frame_color.png", "overlay": "frame_overlay.jpg",
                     "hierarchy": "frame_hierarchy.png", "confidence": "frame_confidence.png"}
    written = cv2.imread(str(tmp_path / "new" / "folder" / "frame_labels.png"), cv2.IMREAD_UNCHANGED)
    np.testing.assert_array_equal(written, result.label_ids)


@pytest.mark.parametrize("bad, message", [
    (np.zeros((32, 64, 3), np.float32), "dtype uint8"),
    (np.zeros((32, 64), np.uint8), r"shape \(H, W, 3\)"),
    (np.zeros((32, 64, 4), np.uint8), "3 colour channels"),
    (np.zeros((0, 64, 3), np.uint8), "empty image"),
    ([[1, 2, 3]], "numpy array"),
])
def test_wrong_inputs_get_one_clear_error(segmenter, bad, message):
    with pytest.raises(DataError, match=message):
        segmenter([bad] if not isinstance(bad, np.ndarray) else bad)


def test_the_readme_example_runs(tiny_onnx, tiny_synthetic, tmp_path, capsys):
    code = re.search(r"### Python API.*?```python\n(.*?)```", README.read_text(encoding="utf-8"), re.S).group(1)
    image = sorted((tiny_synthetic / "leftImg8bit" / "val").rglob("*.png"))[0]
    code = re.sub(r'"runs/demo/topics-14-1\.onnx"', repr(str(tiny_onnx)), code)
    code = re.sub(r'"runs/demo/data/leftImg8bit/val/[^"]+"', repr(str(image)), code)
    code = code.replace('"runs/demo/api"', repr(str(tmp_path / "api")))
    assert "runs/demo" not in code, "every path of the example was pointed at the test's files"
    exec(compile(code, "README.md", "exec"), {})
    assert "inference" in capsys.readouterr().out
    assert sorted(p.name for p in (tmp_path / "api").iterdir()) == [
        "frame_color.png", "frame_confidence.png", "frame_hierarchy.png", "frame_labels.png", "frame_overlay.jpg"]
