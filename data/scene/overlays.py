"""Image-space overlays: ego vehicle hood and rectification border."""

from __future__ import annotations

import numpy as np

from topics.data.scene.camera import _Camera
from topics.data.scene.canvas import _Canvas
from topics.data.scene.labels import EGO_VEHICLE, RECTIFICATION_BORDER
from topics.data.scene.palette import EGO_HOOD_COLOURS, TEX_PAINT, _jitter, _pick, _scaled
from topics.data.scene.presence import PRESENCE


def _draw_ego_hood(canvas: _Canvas, cam: _Camera, rng: np.random.Generator) -> None:
    """Curved bonnet band at the bottom of the image (ego vehicle)."""
    h, w = cam.height, cam.width
    depth = h * rng.uniform(0.06, 0.14)
    xs = np.linspace(-0.05 * w, 1.05 * w, 24)
    top = h - depth + depth * 0.6 * ((xs - w / 2) / (w / 2)) ** 2
    hood = np.concatenate((np.stack((xs, top), -1), [[1.05 * w, h + 1.0], [-0.05 * w, h + 1.0]]))
    colour = _jitter(rng, _pick(rng, EGO_HOOD_COLOURS))
    canvas.fill([hood], EGO_VEHICLE, colour, TEX_PAINT, record=True)
    glare = np.concatenate((np.stack((xs, top + depth * 0.25), -1), np.stack((xs[::-1], top[::-1] + depth * 0.4), -1)))
    canvas.fill([glare], EGO_VEHICLE, _scaled(colour, 1.4), TEX_PAINT)


def _draw_border(canvas: _Canvas, cam: _Camera, rng: np.random.Generator) -> None:
    """Thin dark wedges at the left/right (and sometimes bottom) image edges."""
    h, w = cam.height, cam.width
    a, b, c, d = (w * rng.uniform(0.003, 0.02) for _ in range(4))
    strips = [np.array([[-1, -1], [a, -1], [b, h], [-1, h]], float),
              np.array([[w, -1], [w - 1 - c, -1], [w - 1 - d, h], [w, h]], float)]
    if rng.random() < 0.4:
        e = h * rng.uniform(0.005, 0.02)
        strips.append(np.array([[-1, h], [-1, h - 1 - e], [w, h - 1 - e * 0.3], [w, h]], float))
    canvas.fill(strips, RECTIFICATION_BORDER, _jitter(rng, (8.0, 8.0, 10.0), 4.0), TEX_PAINT, record=True)


def _draw_overlays(canvas: _Canvas, cam: _Camera, rng: np.random.Generator) -> None:
    """Void regions that sit on top of the scene."""
    if rng.random() < PRESENCE["ego_vehicle"]:
        _draw_ego_hood(canvas, cam, rng)
    if rng.random() < PRESENCE["rectification_border"]:
        _draw_border(canvas, cam, rng)
