"""Image-space overlays: ego vehicle hood and rectification border; for Mapillary also a car mount
(the camera bracket reaching in from the top edge)."""

from __future__ import annotations

import numpy as np

from topics.data.scene.camera import _Camera
from topics.data.scene.canvas import _Canvas
from topics.data.scene.labels import CAR_MOUNT, EGO_VEHICLE, RECTIFICATION_BORDER
from topics.data.scene.palette import EGO_HOOD_COLOURS, METAL_COLOURS, TEX_METAL, TEX_PAINT, _jitter, _pick, _scaled
from topics.data.scene.presence import MAPILLARY_PRESENCE, PRESENCE
from topics.data.scene.street import _StreetDetail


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


def _draw_car_mount(canvas: _Canvas, cam: _Camera, rng: np.random.Generator) -> None:
    """A dark bracket with a rounded foot reaching down from the top edge near one corner."""
    h, w = cam.height, cam.width
    x = w * rng.uniform(0.05, 0.25)
    x = x if rng.random() < 0.5 else w - x
    reach, half = h * rng.uniform(0.05, 0.12), w * rng.uniform(0.01, 0.02)
    arm = np.array([[x - half, -1.0], [x + half, -1.0], [x + half, reach], [x - half, reach]])
    foot = np.stack((x + 2.5 * half * np.cos(np.linspace(0, np.pi, 9)), reach + 1.5 * half * np.sin(np.linspace(0, np.pi, 9))), -1)
    canvas.fill([arm, foot], CAR_MOUNT, _scaled(_pick(rng, METAL_COLOURS), 0.4), TEX_METAL)


def _draw_overlays(canvas: _Canvas, cam: _Camera, rng: np.random.Generator,
                   detail: _StreetDetail | None = None) -> None:
    """Void regions that sit on top of the scene (and a car mount for Mapillary)."""
    if rng.random() < PRESENCE["ego_vehicle"]:
        _draw_ego_hood(canvas, cam, rng)
    if detail is not None and detail.rng.random() < MAPILLARY_PRESENCE["car_mount"]:
        _draw_car_mount(canvas, cam, detail.rng)
    if rng.random() < PRESENCE["rectification_border"]:
        _draw_border(canvas, cam, rng)
