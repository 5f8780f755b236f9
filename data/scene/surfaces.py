"""Flat surfaces drawn only for Mapillary, over the shared street surface: road shoulders, plain
crossings with their curb cuts, a raised median or traffic island, cycle tracks, a side road
(service lane), a driveway, a parking lot (bays and aisle), a pedestrian plaza, gravel road sides and
the dug-up ground of road works (void ground).

Drivable surfaces take the road colour and pedestrian ones the sidewalk colour, each with a shift
smaller than the texture noise; flat barriers (median, road side) take the curb colour. Siblings
are told apart by where they lie, their extent and their edges."""

from __future__ import annotations

import numpy as np

from topics.data.scene.camera import _Camera
from topics.data.scene.canvas import _Canvas
from topics.data.scene.geometry import _front_quads, _ground_quad, _ground_quads_x, _ground_quads_z, _side_quads, _visible
from topics.data.scene.labels import (
    BIKE_LANE,
    CROSSWALK_PLAIN,
    CURB,
    CURB_CUT,
    DRIVEWAY,
    GROUND,
    PARKING,
    PARKING_AISLE,
    PEDESTRIAN_AREA,
    ROAD_MEDIAN,
    ROAD_SHOULDER,
    ROAD_SIDE,
    SERVICE_LANE,
    TRAFFIC_ISLAND,
    SceneLabel,
)
from topics.data.scene.look import _Look
from topics.data.scene.palette import BIKE_LANE_SHIFT, DIRT_COLOURS, TEX_ASPHALT, TEX_GRAIN, Colour, _jitter, _pick, _scaled
from topics.data.scene.street import SIDES, _Street, _StreetDetail

LOT_ROWS = ((0.0, 4.5, "aisle"), (4.5, 9.5, "bays"))  # parking lot rows, metres beyond the sidewalk
CROSSING_LENGTH = 3.0  # depth of a crossing, metres
CURB_CUT_WIDTH = 1.0
ISLAND_HEIGHT = 0.15


def _draw_shoulders(canvas: _Canvas, cam: _Camera, street: _Street, look: _Look, detail: _StreetDetail) -> None:
    """Shoulder strips inside the road edges (their edge line is a marking)."""
    for side, sign in SIDES:
        width = detail.shoulder[side]
        if width:
            edge = street.road[side]
            quad = _ground_quad(cam, sign * (edge - width), sign * edge, street.z_near, street.z_far)
            canvas.fill([quad], ROAD_SHOULDER, _jitter(detail.rng, look.road, 3.0), TEX_ASPHALT)


def _crossing_depths(street: _Street, detail: _StreetDetail) -> list[float]:
    """Near depth of every crossing: the zebra crosswalk and the plain one."""
    return [z for z in (street.crosswalk_z, detail.plain_crosswalk_z) if z is not None]


def _draw_crossings(canvas: _Canvas, cam: _Camera, street: _Street, look: _Look, detail: _StreetDetail) -> None:
    """The plain crossing's surface, and lowered curb cuts where any crossing meets a sidewalk."""
    rng = detail.rng
    if detail.plain_crosswalk_z is not None:
        z0 = detail.plain_crosswalk_z
        quad = _ground_quad(cam, -street.road[0], street.road[1], z0, z0 + CROSSING_LENGTH)
        canvas.fill([quad], CROSSWALK_PLAIN, _jitter(rng, look.road, 3.0), TEX_ASPHALT)
    cuts = []
    for z0 in _crossing_depths(street, detail):
        for side, sign in SIDES:
            if street.walk[side] > street.curb[side]:
                inner = street.curb[side] - 0.05
                cuts.append(_ground_quad(cam, sign * inner, sign * (inner + CURB_CUT_WIDTH), z0 + 0.3,
                                         z0 + CROSSING_LENGTH - 0.3, 0.35 * street.curb_height))
    canvas.fill(cuts, CURB_CUT, _jitter(rng, look.sidewalk, 3.0), TEX_ASPHALT)


def _draw_raised_strip(canvas: _Canvas, cam: _Camera, x0: float, x1: float, z0: float, z1: float,
                       top: tuple[SceneLabel, Colour], face: tuple[SceneLabel, Colour]) -> None:
    """A low box on the road: the face toward the camera, the near end, then the top."""
    near_x = x0 if x0 > 0 else (x1 if x1 < 0 else None)
    if near_x is not None:
        canvas.fill(list(_side_quads(cam, near_x, z0, z1, 0.0, ISLAND_HEIGHT)), *face, TEX_ASPHALT)
    canvas.fill(list(_front_quads(cam, z0, x0, x1, 0.0, ISLAND_HEIGHT)), *face, TEX_ASPHALT)
    canvas.fill([_ground_quad(cam, x0, x1, z0, z1, ISLAND_HEIGHT)], *top, TEX_ASPHALT)


def _draw_centre(canvas: _Canvas, cam: _Camera, street: _Street, look: _Look, detail: _StreetDetail) -> None:
    """A long raised median or a short traffic island (curbs round a sidewalk-coloured top)."""
    if detail.centre not in ("median", "island"):
        return
    rng = detail.rng
    half = rng.uniform(0.3, 0.7) if detail.centre == "median" else rng.uniform(0.6, 1.1)
    x0, x1 = detail.centre_x - half, detail.centre_x + half
    curb = _jitter(rng, _scaled(look.sidewalk, 1.25), 4.0)
    if detail.centre == "median":
        top, face = (ROAD_MEDIAN, curb), (ROAD_MEDIAN, _scaled(curb, 0.85))
    else:
        top, face = (TRAFFIC_ISLAND, _jitter(rng, look.sidewalk, 3.0)), (CURB, curb)
    _draw_raised_strip(canvas, cam, x0, x1, *detail.centre_z, top, face)


def _draw_bike_lanes(canvas: _Canvas, cam: _Camera, street: _Street, look: _Look, detail: _StreetDetail) -> None:
    """Cycle tracks on the road side of the sidewalks, a warm shift of the sidewalk colour."""
    colour = tuple(c + s for c, s in zip(look.sidewalk, BIKE_LANE_SHIFT))
    for side, sign in SIDES:
        width = detail.bike_lane[side]
        if width:
            inner = street.curb[side]
            quad = _ground_quad(cam, sign * inner, sign * (inner + width), street.z_near, street.z_far, street.curb_height)
            canvas.fill([quad], BIKE_LANE, _jitter(detail.rng, colour, 2.0), TEX_ASPHALT)


def _draw_side_road(canvas: _Canvas, cam: _Camera, street: _Street, look: _Look, detail: _StreetDetail) -> None:
    """A service lane leaving the street across the sidewalk and past the building line."""
    if detail.service_lane is None:
        return
    side, z0, z1 = detail.service_lane
    sign = SIDES[side][1]
    quad = _ground_quad(cam, sign * street.road[side], sign * (street.line[side] + 40.0), z0, z1, 0.02)
    canvas.fill([quad], SERVICE_LANE, _jitter(detail.rng, look.road, 4.0), TEX_ASPHALT)


def _draw_driveway(canvas: _Canvas, cam: _Camera, street: _Street, look: _Look, detail: _StreetDetail) -> None:
    """A driveway across the sidewalk and verge up to the building line (a garage stands there)."""
    if detail.driveway is None:
        return
    side, z0, z1 = detail.driveway
    sign = SIDES[side][1]
    quad = _ground_quad(cam, sign * street.curb[side], sign * street.line[side], z0, z1, street.curb_height)
    canvas.fill([quad], DRIVEWAY, _jitter(detail.rng, look.road, 4.0), TEX_ASPHALT)


def _draw_parking_lot(canvas: _Canvas, cam: _Camera, street: _Street, look: _Look, detail: _StreetDetail) -> None:
    """An aisle along an open side's sidewalk and a row of bays beyond it (bay lines are markings)."""
    if detail.parking_lot is None:
        return
    rng = detail.rng
    side, z0, z1 = detail.parking_lot
    sign, start = SIDES[side][1], street.walk[side]
    for near, far, kind in LOT_ROWS:
        label = PARKING if kind == "bays" else PARKING_AISLE
        quad = _ground_quad(cam, sign * (start + near), sign * (start + far), z0, z1, street.curb_height)
        canvas.fill([quad], label, _jitter(rng, look.road, 4.0), TEX_ASPHALT)


def _draw_pedestrian_area(canvas: _Canvas, cam: _Camera, street: _Street, look: _Look, detail: _StreetDetail) -> None:
    """A tiled plaza over a stretch of sidewalk and verge (wider on an open side)."""
    if detail.pedestrian_area is None:
        return
    rng = detail.rng
    side, z0, z1 = detail.pedestrian_area
    sign = SIDES[side][1]
    inner = street.curb[side]
    outer = max(street.line[side], street.walk[side]) + (0.0 if street.buildings[side] else 6.0)
    colour = _jitter(rng, look.sidewalk, 4.0)
    h = street.curb_height
    canvas.fill([_ground_quad(cam, sign * inner, sign * outer, z0, z1, h)], PEDESTRIAN_AREA, colour, TEX_ASPHALT)
    tile = rng.uniform(0.8, 1.6)
    zs = np.arange(z0 + tile, z1, tile)
    joints = _visible(_ground_quads_x(cam, sign * inner, sign * outer, zs, zs + 0.06, h), 0.8)
    xs = sign * np.arange(inner + tile, outer, tile)
    joints += _visible(_ground_quads_z(cam, xs, xs + sign * 0.06, z0, z1, h), 0.8)
    canvas.fill(joints, PEDESTRIAN_AREA, _scaled(colour, 0.86), TEX_ASPHALT)


def _draw_road_sides(canvas: _Canvas, cam: _Camera, street: _Street, look: _Look, detail: _StreetDetail) -> None:
    """Gravel edges: beside a guard-railed road, or between a sidewalk and its verge."""
    colour = _jitter(detail.rng, _scaled(look.sidewalk, 1.2), 5.0)
    strips = []
    for side, sign in SIDES:
        if not detail.road_side[side]:
            continue
        if street.guard_rail[side]:
            x0, x1, y = street.road[side], street.road[side] + 1.0, 0.03
        else:
            x0, y = street.walk[side], street.curb_height + 0.02
            x1 = min(x0 + detail.rng.uniform(0.3, 0.6), street.line[side])
        strips.append(_ground_quad(cam, sign * x0, sign * x1, street.z_near, street.z_far, y))
    canvas.fill(strips, ROAD_SIDE, colour, TEX_GRAIN)


def _draw_dug_ground(canvas: _Canvas, cam: _Camera, street: _Street, detail: _StreetDetail) -> None:
    """Bare earth inside the closed-off lane of road works (void ground)."""
    if detail.road_works is None:
        return
    side, z0, z1 = detail.road_works
    sign, edge = SIDES[side][1], street.road[side]
    quad = _ground_quad(cam, sign * (edge - street.lane_width + 0.7), sign * (edge - 0.5), z0 + 1.0, z1 - 1.0, 0.02)
    canvas.fill([quad], GROUND, _jitter(detail.rng, _pick(detail.rng, DIRT_COLOURS)), TEX_GRAIN)


def _draw_surfaces(canvas: _Canvas, cam: _Camera, street: _Street, look: _Look, detail: _StreetDetail) -> None:
    """Every Mapillary-only flat surface, road level first, then the raised and outer ones."""
    _draw_shoulders(canvas, cam, street, look, detail)
    _draw_crossings(canvas, cam, street, look, detail)
    _draw_dug_ground(canvas, cam, street, detail)
    _draw_centre(canvas, cam, street, look, detail)
    _draw_bike_lanes(canvas, cam, street, look, detail)
    _draw_parking_lot(canvas, cam, street, look, detail)
    _draw_pedestrian_area(canvas, cam, street, look, detail)
    _draw_road_sides(canvas, cam, street, look, detail)
    _draw_driveway(canvas, cam, street, look, detail)
    _draw_side_road(canvas, cam, street, look, detail)
