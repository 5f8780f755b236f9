"""Image composition from the canvas: base colour, texture-family noise and cast shadows, then the
per-image nuisance (illumination, white balance, haze, blur, sensor noise)."""

from __future__ import annotations

import cv2
import numpy as np

from topics.data.scene.camera import _Camera
from topics.data.scene.canvas import _Canvas
from topics.data.scene.geometry import _to_int
from topics.data.scene.look import _Look
from topics.data.scene.palette import GAUSSIAN_QUANTILES, SHADOW_RECEIVERS, TEXTURE_AMPLITUDES, TEXTURE_TINTS


def _smooth_noise(rng: np.random.Generator, h: int, w: int, cell: float) -> np.ndarray:
    """Unit-ish smooth noise with blobs of about ``cell`` pixels."""
    gh, gw = int(h / cell) + 2, int(w / cell) + 2
    grid = rng.standard_normal((gh, gw), dtype=np.float32)
    return cv2.resize(grid, (w, h), interpolation=cv2.INTER_LINEAR) * np.float32(1.5)


def _fine_noise(rng: np.random.Generator, h: int, w: int, count: int) -> list[np.ndarray]:
    """``count`` per-pixel Gaussian noise fields as shifted views of one draw.

    Random bytes mapped through a Gaussian quantile table are ~20x cheaper than
    ``standard_normal``; shifting one field by a few rows gives near-independent
    fields for the texture and the three sensor channels.
    """
    n = h * w
    shifts = [0] + sorted(int(s) for s in rng.integers(3 * w + 7, 9 * w + 13, count - 1))
    raw = np.frombuffer(rng.bytes(n + shifts[-1] + 1), np.uint8).reshape(1, -1)
    flat = cv2.LUT(raw, GAUSSIAN_QUANTILES).ravel()
    return [flat[s:s + n].reshape(h, w) for s in shifts]


def _code_table(canvas: _Canvas) -> np.ndarray:
    """Per-code float32 rows: colour (3), noise amplitudes (3), tint (3), shadow receiver (1)."""
    textures = np.array([e[3] for e in canvas.entries], np.intp)
    table = np.zeros((len(textures), 12), np.float32)
    table[:, 0:3] = [e[4] for e in canvas.entries]
    table[:, 3:6] = TEXTURE_AMPLITUDES[textures]
    table[:, 6:9] = TEXTURE_TINTS[textures]
    table[:, 9] = SHADOW_RECEIVERS[textures]
    return table


def _base_and_texture(canvas: _Canvas, rng: np.random.Generator, fine: np.ndarray) -> list[np.ndarray]:
    """Base colours, texture-family noise and cast shadows as three float32 (H, W) planes.

    Working on planes keeps every array contiguous, which is much faster than
    interleaved RGB for the per-pixel arithmetic.
    """
    h, w = canvas.codes.shape
    planes = np.take(_code_table(canvas).T.copy(), canvas.codes.astype(np.intp), axis=1)  # (12, H, W)
    lum = planes[3] * fine
    lum += planes[4] * _smooth_noise(rng, h, w, max(2.0, w / 200.0))
    lum += planes[5] * _smooth_noise(rng, h, w, max(5.0, w / 40.0))
    shade = None
    if canvas.shadows:
        shade = np.ones((h, w), np.float32)
        for poly, factor in canvas.shadows:
            cv2.fillPoly(shade, [_to_int(poly)], float(factor))
        shade -= 1.0
        shade *= planes[9]  # only ground surfaces receive shadows
        shade += 1.0
    channels = []
    for c in range(3):
        channel = lum * planes[6 + c]
        channel += planes[c]
        if shade is not None:
            channel *= shade
        channels.append(channel)
    return channels


def _apply_camera(channels: list[np.ndarray], cam: _Camera, look: _Look, sensor: list[np.ndarray]) -> np.ndarray:
    """Illumination, white balance, haze, blur and sensor noise per plane; returns uint8 RGB."""
    rows = np.arange(cam.height, dtype=np.float32)
    weight = (look.haze * np.exp(-np.abs(rows - cam.horizon) / (0.2 * cam.height))).astype(np.float32)[:, None]
    sigma = np.float32(look.noise_sigma)
    out = []
    for channel, gain, haze, noise in zip(channels, look.gains, look.haze_colour, sensor):
        channel *= (1.0 - weight) * np.float32(gain)
        channel += weight * np.float32(haze)
        if look.blur_sigma >= 0.3:
            channel = cv2.GaussianBlur(channel, (0, 0), look.blur_sigma)
        channel += sigma * noise
        np.clip(channel, 0.0, 255.0, out=channel)
        out.append(channel.astype(np.uint8))
    return cv2.merge(out)


def _compose_image(canvas: _Canvas, cam: _Camera, look: _Look, rng: np.random.Generator) -> np.ndarray:
    """Render the RGB image from the region codes."""
    fields = _fine_noise(rng, cam.height, cam.width, 4)
    channels = _base_and_texture(canvas, rng, fields[0])
    return _apply_camera(channels, cam, look, fields[1:])
