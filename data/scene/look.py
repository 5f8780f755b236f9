"""Per-image look: the colours of the shared surfaces (sky, road, sidewalk, lane paint) and the
nuisance parameters (illumination, white balance, haze, sensor noise, blur)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from topics.data.scene.palette import FLAT_COLOURS, LANE_PAINT, SIDEWALK_SHIFT, SKY_STYLE_PROBS, SKY_STYLES, Colour, _jitter, _pick


@dataclass(frozen=True)
class _Look:
    """Per-image colours of the shared surfaces and the nuisance parameters."""

    sky_top: Colour
    sky_horizon: Colour
    road: Colour
    sidewalk: Colour
    paint: Colour
    gains: tuple[float, float, float]
    haze_colour: Colour
    haze: float
    noise_sigma: float
    blur_sigma: float


def _random_look(rng: np.random.Generator, width: int) -> _Look:
    """Sky style, flat colours, illumination, white balance, haze, noise and blur."""
    style = int(rng.choice(len(SKY_STYLES), p=SKY_STYLE_PROBS))
    top, horizon = (_jitter(rng, c, 10.0) for c in SKY_STYLES[style])
    road = _jitter(rng, _pick(rng, FLAT_COLOURS), 6.0)
    shift = rng.uniform(*SIDEWALK_SHIFT)
    warm = rng.uniform(-2.0, 3.0)
    sidewalk = tuple(float(c + shift + w) for c, w in zip(road, (warm, 0.0, -warm)))
    light = rng.uniform(0.7, 1.2) * (0.8 if style == 2 else 1.0)
    balance = (rng.uniform(0.88, 1.12) + (0.08 if style == 2 else 0.0), 1.0,
               rng.uniform(0.88, 1.12) - (0.1 if style == 2 else 0.0))
    return _Look(
        sky_top=top, sky_horizon=horizon, road=road, sidewalk=sidewalk,
        paint=_jitter(rng, LANE_PAINT[int(rng.random() < 0.2)], 6.0),
        gains=tuple(float(light * b) for b in balance),
        haze_colour=_jitter(rng, horizon, 6.0), haze=rng.uniform(0.0, 0.45),
        noise_sigma=rng.uniform(1.0, 6.0),
        blur_sigma=rng.uniform(0.3, 1.0) * math.sqrt(width / 512.0),
    )
