"""Public entry point: ``render_scene`` and its result ``Scene``. Draws the background, the roadside,
the building shadow, the depth-sorted objects far to near and the overlays, then composes the image.

For Mapillary (``mapillary_detail=True``) the same scene gets the Mapillary-only classes on top. Their
layout and every draw come from a child stream spawned from ``rng``'s seed sequence, so the shared
scene consumes ``rng`` exactly as when rendering for Cityscapes, and Cityscapes output is unchanged."""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from topics.data.scene.animals import _animal_items
from topics.data.scene.background import _draw_background
from topics.data.scene.camera import _Camera, _random_camera
from topics.data.scene.canvas import _Canvas
from topics.data.scene.composition import _compose_image
from topics.data.scene.furniture import _mapillary_pole_items, _pole_items, _static_items, _tree_items
from topics.data.scene.labels import SKY
from topics.data.scene.look import _random_look
from topics.data.scene.overlays import _draw_overlays
from topics.data.scene.palette import TEX_SKY
from topics.data.scene.people import _person_items
from topics.data.scene.roadside import _add_building_shadow, _draw_roadside, _structure_items
from topics.data.scene.signage import _signage_items
from topics.data.scene.street import _random_street, _random_street_detail, _Street, _StreetDetail
from topics.data.scene.street_objects import _draw_flat_objects, _street_object_items
from topics.data.scene.two_wheelers import _scooter_items, _two_wheeler_items
from topics.data.scene.vehicles import _mapillary_vehicle_items, _vehicle_items

MIN_SIZE = 16  # smallest image side the renderer accepts


@dataclass(frozen=True, eq=False)
class Scene:
    """One rendered scene; all maps are (H, W) and describe the same pixels."""

    image: np.ndarray  # (H, W, 3) uint8 RGB
    cityscapes_ids: np.ndarray  # (H, W) uint8 Cityscapes labelIds 0..33
    mapillary_ids: np.ndarray  # (H, W) uint8 Mapillary v2.0 label indices 0..123
    instance_ids: np.ndarray  # (H, W) uint16, id*1000+k for instance classes
    polygons: tuple  # ((cityscapes_name, (N, 2) int32 x,y points), ...) in drawing order


def _draw_objects(canvas: _Canvas, cam: _Camera, street: _Street, rng: np.random.Generator,
                  detail: _StreetDetail | None) -> None:
    """Collect every standing object and draw them far to near, each with the stream it was planned
    from (Mapillary-only objects with the detail stream)."""
    occupied: dict = {}  # vehicle slots, shared with the Mapillary-only vehicles
    shared = (_tree_items, functools.partial(_pole_items, mapillary=detail is not None), _static_items,
              _person_items, _two_wheeler_items, functools.partial(_vehicle_items, occupied=occupied))
    items = [(z, draw, rng) for collect in shared for z, draw in collect(cam, street, rng)]
    if detail is not None:
        extra = (_structure_items, _mapillary_pole_items, _signage_items, _street_object_items, _animal_items,
                 _scooter_items, functools.partial(_mapillary_vehicle_items, occupied=occupied))
        items += [(z, draw, detail.rng) for collect in extra for z, draw in collect(cam, street, detail)]
    items.sort(key=lambda item: -item[0])
    for _, draw, stream in items:
        draw(canvas, cam, stream)


def render_scene(rng: np.random.Generator, height: int, width: int, *, mapillary_detail: bool = False) -> Scene:
    """Render one random street scene of ``height`` x ``width`` pixels.

    The result depends only on the state of ``rng`` (same seed, same arrays). Geometry is defined in
    metres and projected, so it scales with the size. ``mapillary_detail`` adds the classes only the
    Mapillary tree has, drawn from a stream spawned from ``rng`` (which must have a seed sequence, as
    every ``numpy.random.default_rng`` generator does).
    """
    if not isinstance(rng, np.random.Generator):
        raise TypeError("rng must be a numpy.random.Generator")
    height, width = int(height), int(width)
    if height < MIN_SIZE or width < MIN_SIZE:
        raise ValueError(f"image must be at least {MIN_SIZE}x{MIN_SIZE}, got {height}x{width}")
    cam = _random_camera(rng, height, width)
    street = _random_street(rng, cam)
    look = _random_look(rng, width)
    detail = _random_street_detail(rng.spawn(1)[0], cam, street) if mapillary_detail else None
    canvas = _Canvas(height, width, SKY, look.sky_top, TEX_SKY)
    _draw_background(canvas, cam, street, look, rng, detail)
    if detail is not None:
        _draw_flat_objects(canvas, cam, street, look, detail)
    _draw_roadside(canvas, cam, street, rng, detail)
    _add_building_shadow(canvas, cam, street, rng)
    _draw_objects(canvas, cam, street, rng, detail)
    _draw_overlays(canvas, cam, rng, detail)
    image = _compose_image(canvas, cam, look, rng)
    cs, mp, inst = canvas.label_maps()
    return Scene(image=image, cityscapes_ids=cs, mapillary_ids=mp, instance_ids=inst,
                 polygons=tuple(canvas.polygons))
