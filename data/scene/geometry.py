"""Geometry helpers: rectangles on the ground and on vertical planes, local shapes in metres (limbs,
ellipses, irregular blobs) projected onto a vertical plane or the ground, bands with a wobbly top,
the outline of a union of polygons, and the log-uniform depth sampler."""

from __future__ import annotations

import math
from typing import Sequence

import cv2
import numpy as np

from topics.data.scene.camera import _Camera

Polygon = np.ndarray  # (N, 2) float image coordinates (x, y)


def _to_int(poly: Polygon) -> np.ndarray:
    """Round float image points to int32 (projection already clamps them)."""
    return np.rint(poly).astype(np.int32)


def _log_uniform(rng: np.random.Generator, low: float, high: float) -> float:
    """Sample uniformly in log space (more near objects than far ones)."""
    return float(math.exp(rng.uniform(math.log(low), math.log(max(high, low * 1.001)))))


def _depth_in_view(rng: np.random.Generator, cam: _Camera, x: float, near: float, far: float) -> float:
    """Log-uniform depth in [near, far], moved out to where the lateral offset ``x`` is in view."""
    near = max(near, 1.1 * cam.depth_in_view(x))
    return _log_uniform(rng, near, max(far, 1.5 * near))


def _ground_quad(cam: _Camera, x0: float, x1: float, z0: float, z1: float, y: float = 0.0) -> Polygon:
    """Horizontal rectangle at height ``y``."""
    return cam.project([x0, x1, x1, x0], y, [z0, z0, z1, z1])


def _side_quads(cam: _Camera, x: float, z0, z1, y0, y1) -> np.ndarray:
    """Rectangles on the vertical plane X = x (arrays broadcast to (n,)); (n, 4, 2)."""
    z0, z1, y0, y1 = np.broadcast_arrays(*(np.atleast_1d(np.asarray(v, float)) for v in (z0, z1, y0, y1)))
    zs = np.stack((z0, z1, z1, z0), axis=-1)
    ys = np.stack((y0, y0, y1, y1), axis=-1)
    return cam.project(x, ys, zs)


def _front_quads(cam: _Camera, z: float, x0, x1, y0, y1) -> np.ndarray:
    """Rectangles on the vertical plane Z = z (arrays broadcast to (n,)); (n, 4, 2)."""
    x0, x1, y0, y1 = np.broadcast_arrays(*(np.atleast_1d(np.asarray(v, float)) for v in (x0, x1, y0, y1)))
    xs = np.stack((x0, x1, x1, x0), axis=-1)
    ys = np.stack((y0, y0, y1, y1), axis=-1)
    return cam.project(xs, ys, z)


def _posts(cam: _Camera, zs: np.ndarray, x: float, width: float, y0: float, y1: float) -> np.ndarray:
    """Thin upright rectangles facing the camera, centred on X = x at depths ``zs``; (n, 4, 2)."""
    zs = np.atleast_1d(np.asarray(zs, float))[:, None]
    xs = np.array([x - width / 2, x + width / 2, x + width / 2, x - width / 2])
    ys = np.array([y0, y0, y1, y1])
    return cam.project(xs, ys, zs)


def _frontal(cam: _Camera, x: float, z: float, local: np.ndarray, direction: float = 1.0,
             base: float = 0.0) -> Polygon:
    """Project local (u, v) metres on the plane Z = z, u along ``direction``."""
    local = np.asarray(local, float)
    return cam.project(x + direction * local[:, 0], base + local[:, 1], z)


def _on_ground(cam: _Camera, x: float, z: float, local: np.ndarray, y: float = 0.0) -> Polygon:
    """Project local (u, v) metres lying on the plane Y = y, u along X and v along Z from (x, z)."""
    local = np.asarray(local, float)
    return cam.project(x + local[..., 0], y, z + local[..., 1])


def _limb(p0: Sequence[float], p1: Sequence[float], width: float) -> np.ndarray:
    """Quad of the given width around the segment p0-p1 (local metres)."""
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    d = p1 - p0
    n = np.array([-d[1], d[0]]) / max(float(np.hypot(*d)), 1e-6) * (width / 2)
    return np.array([p0 + n, p1 + n, p1 - n, p0 - n])


def _circle(centre: Sequence[float], rx: float, ry: float | None = None, n: int = 14) -> np.ndarray:
    """Polygon approximating an ellipse (local metres)."""
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return np.stack((centre[0] + rx * np.cos(t), centre[1] + (rx if ry is None else ry) * np.sin(t)), -1)


def _blob(rng: np.random.Generator, centre: Sequence[float], rx: float, ry: float, n: int = 16) -> np.ndarray:
    """Irregular ellipse with radial noise, for tree crowns and bushes."""
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    r = 1.0 + rng.uniform(-0.18, 0.18, n)
    return np.stack((centre[0] + rx * r * np.cos(t), centre[1] + ry * r * np.sin(t)), -1)


def _bumpy_band(cam: _Camera, x: float, z0: float, z1: float, heights: tuple[float, float],
                rng: np.random.Generator, base: float = 0.0) -> Polygon:
    """Band on the plane X = x whose top edge wobbles (hedges, tree lines, snowbanks)."""
    zs = np.geomspace(z0, z1, 40)
    top = base + rng.uniform(*heights) + np.convolve(rng.uniform(-1, 1, 44), np.ones(5) / 5, "valid") \
        * (heights[1] - heights[0])
    zs_all = np.concatenate(([z0], zs, [z1]))
    ys_all = np.concatenate(([base], np.maximum(top, base + 0.2), [base]))
    return cam.project(x, ys_all, zs_all)


def _outline(polys: Sequence[Polygon], height: int, width: int) -> Polygon | None:
    """Outer contour of the union of polygons, clipped to the image, for the JSON."""
    ints = [_to_int(p) for p in polys if len(p) >= 3]
    if not ints:
        return None
    pts = np.concatenate(ints)
    x0, y0 = np.maximum(pts.min(0), 0)
    x1, y1 = np.minimum(pts.max(0), [width - 1, height - 1])
    if x1 < x0 or y1 < y0:
        return None
    mask = np.zeros((y1 - y0 + 1, x1 - x0 + 1), np.uint8)
    cv2.fillPoly(mask, [p - [x0, y0] for p in ints], 1)
    contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    if not contours:
        return None
    best = max(contours, key=lambda c: (cv2.contourArea(c), len(c)))
    return best[:, 0, :] + [x0, y0]


def _min_width(cam: _Camera, z: float, metres: float, pixels: float = 1.0) -> float:
    """Width in metres, widened so the shape stays at least ``pixels`` wide."""
    return max(metres, pixels * cam.metres_per_pixel(z))


def _ground_quads_x(cam: _Camera, x0: float, x1: float, z0: np.ndarray, z1: np.ndarray,
                    y: float = 0.0) -> np.ndarray:
    """Many ground rectangles spanning X in [x0, x1] at depth ranges [z0, z1]; (n, 4, 2)."""
    z0, z1 = np.atleast_1d(z0).astype(float), np.atleast_1d(z1).astype(float)
    xs = np.broadcast_to(np.array([x0, x1, x1, x0], float), (len(z0), 4))
    zs = np.stack((z0, z0, z1, z1), axis=-1)
    return cam.project(xs, y, zs)


def _ground_quads_z(cam: _Camera, x0: np.ndarray, x1: np.ndarray, z0: float, z1: float,
                    y: float = 0.0) -> np.ndarray:
    """Many ground strips spanning Z in [z0, z1] at lateral ranges [x0, x1]; (n, 4, 2)."""
    x0, x1 = np.atleast_1d(x0).astype(float), np.atleast_1d(x1).astype(float)
    xs = np.stack((x0, x1, x1, x0), axis=-1)
    zs = np.broadcast_to(np.array([z0, z0, z1, z1], float), (len(x0), 4))
    return cam.project(xs, y, zs)


def _visible(quads: np.ndarray, min_extent: float = 0.5) -> list[Polygon]:
    """Keep quads whose projected width or height reaches ``min_extent`` pixels."""
    if len(quads) == 0:
        return []
    extent = np.minimum(np.ptp(quads[..., 0], axis=1), np.ptp(quads[..., 1], axis=1))
    return list(quads[extent >= min_extent])
