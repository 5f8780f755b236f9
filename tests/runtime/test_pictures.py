"""Pictures of the hierarchy and the confidence, and legends."""

import cv2
import numpy as np

from topics.runtime import Segmenter
from topics.runtime.cli import infer_app
from topics.runtime.pictures import confidence_map, hierarchy_map, node_colors, with_colorbar, with_legend


def test_class_nodes_keep_their_colour_and_internal_nodes_mix_their_children(tiny_onnx):
    meta = Segmenter(tiny_onnx, threads=1, warmup=0).metadata
    colors = node_colors(meta).astype(float)
    for entry in meta.classes:
        assert tuple(colors[entry.node]) == entry.color
    internal = [n for n in meta.nodes if n.index not in {c.node for c in meta.classes}]
    assert internal, "the tiny model's taxonomy has internal nodes"
    for node in internal:
        kids = [k.index for k in meta.nodes if k.parent == node.index]
        np.testing.assert_allclose(colors[node.index], colors[kids].mean(axis=0), atol=1.0)  # both sides rounded to uint8


def test_hierarchy_and_confidence_maps():
    colors = np.array([[10, 20, 30], [200, 100, 0]], np.uint8)
    out = hierarchy_map(np.array([[0, 1, -1]]), colors)
    assert out.tolist() == [[[10, 20, 30], [200, 100, 0], [0, 0, 0]]]
    heat = confidence_map(np.array([[0.0, 1.0]], np.float32))
    assert heat[0, 0].tolist() == [68, 1, 84] and heat[0, 1].tolist() == [253, 231, 37], "viridis from dark blue to yellow"


def test_a_legend_is_a_panel_beside_the_untouched_image():
    image = np.random.default_rng(0).integers(0, 255, (120, 200, 3), dtype=np.uint8)
    out = with_legend(image, [("road", (128, 64, 128), 0.6), ("car", (0, 0, 142), 0.4)])
    assert out.shape[0] == 120 and out.shape[1] > 200
    np.testing.assert_array_equal(out[:, :200], image)
    panel = out[:, 200:]
    assert (panel == [128, 64, 128]).all(axis=2).any() and (panel == [0, 0, 142]).all(axis=2).any(), "the swatches are drawn"
    many = with_legend(image, [(f"class {i}", (i, i, i), 1 / 40) for i in range(40)])
    assert many.shape[0] >= 120
    assert with_colorbar(confidence_map(np.zeros((120, 200), np.float32))).shape[1] > 200


def test_infer_writes_hierarchy_and_confidence_pictures_and_legends_on_request(tiny_onnx, tiny_synthetic, tmp_path, run_cli):
    image = sorted((tiny_synthetic / "leftImg8bit" / "val").rglob("*.png"))[0]
    plain, legend = tmp_path / "plain", tmp_path / "legend"
    assert run_cli(infer_app, [str(image), "--model", str(tiny_onnx), "--out", str(plain)])[0] == 0
    assert run_cli(infer_app, [str(image), "--model", str(tiny_onnx), "--out", str(legend), "--legend"])[0] == 0
    stem = image.stem
    labels = cv2.imread(str(plain / f"{stem}_labels.png"), cv2.IMREAD_UNCHANGED)
    for kind in ("color", "hierarchy", "confidence"):
        assert cv2.imread(str(plain / f"{stem}_{kind}.png")).shape[:2] == labels.shape
        assert cv2.imread(str(legend / f"{stem}_{kind}.png")).shape[1] > labels.shape[1], kind
