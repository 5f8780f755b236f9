"""Street objects drawn only for Mapillary (the classes Cityscapes files under static, beside the shared
bins and benches of ``furniture``): benches, bike racks, fire hydrants, junction boxes, mailboxes,
parking meters, phone booths, trash cans, water valves, traffic cones and void dynamic clutter
standing on the sidewalks, as depth-sorted objects; and manholes, catch basins and potholes flat on
the road, drawn with the street surface.

Standing objects share one palette and metal texture and differ by silhouette and size; the flat
ones are all dark grey and differ by shape and place (a round lid in a lane, a grate at the road
edge, a ragged hole)."""

from __future__ import annotations

import functools

import numpy as np

from topics.data.scene.camera import _Camera
from topics.data.scene.canvas import _Canvas, _DrawFn
from topics.data.scene.geometry import _blob, _circle, _depth_in_view, _frontal, _ground_quad, _limb, _on_ground
from topics.data.scene.labels import (
    BENCH,
    BIKE_RACK,
    CATCH_BASIN,
    DYNAMIC,
    FIRE_HYDRANT,
    JUNCTION_BOX,
    MAILBOX,
    MANHOLE,
    PARKING_METER,
    PHONE_BOOTH,
    POTHOLE,
    TRAFFIC_CONE,
    TRASH_CAN,
    WATER_VALVE,
    SceneLabel,
)
from topics.data.scene.look import _Look
from topics.data.scene.palette import (
    LAMP_OFF,
    METAL_COLOURS,
    STREET_OBJECT_COLOURS,
    STRIPE_COLOUR,
    TEX_ASPHALT,
    TEX_GLASS,
    TEX_METAL,
    TEX_PAINT,
    UNLABELED_COLOURS,
    VEHICLE_GLASS,
    Colour,
    _jitter,
    _pick,
    _scaled,
)
from topics.data.scene.presence import MAPILLARY_PRESENCE
from topics.data.scene.street import SIDES, _Street, _StreetDetail


def _colour(rng: np.random.Generator) -> Colour:
    """A colour of the shared street-object palette."""
    return _jitter(rng, _pick(rng, STREET_OBJECT_COLOURS), 6.0)


def _fill_frontal(canvas: _Canvas, cam: _Camera, label: SceneLabel, colour: Colour, texture: int, x: float, z: float,
                  base: float, parts) -> None:
    """Fill local (across, up) shapes on the plane Z = z standing on ``base``."""
    canvas.fill([_frontal(cam, x, z, part, base=base) for part in parts], label, colour, texture)


def _rect(u0: float, u1: float, v0: float, v1: float) -> np.ndarray:
    """Local rectangle."""
    return np.array([(u0, v0), (u1, v0), (u1, v1), (u0, v1)])


def _draw_bench(canvas: _Canvas, cam: _Camera, rng: np.random.Generator, x: float, z: float, base: float) -> None:
    """Seat, backrest and two legs, seen from the front."""
    colour, w = _colour(rng), rng.uniform(1.4, 1.9)
    legs = [_rect(s * (w / 2 - 0.1) - 0.06, s * (w / 2 - 0.1) + 0.06, 0.0, 0.45) for s in (-1.0, 1.0)]
    _fill_frontal(canvas, cam, BENCH, _scaled(colour, 0.6), TEX_METAL, x, z + 0.3, base, legs)
    _fill_frontal(canvas, cam, BENCH, _scaled(colour, 0.85), TEX_METAL, x, z + 0.25, base,
                  [_rect(-w / 2, w / 2, 0.55, 0.85)])
    _fill_frontal(canvas, cam, BENCH, colour, TEX_METAL, x, z, base, [_rect(-w / 2, w / 2, 0.4, 0.48)])


def _draw_bike_rack(canvas: _Canvas, cam: _Camera, rng: np.random.Generator, x: float, z: float, base: float) -> None:
    """A row of inverted-U hoops."""
    colour = _colour(rng)
    hoops = []
    for u in (np.arange(int(rng.integers(2, 5))) - 1.0) * 0.7:
        hoops += [_limb((u - 0.3, 0.0), (u - 0.3, 0.75), 0.05), _limb((u + 0.3, 0.0), (u + 0.3, 0.75), 0.05),
                  _limb((u - 0.3, 0.75), (u + 0.3, 0.75), 0.05)]
    _fill_frontal(canvas, cam, BIKE_RACK, colour, TEX_METAL, x, z, base, hoops)


def _draw_fire_hydrant(canvas: _Canvas, cam: _Camera, rng: np.random.Generator, x: float, z: float,
                       base: float) -> None:
    """Barrel, domed cap and two side nozzles."""
    colour = _colour(rng)
    parts = [_rect(-0.13, 0.13, 0.0, 0.55), _circle((0.0, 0.55), 0.13, 0.1, 10), _rect(-0.22, 0.22, 0.32, 0.42),
             _rect(-0.17, 0.17, 0.0, 0.06)]
    _fill_frontal(canvas, cam, FIRE_HYDRANT, colour, TEX_METAL, x, z, base, parts)


def _draw_junction_box(canvas: _Canvas, cam: _Camera, rng: np.random.Generator, x: float, z: float,
                       base: float) -> None:
    """A cabinet with a door seam and a vent strip."""
    colour, w, h = _colour(rng), rng.uniform(0.5, 0.9), rng.uniform(0.9, 1.4)
    _fill_frontal(canvas, cam, JUNCTION_BOX, colour, TEX_METAL, x, z, base, [_rect(-w / 2, w / 2, 0.0, h)])
    details = [_rect(-0.01, 0.01, 0.08, h - 0.08), _rect(-w / 2 + 0.08, w / 2 - 0.08, h - 0.18, h - 0.12)]
    _fill_frontal(canvas, cam, JUNCTION_BOX, _scaled(colour, 0.7), TEX_METAL, x, z - 0.01, base, details)


def _draw_mailbox(canvas: _Canvas, cam: _Camera, rng: np.random.Generator, x: float, z: float, base: float) -> None:
    """A box with a slot on a pedestal."""
    colour = _colour(rng)
    _fill_frontal(canvas, cam, MAILBOX, _scaled(colour, 0.8), TEX_METAL, x, z, base, [_rect(-0.06, 0.06, 0.0, 0.8)])
    _fill_frontal(canvas, cam, MAILBOX, colour, TEX_METAL, x, z - 0.01, base,
                  [_rect(-0.24, 0.24, 0.75, 1.3), _circle((0.0, 1.3), 0.24, 0.12, 10)])
    _fill_frontal(canvas, cam, MAILBOX, LAMP_OFF, TEX_PAINT, x, z - 0.02, base, [_rect(-0.12, 0.12, 1.12, 1.16)])


def _draw_parking_meter(canvas: _Canvas, cam: _Camera, rng: np.random.Generator, x: float, z: float,
                        base: float) -> None:
    """A post with a head holding a small display."""
    colour = _colour(rng)
    _fill_frontal(canvas, cam, PARKING_METER, _scaled(colour, 0.8), TEX_METAL, x, z, base, [_rect(-0.04, 0.04, 0.0, 1.0)])
    _fill_frontal(canvas, cam, PARKING_METER, colour, TEX_METAL, x, z - 0.01, base, [_rect(-0.13, 0.13, 0.95, 1.35)])
    _fill_frontal(canvas, cam, PARKING_METER, VEHICLE_GLASS, TEX_GLASS, x, z - 0.02, base,
                  [_rect(-0.08, 0.08, 1.17, 1.28)])


def _draw_phone_booth(canvas: _Canvas, cam: _Camera, rng: np.random.Generator, x: float, z: float,
                      base: float) -> None:
    """A tall booth: frame, two glass panes and a roof band."""
    colour, w = _colour(rng), rng.uniform(0.9, 1.1)
    _fill_frontal(canvas, cam, PHONE_BOOTH, colour, TEX_METAL, x, z, base, [_rect(-w / 2, w / 2, 0.0, 2.35)])
    panes = [_rect(-w / 2 + 0.08, -0.04, 0.25, 2.0), _rect(0.04, w / 2 - 0.08, 0.25, 2.0)]
    _fill_frontal(canvas, cam, PHONE_BOOTH, VEHICLE_GLASS, TEX_GLASS, x, z - 0.01, base, panes)
    _fill_frontal(canvas, cam, PHONE_BOOTH, _scaled(colour, 1.2), TEX_METAL, x, z - 0.01, base,
                  [_rect(-w / 2, w / 2, 2.1, 2.3)])


def _draw_trash_can(canvas: _Canvas, cam: _Camera, rng: np.random.Generator, x: float, z: float, base: float) -> None:
    """A tapered bin with a lid band and a dark opening."""
    colour = _colour(rng)
    body = np.array([(-0.22, 0.0), (0.22, 0.0), (0.27, 0.85), (-0.27, 0.85)])
    _fill_frontal(canvas, cam, TRASH_CAN, colour, TEX_METAL, x, z, base, [body, _rect(-0.29, 0.29, 0.85, 0.97)])
    _fill_frontal(canvas, cam, TRASH_CAN, LAMP_OFF, TEX_PAINT, x, z - 0.01, base, [_rect(-0.15, 0.15, 0.72, 0.8)])


def _draw_water_valve(canvas: _Canvas, cam: _Camera, rng: np.random.Generator, x: float, z: float,
                      base: float) -> None:
    """A short standpipe with a cap and a hand wheel on top."""
    colour = _colour(rng)
    parts = [_rect(-0.07, 0.07, 0.0, 0.4), _rect(-0.1, 0.1, 0.38, 0.46), _circle((0.0, 0.5), 0.12, 0.03, 10)]
    _fill_frontal(canvas, cam, WATER_VALVE, colour, TEX_METAL, x, z, base, parts)


def _draw_dynamic(canvas: _Canvas, cam: _Camera, rng: np.random.Generator, x: float, z: float, base: float) -> None:
    """Stacked crates and bags left on the sidewalk (void dynamic)."""
    boxes, v = [], 0.0
    for _ in range(int(rng.integers(1, 4))):
        w, h = rng.uniform(0.35, 0.6), rng.uniform(0.25, 0.4)
        u = rng.uniform(-0.1, 0.1)
        boxes.append(_rect(u - w / 2, u + w / 2, v, v + h))
        v += h
    _fill_frontal(canvas, cam, DYNAMIC, _jitter(rng, _pick(rng, UNLABELED_COLOURS)), TEX_PAINT, x, z, base, boxes)


def _draw_cone(canvas: _Canvas, cam: _Camera, rng: np.random.Generator, x: float, z: float, base: float) -> None:
    """A traffic cone: square foot, tapered body, reflective band."""
    colour = _colour(rng)
    _fill_frontal(canvas, cam, TRAFFIC_CONE, _scaled(colour, 0.7), TEX_PAINT, x, z, base, [_rect(-0.2, 0.2, 0.0, 0.05)])
    body = np.array([(-0.15, 0.05), (0.15, 0.05), (0.04, 0.72), (-0.04, 0.72)])
    _fill_frontal(canvas, cam, TRAFFIC_CONE, colour, TEX_PAINT, x, z - 0.01, base, [body])
    _fill_frontal(canvas, cam, TRAFFIC_CONE, STRIPE_COLOUR, TEX_PAINT, x, z - 0.02, base,
                  [np.array([(-0.1, 0.3), (0.1, 0.3), (0.08, 0.42), (-0.08, 0.42)])])


#: Standing street objects: presence key, draw function, offset range from the curb (metres).
SIDEWALK_OBJECTS = (
    ("bench", _draw_bench, (1.0, 3.0)), ("bike_rack", _draw_bike_rack, (0.8, 3.0)),
    ("fire_hydrant", _draw_fire_hydrant, (0.3, 0.7)), ("junction_box", _draw_junction_box, (0.4, 3.0)),
    ("mailbox", _draw_mailbox, (0.4, 2.0)), ("parking_meter", _draw_parking_meter, (0.3, 0.6)),
    ("phone_booth", _draw_phone_booth, (1.0, 3.0)), ("trash_can", _draw_trash_can, (0.4, 3.0)),
    ("water_valve", _draw_water_valve, (0.3, 2.0)), ("dynamic", _draw_dynamic, (0.5, 3.0)),
)


def _cone_spots(rng: np.random.Generator, cam: _Camera, street: _Street,
                detail: _StreetDetail) -> list[tuple[float, float, float]]:
    """(x, z, base) of cones: a taper into the road-works closure, else a few along a road edge."""
    if detail.road_works is not None:
        side, z0, _ = detail.road_works
        sign, edge = SIDES[side][1], street.road[side]
        lateral = np.linspace(edge - 0.4, edge - street.lane_width + 0.5, 5)  # from the edge to the closure
        return [(sign * float(u), z0 - 8.0 + 2.0 * k, 0.0) for k, u in enumerate(lateral)]
    if rng.random() > MAPILLARY_PRESENCE["traffic_cones"]:
        return []
    side, sign = SIDES[int(rng.integers(2))]
    x = sign * (street.road[side] - 0.5)
    z0 = _depth_in_view(rng, cam, x, street.z_bottom * 1.1, 25.0)
    return [(x, z0 + 2.5 * k, 0.0) for k in range(int(rng.integers(2, 5)))]


def _street_object_items(cam: _Camera, street: _Street, detail: _StreetDetail) -> list[tuple[float, _DrawFn]]:
    """Standing street objects on the sidewalks and traffic cones on the road."""
    rng = detail.rng
    items = [(z, functools.partial(_draw_cone, x=x, z=z, base=base)) for x, z, base in _cone_spots(rng, cam, street, detail)]
    sides = [(s, g) for s, g in SIDES if street.walk[s] > street.curb[s] + 0.8]
    if not sides:
        return items
    for key, draw, (near, far) in SIDEWALK_OBJECTS:
        if rng.random() > MAPILLARY_PRESENCE[key]:
            continue
        side, sign = sides[int(rng.integers(len(sides)))]
        offset = rng.uniform(near, max(near, min(far, street.walk[side] - street.curb[side] - 0.3)))
        x = sign * (street.curb[side] + offset)
        z = _depth_in_view(rng, cam, x, street.z_bottom * 1.1, 30.0)
        items.append((z, functools.partial(draw, x=x, z=z, base=street.curb_height)))
    return items


def _draw_flat_objects(canvas: _Canvas, cam: _Camera, street: _Street, look: _Look, detail: _StreetDetail) -> None:
    """Manhole lids in the lanes, catch basins at the road edges and potholes, flat on the road."""
    rng, p = detail.rng, MAPILLARY_PRESENCE
    near = max(street.z_bottom, 4.0)
    iron = _scaled(_pick(rng, METAL_COLOURS[1:]), 0.6)
    if rng.random() < p["manhole"]:
        lane = int(rng.integers(street.n_lanes))
        x = -street.road[0] + (lane + rng.uniform(0.3, 0.7)) * street.lane_width
        lid = _on_ground(cam, x, rng.uniform(near, 25.0), _circle((0.0, 0.0), 0.35, 0.35, 14))
        canvas.fill([lid], MANHOLE, _jitter(rng, iron, 4.0), TEX_METAL)
    if rng.random() < p["catch_basin"]:
        side, sign = SIDES[int(rng.integers(2))]
        x, z = sign * (street.road[side] - 0.3), rng.uniform(near, 20.0)
        grate = _ground_quad(cam, x - 0.22, x + 0.22, z, z + 0.9)
        canvas.fill([grate], CATCH_BASIN, _jitter(rng, iron, 4.0), TEX_METAL)
        bars = [_ground_quad(cam, x - 0.18, x + 0.18, z + v, z + v + 0.06) for v in (0.15, 0.35, 0.55, 0.75)]
        canvas.fill(bars, CATCH_BASIN, _scaled(iron, 0.6), TEX_METAL)
    if rng.random() < p["pothole"]:
        x = rng.uniform(-street.road[0] + 0.5, street.road[1] - 0.5)
        hole = _on_ground(cam, x, rng.uniform(near, 20.0), _blob(rng, (0.0, 0.0), rng.uniform(0.3, 0.7), rng.uniform(0.5, 1.2)))
        canvas.fill([hole], POTHOLE, _jitter(rng, _scaled(look.road, 0.55), 4.0), TEX_ASPHALT)
