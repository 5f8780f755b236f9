"""Pictures of what TOPICS adds: the hierarchy map, the confidence heat map, and class legends.

Hierarchy map: every pixel in the colour of the deepest taxonomy node the model is confident
about (the ``hierarchy`` output); a node that is a class has its class colour, an internal node
the mean colour of its children (recursively, so "vehicle" is the mix of car, truck, bus, ...),
and a pixel with no confident node is black. Confidence: the ``confidence`` output through the
perceptually uniform "viridis" colour map (dark blue 0 → yellow 1). A legend is a panel to the
right of an image: a swatch and the name of each class (or node) present, largest area first;
for the confidence map, the colour scale.
"""

from __future__ import annotations

import cv2
import numpy as np

from topics.onnx_metadata import ModelMetadata

NO_NODE_COLOR = (0, 0, 0)
LEGEND_MAX_ROWS = 24


def node_colors(metadata: ModelMetadata) -> np.ndarray:
    """(nodes, 3) uint8 RGB: class colour for class nodes, the mean of the children for the others."""
    colors = np.zeros((len(metadata.nodes), 3), dtype=np.float64)
    known = np.zeros(len(metadata.nodes), dtype=bool)
    for entry in metadata.classes:
        colors[entry.node], known[entry.node] = entry.color, True
    children: dict[int, list[int]] = {}
    for node in metadata.nodes:
        children.setdefault(node.parent, []).append(node.index)
    for node in sorted(metadata.nodes, key=lambda n: -n.depth):  # deepest first: children before parents
        kids = [k for k in children.get(node.index, []) if known[k]]
        if not known[node.index] and kids:
            colors[node.index], known[node.index] = colors[kids].mean(axis=0), True
    return np.round(colors).astype(np.uint8)


def hierarchy_map(hierarchy: np.ndarray, colors: np.ndarray) -> np.ndarray:
    """(H, W) node indices (−1: none) -> (H, W, 3) uint8 RGB."""
    palette = np.vstack([colors, np.array([NO_NODE_COLOR], dtype=np.uint8)])
    return palette[np.where(hierarchy < 0, len(colors), hierarchy)]


def confidence_map(confidence: np.ndarray) -> np.ndarray:
    """(H, W) confidence in [0, 1] -> (H, W, 3) uint8 RGB heat map (viridis)."""
    scaled = np.clip(np.round(confidence * 255), 0, 255).astype(np.uint8)
    return cv2.cvtColor(cv2.applyColorMap(scaled, cv2.COLORMAP_VIRIDIS), cv2.COLOR_BGR2RGB)


def with_legend(image: np.ndarray, entries: list[tuple[str, tuple[int, int, int], float]]) -> np.ndarray:
    """``image`` (H, W, 3) RGB with a legend panel on its right: one row per (name, colour, share),
    largest share first, at most ``LEGEND_MAX_ROWS`` rows (the rest summed up in a last row)."""
    entries = sorted(entries, key=lambda e: -e[2])
    if len(entries) > LEGEND_MAX_ROWS:
        rest = entries[LEGEND_MAX_ROWS - 1 :]
        entries = entries[: LEGEND_MAX_ROWS - 1] + [(f"{len(rest)} more", (128, 128, 128), sum(e[2] for e in rest))]
    height = image.shape[0]
    row = int(np.clip(height / max(len(entries), 1), 12, 28))
    scale = row / 30
    lines = [f"{name} {100 * share:.1f}%" if share >= 0.001 else f"{name} <0.1%" for name, _, share in entries]
    text_width = max((cv2.getTextSize(line, cv2.FONT_HERSHEY_SIMPLEX, scale, 1)[0][0] for line in lines), default=0)
    width = row + 12 + text_width + 8
    panel = np.full((max(height, row * len(entries) + 8), width, 3), 255, dtype=np.uint8)
    for i, ((_, color, _), line) in enumerate(zip(entries, lines)):
        top = 4 + i * row
        cv2.rectangle(panel, (4, top + 2), (4 + row - 4, top + row - 2), tuple(int(c) for c in color), thickness=-1)
        cv2.rectangle(panel, (4, top + 2), (4 + row - 4, top + row - 2), (0, 0, 0), thickness=1)
        cv2.putText(panel, line, (row + 8, top + int(row * 0.72)), cv2.FONT_HERSHEY_SIMPLEX, scale, (0, 0, 0), 1, cv2.LINE_AA)
    canvas = np.full((panel.shape[0], image.shape[1] + width, 3), 255, dtype=np.uint8)
    canvas[:height, : image.shape[1]] = image
    canvas[:, image.shape[1] :] = panel
    return canvas


def with_colorbar(image: np.ndarray) -> np.ndarray:
    """A confidence heat map with the colour scale on its right, labelled 1.0 (top), 0.5 and 0.0."""
    height = image.shape[0]
    bar_width, scale = max(8, height // 24), float(np.clip(height / 600, 0.3, 0.8))
    ramp = np.linspace(1.0, 0.0, height)[:, None].repeat(bar_width, axis=1)
    text_width = cv2.getTextSize("0.5", cv2.FONT_HERSHEY_SIMPLEX, scale, 1)[0][0]
    panel = np.full((height, bar_width + text_width + 14, 3), 255, dtype=np.uint8)
    panel[:, 4 : 4 + bar_width] = confidence_map(ramp)
    for value, y in ((1.0, int(12 * scale / 0.4)), (0.5, height // 2 + 4), (0.0, height - 4)):
        cv2.putText(panel, f"{value:.1f}", (bar_width + 8, y), cv2.FONT_HERSHEY_SIMPLEX, scale, (0, 0, 0), 1, cv2.LINE_AA)
    return np.hstack([image, panel])
