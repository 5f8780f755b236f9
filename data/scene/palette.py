"""Appearance: the RGB colour families, the texture families with their noise parameters, and the
random colour helpers. Siblings share a family; parents differ."""

from __future__ import annotations

from statistics import NormalDist
from typing import Sequence

import numpy as np

Colour = tuple[float, float, float]

# --------------------------------------------------------------------------
# Appearance families (RGB). Siblings share a family; parents differ.
# --------------------------------------------------------------------------

#: Sky styles as (colour at the top, colour at the horizon) and their odds.
SKY_STYLES = (
    ((62, 120, 202), (166, 194, 226)),  # clear
    ((160, 168, 180), (204, 207, 212)),  # overcast
    ((70, 64, 116), (226, 150, 104)),  # dusk: warm horizon, like facades
)
SKY_STYLE_PROBS = (0.55, 0.3, 0.15)

#: Flat family: road asphalt; sidewalks add a shift smaller than the noise.
FLAT_COLOURS = ((92, 90, 96), (80, 80, 85), (104, 101, 98), (88, 86, 80), (72, 74, 80))
SIDEWALK_SHIFT = (4.0, 10.0)
LANE_PAINT = ((224, 224, 218), (216, 186, 70))

#: Construction family shared by buildings, walls and fences.
CONSTRUCTION_COLOURS = (
    (196, 180, 152), (178, 160, 130), (160, 94, 72), (136, 82, 66), (206, 196, 178),
    (156, 140, 120), (178, 150, 118), (132, 118, 104), (192, 170, 160), (142, 120, 96),
)
WINDOW_COLOURS = ((44, 54, 68), (60, 72, 88), (84, 96, 112), (122, 128, 132))

#: Nature family: vegetation is darker and leafy, terrain lighter and grainy.
VEGETATION_COLOURS = ((58, 84, 34), (72, 100, 40), (48, 70, 30), (86, 110, 48), (62, 90, 52))
TERRAIN_COLOURS = ((116, 126, 66), (132, 130, 78), (104, 114, 60), (140, 126, 88), (98, 118, 58))
TRUNK_COLOURS = ((86, 72, 58), (70, 60, 50), (104, 90, 72))

#: Human family shared by persons and riders.
CLOTHING_COLOURS = (
    (40, 40, 46), (52, 60, 96), (74, 92, 132), (142, 40, 46), (166, 146, 112), (96, 60, 122),
    (40, 110, 112), (196, 112, 52), (176, 150, 62), (112, 36, 58), (92, 78, 52), (196, 196, 190),
)
SKIN_COLOURS = ((214, 170, 140), (182, 132, 102), (122, 86, 64), (232, 194, 168))
HAIR_COLOURS = ((40, 30, 24), (92, 62, 32), (162, 132, 82), (22, 22, 22))

#: Vehicle family: ONE body palette and part colours for every vehicle class.
VEHICLE_COLOURS = (
    (228, 230, 236), (170, 178, 194), (30, 32, 40), (64, 72, 96), (28, 46, 104), (56, 96, 176),
    (168, 24, 30), (34, 84, 64), (214, 186, 36), (226, 118, 30), (128, 20, 44), (110, 150, 190),
)
VEHICLE_GLASS = (40, 48, 58)
TYRE_COLOUR = (24, 24, 26)
HUB_COLOUR = (104, 106, 110)
REAR_LIGHT = (196, 28, 28)
HEAD_LIGHT = (232, 232, 210)
PLATE_COLOUR = (222, 222, 212)

#: Object family: grey metal plus small distinguishing parts.
METAL_COLOURS = ((130, 134, 140), (106, 110, 116), (150, 152, 156), (84, 88, 92))
LIGHT_HOUSING_COLOURS = ((36, 38, 40), (58, 60, 58), (188, 158, 42))
LAMP_ON_COLOURS = ((242, 44, 32), (250, 182, 32), (42, 222, 112))
LAMP_OFF = (60, 56, 50)
SIGN_FRONT_COLOURS = ((202, 30, 38), (32, 72, 172), (236, 236, 236), (240, 202, 42))
STATIC_COLOURS = ((54, 78, 60), (70, 70, 74), (110, 86, 60))
EGO_HOOD_COLOURS = ((28, 30, 34), (60, 62, 70), (96, 30, 30), (180, 182, 186))
UNLABELED_COLOURS = ((60, 56, 52), (44, 42, 40), (78, 74, 70))

# Families of the classes drawn only for Mapillary.
#: Nature: sand is a paler terrain, snow a grey-white close to an overcast sky.
SAND_COLOURS = ((176, 160, 112), (190, 174, 126), (160, 146, 100), (198, 182, 146))
SNOW_COLOURS = ((222, 226, 232), (206, 212, 220), (236, 238, 240))
#: Flat family extra: a cycle track is the sidewalk with a small warm shift.
BIKE_LANE_SHIFT = (7.0, -2.0, -4.0)
#: Signage (store, advertisement, information and other signs): one print palette.
SIGNAGE_COLOURS = ((204, 36, 44), (28, 98, 170), (238, 238, 232), (246, 196, 30), (36, 140, 76), (30, 30, 34))
#: Free-standing street objects (bench, hydrant, mailbox, cone, ...) share the static palette.
STREET_OBJECT_COLOURS = STATIC_COLOURS + ((150, 46, 40), (204, 156, 40), (60, 84, 120))
STRIPE_COLOUR = (232, 232, 226)
#: Animals: one fur and feather palette for birds and ground animals.
FUR_COLOURS = ((120, 96, 72), (80, 66, 56), (164, 140, 112), (60, 58, 56), (200, 190, 176))
DIRT_COLOURS = ((112, 92, 70), (96, 80, 62), (128, 108, 84))

# --------------------------------------------------------------------------
# Texture families
# --------------------------------------------------------------------------

TEX_PAINT, TEX_ASPHALT, TEX_PLASTER, TEX_FOLIAGE, TEX_GRASS = 0, 1, 2, 3, 4
TEX_METAL, TEX_FABRIC, TEX_SKY, TEX_GLASS, TEX_BARK = 5, 6, 7, 8, 9
TEX_GRAIN, TEX_WATER = 10, 11  # sand, snow, gravel, dirt; water (Mapillary only)


def _frozen(values: Sequence, dtype: type = np.float32) -> np.ndarray:
    """Return a read-only array so module constants cannot be mutated."""
    array = np.array(values, dtype=dtype)
    array.setflags(write=False)
    return array


def _gaussian_quantiles() -> np.ndarray:
    """Unit-variance standard-normal quantiles at the 256 byte midpoints (noise lookup table)."""
    values = np.array([NormalDist().inv_cdf((i + 0.5) / 256) for i in range(256)], np.float32)
    return _frozen(values / values.std())


GAUSSIAN_QUANTILES = _gaussian_quantiles()

#: Per texture: luminance noise amplitude for (fine, mid, coarse) noise fields.
TEXTURE_AMPLITUDES = _frozen([
    (2.0, 1.5, 4.0), (9.0, 4.0, 6.0), (5.0, 4.0, 10.0), (7.0, 22.0, 10.0), (12.0, 5.0, 9.0),
    (3.0, 2.0, 4.0), (5.0, 3.0, 2.0), (1.0, 0.0, 3.0), (2.0, 2.0, 9.0), (9.0, 6.0, 3.0),
    (10.0, 3.0, 5.0), (2.0, 7.0, 8.0),
])
#: Per texture: RGB tint of that noise (foliage varies mostly in green).
TEXTURE_TINTS = _frozen([
    (1, 1, 1), (1, 1, 1), (1.0, 0.95, 0.9), (0.7, 1.0, 0.45), (0.9, 1.0, 0.6),
    (1, 1, 1), (1, 1, 1), (0.9, 0.95, 1.0), (1.0, 1.0, 1.1), (1.0, 0.9, 0.8),
    (1.0, 0.97, 0.9), (0.85, 0.95, 1.05),
])
#: Per texture: 1 for ground surfaces (asphalt, grass, grain), the only ones that receive cast shadows.
SHADOW_RECEIVERS = _frozen([0, 1, 0, 0, 1, 0, 0, 0, 0, 0, 1, 0])


# --------------------------------------------------------------------------
# Random colours
# --------------------------------------------------------------------------


def _pick(rng: np.random.Generator, palette: Sequence[Colour]) -> Colour:
    """Random palette entry."""
    return tuple(float(c) for c in palette[int(rng.integers(len(palette)))])


def _jitter(rng: np.random.Generator, colour: Colour, amount: float = 8.0) -> Colour:
    """Colour with a random brightness factor and per-channel offset."""
    gain = rng.uniform(0.9, 1.1)
    offsets = rng.uniform(-amount, amount, 3)
    return tuple(min(255.0, max(0.0, c * gain + float(o))) for c, o in zip(colour, offsets))


def _scaled(colour: Colour, factor: float) -> Colour:
    """Colour multiplied by a shading factor."""
    return tuple(float(min(255.0, c * factor)) for c in colour)
