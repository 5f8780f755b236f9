"""The pinhole camera: projection of world metres (X right, Y up, Z forward) to image pixels, and
its random focal length, horizon, height and roll."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

COORD_LIMIT = 1e6  # projected coordinates are clamped to +-this many pixels


@dataclass(frozen=True)
class _Camera:
    """Pinhole camera at height ``cam_height`` looking along +Z, with a small roll."""

    height: int
    width: int
    focal: float
    cam_height: float
    horizon: float
    centre_x: float
    roll: float

    def project(self, x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
        """World points (X right, Y up, Z forward; metres) to image (x, y) pixels."""
        inv = self.focal / np.asarray(z, float)
        u = np.asarray(x, float) * inv
        v = (self.cam_height - np.asarray(y, float)) * inv
        cos_r, sin_r = math.cos(self.roll), math.sin(self.roll)
        out = np.empty(np.broadcast_shapes(u.shape, v.shape) + (2,))
        out[..., 0] = self.centre_x + cos_r * u - sin_r * v
        out[..., 1] = self.horizon + sin_r * u + cos_r * v
        return np.clip(out, -COORD_LIMIT, COORD_LIMIT, out=out)

    def depth_of_row(self, row: float) -> float:
        """Depth of the ground point seen at ``row`` (ignoring roll)."""
        return self.focal * self.cam_height / max(row - self.horizon, 1e-3)

    def depth_in_view(self, x: float) -> float:
        """Smallest depth at which the lateral offset ``x`` falls inside the image (ignoring roll)."""
        room = self.centre_x if x < 0 else self.width - self.centre_x
        return abs(x) * self.focal / max(room, 1.0)

    def metres_per_pixel(self, z: float) -> float:
        """Size in metres of one pixel at depth ``z``."""
        return z / self.focal


def _random_camera(rng: np.random.Generator, height: int, width: int) -> _Camera:
    """Random focal length, horizon, vanishing column, camera height and roll."""
    return _Camera(
        height=height,
        width=width,
        focal=width * rng.uniform(0.85, 1.15),
        cam_height=rng.uniform(1.3, 1.8),
        horizon=height * rng.uniform(0.36, 0.52),
        centre_x=width * rng.uniform(0.38, 0.62),
        roll=math.radians(rng.uniform(-2.0, 2.0)),
    )
