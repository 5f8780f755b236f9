"""Animals drawn only for Mapillary, next to the people: dogs on the sidewalks (ground animals) and
birds, flying with their wings spread or standing on a sidewalk. Both share one fur and feather
palette; birds are small with wings, ground animals four-legged."""

from __future__ import annotations

import functools

import numpy as np

from topics.data.scene.camera import _Camera
from topics.data.scene.canvas import _Canvas, _DrawFn
from topics.data.scene.geometry import _circle, _depth_in_view, _frontal, _limb
from topics.data.scene.labels import BIRD, GROUND_ANIMAL
from topics.data.scene.palette import FUR_COLOURS, TEX_FABRIC, _jitter, _pick, _scaled
from topics.data.scene.presence import MAPILLARY_PRESENCE
from topics.data.scene.street import SIDES, _Street, _StreetDetail


def _draw_dog(canvas: _Canvas, cam: _Camera, rng: np.random.Generator, x: float, z: float, base: float,
              direction: float) -> None:
    """A side-view dog: body, head with snout, four legs and a tail."""
    s = rng.uniform(0.7, 1.2)  # size: small to large dogs
    fur = _jitter(rng, _pick(rng, FUR_COLOURS))
    parts = [_circle((0.0, 0.45 * s), 0.35 * s, 0.13 * s, 12), _circle((0.4 * s, 0.62 * s), 0.11 * s, 0.1 * s, 10),
             _limb((0.45 * s, 0.6 * s), (0.6 * s, 0.57 * s), 0.08 * s), _limb((-0.32 * s, 0.5 * s), (-0.5 * s, 0.7 * s), 0.05 * s)]
    parts += [_limb((u * s, 0.42 * s), ((u + 0.03) * s, 0.0), 0.07 * s) for u in (-0.25, -0.15, 0.18, 0.27)]
    canvas.fill([_frontal(cam, x, z, part, direction, base) for part in parts], GROUND_ANIMAL, fur, TEX_FABRIC)


def _draw_bird(canvas: _Canvas, cam: _Camera, rng: np.random.Generator, x: float, z: float, y: float,
               flying: bool) -> None:
    """A bird: body and spread wings in flight, or body, head and legs standing."""
    feather = _jitter(rng, _pick(rng, FUR_COLOURS))
    if flying:
        span, lift = rng.uniform(0.25, 0.35), rng.uniform(0.05, 0.15)
        parts = [_circle((0.0, 0.0), 0.1, 0.04, 8), _limb((0.0, 0.0), (-span, lift), 0.05), _limb((0.0, 0.0), (span, lift), 0.05)]
    else:
        parts = [_circle((0.0, 0.12), 0.12, 0.07, 8), _circle((0.1, 0.22), 0.045, 0.045, 6),
                 _limb((0.0, 0.07), (0.0, 0.0), 0.015)]
    canvas.fill([_frontal(cam, x, z, part, base=y) for part in parts], BIRD, feather, TEX_FABRIC)
    if flying:  # darker wing tips
        tips = [_limb((s * 0.6 * span, 0.6 * lift), (s * span, lift), 0.04) for s in (-1.0, 1.0)]
        canvas.fill([_frontal(cam, x, z, tip, base=y) for tip in tips], BIRD, _scaled(feather, 0.7), TEX_FABRIC)


def _animal_items(cam: _Camera, street: _Street, detail: _StreetDetail) -> list[tuple[float, _DrawFn]]:
    """A dog or two on the sidewalks, and a few birds in the air or on a sidewalk."""
    rng = detail.rng
    sides = [(s, g) for s, g in SIDES if street.walk[s] > street.curb[s]]
    items = []
    if sides and rng.random() < MAPILLARY_PRESENCE["dog"]:
        for _ in range(int(rng.integers(1, 3))):
            side, sign = sides[int(rng.integers(len(sides)))]
            x = sign * rng.uniform(street.curb[side] + 0.3, street.walk[side] - 0.2)
            z = _depth_in_view(rng, cam, x, street.z_bottom * 1.1, 25.0)
            items.append((z, functools.partial(_draw_dog, x=x, z=z, base=street.curb_height,
                                               direction=float(rng.choice([-1.0, 1.0])))))
    if rng.random() < MAPILLARY_PRESENCE["birds"]:
        flying = not sides or rng.random() < 0.6
        for _ in range(int(rng.integers(1, 5))):
            if flying:  # in the sky part of the view: offsets proportional to depth
                z = rng.uniform(8.0, 30.0)
                x, y = rng.uniform(-0.4, 0.4) * z, cam.cam_height + rng.uniform(0.03, 0.15) * z
            else:
                side, sign = sides[int(rng.integers(len(sides)))]
                x, y = sign * rng.uniform(street.curb[side] + 0.2, street.walk[side] - 0.1), street.curb_height
                z = _depth_in_view(rng, cam, x, street.z_bottom * 1.1, 15.0)
            items.append((z, functools.partial(_draw_bird, x=x, z=z, y=y, flying=flying)))
    return items
