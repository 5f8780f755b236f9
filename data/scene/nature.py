"""Nature drawn only for Mapillary: mountains behind the skyline, water beside an open side with a
sandy shore, sand patches on verges and snow (banks along a curb, patches on the verges).

Nature siblings stay confusable by colour as in real scenes: mountains are vegetation hazed toward
the horizon colour, water mirrors the sky, snow is the grey-white of an overcast sky, sand a paler
terrain."""

from __future__ import annotations

import numpy as np

from topics.data.scene.camera import _Camera
from topics.data.scene.canvas import _Canvas
from topics.data.scene.geometry import _blob, _bumpy_band, _frontal, _ground_quad, _on_ground
from topics.data.scene.labels import MOUNTAIN, SAND, SNOW, WATER
from topics.data.scene.look import _Look
from topics.data.scene.palette import (
    SAND_COLOURS,
    SNOW_COLOURS,
    TEX_GRAIN,
    TEX_GRASS,
    TEX_WATER,
    VEGETATION_COLOURS,
    _jitter,
    _pick,
    _scaled,
)
from topics.data.scene.presence import MAPILLARY_PRESENCE
from topics.data.scene.street import SIDES, _Street, _StreetDetail

WATER_LEVEL = -0.3  # metres below the road: water lies lower than the bank
SHORE_WIDTH = (1.0, 2.5)


def _draw_mountains(canvas: _Canvas, cam: _Camera, street: _Street, look: _Look, detail: _StreetDetail) -> None:
    """A jagged ridge far behind the street's end (drawn before the distant skyline covers its foot)."""
    rng = detail.rng
    if rng.random() > MAPILLARY_PRESENCE["mountains"]:
        return
    z = 1.6 * street.z_far
    xs = np.linspace(-2.5 * z, 2.5 * z, 26)
    ridge = np.abs(np.convolve(rng.uniform(-1.0, 1.0, 29), np.ones(4) / 4, "valid"))
    ys = z * rng.uniform(0.05, 0.14) * (0.35 + ridge / max(float(ridge.max()), 1e-6))
    local = np.concatenate(([[xs[0], 0.0]], np.stack((xs, ys), -1), [[xs[-1], 0.0]]))
    hazed = tuple((a + b) / 2 for a, b in zip(_pick(rng, VEGETATION_COLOURS), look.sky_horizon))
    canvas.fill([_frontal(cam, 0.0, z, local)], MOUNTAIN, _jitter(rng, hazed, 5.0), TEX_GRASS)


def _draw_water(canvas: _Canvas, cam: _Camera, street: _Street, look: _Look, detail: _StreetDetail) -> None:
    """Water from the bank of an open side outward, mirroring the horizon; a sandy shore in front."""
    if detail.water_side is None:
        return
    rng, side = detail.rng, detail.water_side
    sign = SIDES[side][1]
    bank = street.line[side]
    if rng.random() < MAPILLARY_PRESENCE["sand_shore"]:
        shore = bank + rng.uniform(*SHORE_WIDTH)
        quad = _ground_quad(cam, sign * bank, sign * shore, street.z_near, street.z_far)
        canvas.fill([quad], SAND, _jitter(rng, _pick(rng, SAND_COLOURS)), TEX_GRAIN)
        bank = shore
    surface = _ground_quad(cam, sign * bank, sign * 3.0 * street.z_far, street.z_near, street.z_far, WATER_LEVEL)
    canvas.fill([surface], WATER, _jitter(rng, _scaled(look.sky_horizon, 0.72), 6.0), TEX_WATER)


def _verge_blobs(cam: _Camera, street: _Street, rng: np.random.Generator, count: int) -> list[np.ndarray]:
    """Irregular ground patches on a sidewalk or verge (both at curb height)."""
    patches = []
    for _ in range(count):
        side, sign = SIDES[int(rng.integers(2))]
        x = sign * rng.uniform(street.curb[side] + 0.5, max(street.line[side], street.curb[side] + 1.0))
        z = rng.uniform(max(street.z_bottom, 5.0), 30.0)
        local = _blob(rng, (0.0, 0.0), rng.uniform(0.6, 1.6), rng.uniform(2.0, 6.0))
        patches.append(_on_ground(cam, x, z, local, street.curb_height))
    return patches


def _draw_sand_and_snow(canvas: _Canvas, cam: _Camera, street: _Street, detail: _StreetDetail) -> None:
    """Sand patches on the verges; in snowy scenes snowbanks along a curb and snow on the verges."""
    rng = detail.rng
    if rng.random() < MAPILLARY_PRESENCE["sand_patch"]:
        canvas.fill(_verge_blobs(cam, street, rng, int(rng.integers(1, 3))), SAND,
                    _jitter(rng, _pick(rng, SAND_COLOURS)), TEX_GRAIN)
    if rng.random() > MAPILLARY_PRESENCE["snow"]:
        return
    colour = _jitter(rng, _pick(rng, SNOW_COLOURS), 5.0)
    canvas.fill(_verge_blobs(cam, street, rng, int(rng.integers(1, 4))), SNOW, colour, TEX_GRAIN)
    for side, sign in SIDES:
        if street.walk[side] > street.curb[side] and rng.random() < 0.7:
            z0 = rng.uniform(street.z_near, 12.0)
            band = _bumpy_band(cam, sign * (street.curb[side] + 0.3), z0, z0 + rng.uniform(10.0, 50.0), (0.2, 0.5),
                               rng, street.curb_height)
            canvas.fill([band], SNOW, _scaled(colour, 0.93), TEX_GRAIN)


def _draw_nature_ground(canvas: _Canvas, cam: _Camera, street: _Street, look: _Look, detail: _StreetDetail) -> None:
    """Water, sand and snow on the ground (the mountains go behind the skyline instead)."""
    _draw_water(canvas, cam, street, look, detail)
    _draw_sand_and_snow(canvas, cam, street, detail)
