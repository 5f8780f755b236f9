"""Two-wheelers: side-view bicycles and motorcycles, ridden on the road (the figure model, seated) or
parked on a sidewalk; for Mapillary also kick scooters (wheeled slow), ridden by a standing figure
(other rider) or left on a sidewalk."""

from __future__ import annotations

import functools
import math
from types import MappingProxyType
from typing import Sequence

import numpy as np

from topics.data.scene.camera import _Camera
from topics.data.scene.canvas import _Canvas, _DrawFn
from topics.data.scene.geometry import _circle, _depth_in_view, _frontal, _limb, _log_uniform, _min_width, _outline
from topics.data.scene.labels import BICYCLE, BICYCLIST, MOTORCYCLE, MOTORCYCLIST, OTHER_RIDER, WHEELED_SLOW
from topics.data.scene.palette import HUB_COLOUR, TEX_METAL, TEX_PAINT, TYRE_COLOUR, VEHICLE_COLOURS, Colour, _jitter, _pick
from topics.data.scene.people import _draw_figure, _figure_parts, _random_outfit, _seated_joints, _standing_joints
from topics.data.scene.presence import MAPILLARY_PRESENCE, PRESENCE
from topics.data.scene.street import SIDES, _Street, _StreetDetail

BICYCLE_GEOMETRY = MappingProxyType({
    "wheel": 0.34, "rear": (0.0, 0.34), "front": (1.05, 0.34), "crank": (0.45, 0.3),
    "seat": (0.3, 0.92), "head": (0.93, 0.9), "bar": (0.9, 1.03),
})
MOTORCYCLE_GEOMETRY = MappingProxyType({
    "wheel": 0.31, "rear": (0.0, 0.31), "front": (1.42, 0.31), "seat": (0.55, 0.86),
    "bar": (1.15, 1.02), "peg": (0.72, 0.38),
})
SCOOTER_GEOMETRY = MappingProxyType({
    "wheel": 0.1, "rear": (0.1, 0.1), "front": (0.85, 0.1), "deck": ((0.1, 0.13), (0.75, 0.13)),
    "stem": ((0.84, 0.12), (0.78, 1.0)), "bar": ((0.72, 1.0), (0.86, 1.0)),
})
MOTORCYCLE_BODY = ((0.05, 0.55), (0.35, 0.78), (0.62, 0.8), (0.95, 0.92), (1.18, 0.84), (1.12, 0.55),
                   (0.85, 0.32), (0.45, 0.3))


def _wheel_parts(centre: Sequence[float], radius: float) -> list[tuple[np.ndarray, Colour, int]]:
    """Tyre disc with a lighter hub area."""
    return [(_circle(centre, radius, n=16), TYRE_COLOUR, TEX_PAINT),
            (_circle(centre, radius * 0.78, n=14), HUB_COLOUR, TEX_METAL)]


def _bicycle_parts(rng: np.random.Generator, tube: float) -> list[tuple[np.ndarray, Colour, int]]:
    """Local polygons of a side-view bicycle: wheels, frame tubes, handlebar."""
    g = BICYCLE_GEOMETRY
    frame = _jitter(rng, _pick(rng, VEHICLE_COLOURS))
    parts = _wheel_parts(g["rear"], g["wheel"]) + _wheel_parts(g["front"], g["wheel"])
    for a, b in (("rear", "crank"), ("rear", "seat"), ("seat", "crank"), ("crank", "head"),
                 ("seat", "head"), ("head", "front"), ("head", "bar")):
        parts.append((_limb(g[a], g[b], tube), frame, TEX_PAINT))
    return parts


def _motorcycle_parts(rng: np.random.Generator, tube: float) -> list[tuple[np.ndarray, Colour, int]]:
    """Local polygons of a side-view motorcycle: wheels, body, seat, fork, exhaust."""
    g = MOTORCYCLE_GEOMETRY
    body = _jitter(rng, _pick(rng, VEHICLE_COLOURS))
    parts = _wheel_parts(g["rear"], g["wheel"]) + _wheel_parts(g["front"], g["wheel"])
    parts.append((np.array(MOTORCYCLE_BODY), body, TEX_PAINT))
    parts.append((np.array([(0.3, 0.78), (0.72, 0.81), (0.74, 0.88), (0.3, 0.86)]), TYRE_COLOUR, TEX_PAINT))
    parts.append((_limb(g["front"], g["bar"], max(tube, 0.06)), HUB_COLOUR, TEX_METAL))
    parts.append((_limb((0.05, 0.36), (0.75, 0.3), max(tube, 0.07)), HUB_COLOUR, TEX_METAL))
    return parts


def _draw_two_wheeler(canvas: _Canvas, cam: _Camera, rng: np.random.Generator, x: float, z: float, base: float,
                      motor: bool, ridden: bool, direction: float) -> None:
    """A bicycle or motorcycle (side view), optionally with a rider sitting on it."""
    tube = _min_width(cam, z, 0.045)
    parts = _motorcycle_parts(rng, tube) if motor else _bicycle_parts(rng, tube)
    label = MOTORCYCLE if motor else BICYCLE
    instance = canvas.new_instance(label)
    x0 = x - direction * (0.7 if motor else 0.52)
    polys = []
    for local, colour, tex in parts:
        poly = _frontal(cam, x0, z, local, direction, base)
        canvas.fill([poly], label, colour, tex, instance)
        polys.append(poly)
    outline = _outline(polys, cam.height, cam.width)
    if outline is not None:
        canvas.record(label, outline)
    if ridden:
        _draw_rider(canvas, cam, rng, x0, z, base, motor, direction)


def _draw_rider(canvas: _Canvas, cam: _Camera, rng: np.random.Generator, x0: float, z: float, base: float,
                motor: bool, direction: float) -> None:
    """The shared figure model, seated: rider label, bicyclist or motorcyclist in Mapillary."""
    h = rng.uniform(1.6, 1.9)
    if motor:
        g = MOTORCYCLE_GEOMETRY
        joints = _seated_joints(h, g["seat"], g["bar"], (g["peg"], g["peg"]), math.radians(rng.uniform(15, 30)))
    else:
        g = BICYCLE_GEOMETRY
        angle = rng.uniform(0, 2 * np.pi)
        pedals = [np.array(g["crank"]) + 0.17 * np.array([math.cos(a), math.sin(a)]) for a in (angle, angle + np.pi)]
        joints = _seated_joints(h, np.array(g["seat"]) + [0, 0.04], g["bar"], pedals,
                                math.radians(rng.uniform(20, 45)))
    parts = _figure_parts(joints, h, 0.16 * h)
    label = MOTORCYCLIST if motor else BICYCLIST
    _draw_figure(canvas, cam, label, parts, _random_outfit(rng, helmet=motor), x0, z, direction, base)


def _two_wheeler_items(cam: _Camera, street: _Street, rng: np.random.Generator) -> list[tuple[float, _DrawFn]]:
    """Riders on the road and parked bicycles / motorcycles on sidewalks."""
    items = []
    if rng.random() < PRESENCE["riders"]:
        for _ in range(int(rng.integers(1, 3))):
            z = _log_uniform(rng, street.z_bottom * 1.05, 40.0)
            x = rng.uniform(-street.road[0] + 0.8, street.road[1] - 0.6)
            motor = rng.random() < 0.4
            items.append((z, functools.partial(_draw_two_wheeler, x=x, z=z, base=0.0, motor=motor, ridden=True,
                                               direction=float(rng.choice([-1.0, 1.0])))))
    sides = [(s, g) for s, g in SIDES if street.walk[s] > street.curb[s]]
    for motor, key in ((False, "parked_bicycles"), (True, "parked_motorcycles")):
        if not sides or rng.random() > PRESENCE[key]:
            continue
        side, sign = sides[int(rng.integers(len(sides)))]
        z0 = _log_uniform(rng, street.z_bottom * 1.05, 30.0)
        for i in range(int(rng.integers(1, 4))):
            z = z0 + i * rng.uniform(0.8, 1.5)
            x = sign * (street.curb[side] + rng.uniform(0.8, 1.4))
            items.append((z, functools.partial(_draw_two_wheeler, x=x, z=z, base=street.curb_height, motor=motor,
                                               ridden=False, direction=float(rng.choice([-1.0, 1.0])))))
    return items


def _draw_scooter(canvas: _Canvas, cam: _Camera, rng: np.random.Generator, x: float, z: float, base: float,
                  ridden: bool, direction: float) -> None:
    """A side-view kick scooter (wheeled slow), optionally with a figure standing on its deck."""
    g = SCOOTER_GEOMETRY
    frame = _jitter(rng, _pick(rng, VEHICLE_COLOURS))
    tube = _min_width(cam, z, 0.04)
    parts = _wheel_parts(g["rear"], g["wheel"]) + _wheel_parts(g["front"], g["wheel"])
    parts += [(_limb(*g["deck"], max(tube, 0.05)), frame, TEX_PAINT), (_limb(*g["stem"], tube), frame, TEX_PAINT),
              (_limb(*g["bar"], tube), TYRE_COLOUR, TEX_PAINT)]
    x0 = x - direction * 0.45
    for local, colour, tex in parts:
        canvas.fill([_frontal(cam, x0, z, local, direction, base)], WHEELED_SLOW, colour, tex)
    if ridden:
        h = rng.uniform(1.5, 1.85)
        joints = {k: (u + 0.35, v) for k, (u, v) in _standing_joints(h, rng.uniform(-0.2, 0.2)).items()}
        parts = _figure_parts(joints, h, 0.25 * h)
        _draw_figure(canvas, cam, OTHER_RIDER, parts, _random_outfit(rng), x0, z, direction, base + 0.15)


def _scooter_items(cam: _Camera, street: _Street, detail: _StreetDetail) -> list[tuple[float, _DrawFn]]:
    """Kick scooters ridden along a road edge or standing on a sidewalk."""
    rng = detail.rng
    sides = [(s, g) for s, g in SIDES if street.walk[s] > street.curb[s]]
    if not sides or rng.random() > MAPILLARY_PRESENCE["kick_scooters"]:
        return []
    items = []
    for _ in range(int(rng.integers(1, 3))):
        side, sign = sides[int(rng.integers(len(sides)))]
        ridden = bool(rng.random() < MAPILLARY_PRESENCE["scooter_ridden"])
        if ridden:
            x, base = sign * (street.road[side] - rng.uniform(0.6, 1.2)), 0.0
        else:
            x, base = sign * rng.uniform(street.curb[side] + 0.4, street.walk[side] - 0.3), street.curb_height
        z = _depth_in_view(rng, cam, x, street.z_bottom * 1.05, 30.0)
        items.append((z, functools.partial(_draw_scooter, x=x, z=z, base=base, ridden=ridden,
                                           direction=float(rng.choice([-1.0, 1.0])))))
    return items
