"""Vehicles: one box model and one shared palette for cars, trucks, buses, caravans, trailers and the
tram (train) on its rails; their shapes, parts, lane and parking slots. For Mapillary also other
vehicles (tractor-like: bonnet, glazed cab, big rear wheels) in the lanes, and boats (hull, cabin)
moored on the water or carried on a trailer, in the same palette."""

from __future__ import annotations

import functools
from dataclasses import dataclass, replace
from types import MappingProxyType

import numpy as np

from topics.data.scene.camera import _Camera
from topics.data.scene.canvas import _Canvas, _DrawFn
from topics.data.scene.geometry import (
    Polygon,
    _depth_in_view,
    _front_quads,
    _frontal,
    _ground_quad,
    _limb,
    _log_uniform,
    _min_width,
    _outline,
    _side_quads,
)
from topics.data.scene.labels import BOAT, BUS, CAR, CARAVAN, OTHER_VEHICLE, TRAILER, TRAIN, TRUCK, SceneLabel
from topics.data.scene.nature import WATER_LEVEL
from topics.data.scene.palette import (
    HEAD_LIGHT,
    HUB_COLOUR,
    LAMP_ON_COLOURS,
    PLATE_COLOUR,
    REAR_LIGHT,
    TEX_GLASS,
    TEX_METAL,
    TEX_PAINT,
    TYRE_COLOUR,
    VEHICLE_COLOURS,
    VEHICLE_GLASS,
    Colour,
    _jitter,
    _pick,
    _scaled,
)
from topics.data.scene.presence import MAPILLARY_PRESENCE, PRESENCE
from topics.data.scene.street import SIDES, _Street, _StreetDetail

#: Vehicle box sizes in metres: (length range, width range, height range).
VEHICLE_SIZES = MappingProxyType({
    "car": ((3.8, 4.9), (1.7, 1.95), (1.4, 1.65)),
    "truck": ((6.0, 10.0), (2.3, 2.55), (3.0, 3.8)),
    "bus": ((10.0, 18.0), (2.45, 2.6), (3.0, 3.4)),
    "train": ((22.0, 45.0), (2.5, 2.7), (3.4, 3.9)),
    "caravan": ((5.0, 7.5), (2.2, 2.4), (2.5, 2.9)),
    "trailer": ((4.0, 8.0), (2.2, 2.5), (1.3, 3.2)),
    "other": ((3.2, 4.4), (1.7, 2.1), (2.5, 2.9)),
})
VEHICLE_LABELS = MappingProxyType({
    "car": CAR, "truck": TRUCK, "bus": BUS, "train": TRAIN, "caravan": CARAVAN, "trailer": TRAILER,
    "other": OTHER_VEHICLE,
})
BOAT_TRAILER_SIZE = ((4.5, 6.5), (2.0, 2.3), (0.6, 0.7))


@dataclass(frozen=True)
class _Box:
    """Axis-aligned box in world metres with its base colour."""

    x0: float
    x1: float
    y0: float
    y1: float
    z0: float
    z1: float
    colour: Colour


@dataclass(frozen=True)
class _VehiclePlan:
    """Parts of one vehicle: body boxes, glass, lights and wheels (world metres)."""

    boxes: tuple[_Box, ...]
    side_windows: tuple[tuple[int, float, float, float, float], ...]  # (box, z0, z1, y0, y1)
    end_windows: tuple[tuple[int, float, float, float, float], ...]  # (box, x0, x1, y0, y1) on the box's z0 face
    lights: tuple[tuple[float, float, float, float], ...]  # (x0, x1, y0, y1) on the first box's z0 face
    wheels: tuple[tuple[float, float], ...]  # (z centre, radius)
    plate: bool = True  # licence plate on the end face (Cityscapes keeps the vehicle id under it)


def _box_faces(cam: _Camera, box: _Box) -> list[tuple[Polygon, float]]:
    """Visible faces of a box with a shading factor each (end, side, top)."""
    faces = [(_front_quads(cam, box.z0, box.x0, box.x1, box.y0, box.y1)[0], 1.0)]
    side_x = box.x0 if box.x0 > 0 else (box.x1 if box.x1 < 0 else None)
    if side_x is not None:
        faces.append((_side_quads(cam, side_x, box.z0, box.z1, box.y0, box.y1)[0], 0.8))
    if box.y1 < cam.cam_height:
        faces.append((_ground_quad(cam, box.x0, box.x1, box.z0, box.z1, box.y1), 1.12))
    return faces


def _car_plan(rng: np.random.Generator, x0: float, x1: float, z0: float, size: tuple, body: Colour,
              oncoming: bool) -> _VehiclePlan:
    """Low body plus a set-back cabin, two side windows, rear or front screen."""
    length, _, height = size
    belt = 0.56 * height
    set_back = 0.2 if not oncoming else 0.22  # the windscreen side of the cabin is longer
    cab0, cab1 = z0 + set_back * length, z0 + (set_back + 0.58) * length
    boxes = (_Box(x0, x1, 0.28 * height, belt, z0, z0 + length, body),
             _Box(x0 + 0.12, x1 - 0.12, belt, height, cab0, cab1, body))
    mid, top = (cab0 + cab1) / 2, height - 0.06
    windows = ((1, cab0 + 0.15, mid - 0.05, belt + 0.05, top), (1, mid + 0.05, cab1 - 0.15, belt + 0.05, top))
    screen = ((1, x0 + 0.2, x1 - 0.2, belt + 0.04, height - 0.05),)
    lamp_y = (0.45 * height, 0.52 * height)
    lights = ((x0 + 0.05, x0 + 0.35) + lamp_y, (x1 - 0.35, x1 - 0.05) + lamp_y)
    wheels = ((z0 + 0.18 * length, 0.31), (z0 + 0.8 * length, 0.31))
    return _VehiclePlan(boxes, windows, screen, lights, wheels)


def _truck_plan(rng: np.random.Generator, x0: float, x1: float, z0: float, size: tuple, body: Colour,
                oncoming: bool) -> _VehiclePlan:
    """Cab plus a taller cargo box in a second colour, two or three axles."""
    length, _, height = size
    cargo_colour = _jitter(rng, _pick(rng, VEHICLE_COLOURS))
    cab_h = min(height, rng.uniform(2.6, 3.0))
    if oncoming:
        cab, cargo = (z0, z0 + 2.3), (z0 + 2.4, z0 + length)
    else:
        cab, cargo = (z0 + length - 2.3, z0 + length), (z0, z0 + length - 2.4)
    chassis = _Box(x0 + 0.2, x1 - 0.2, 0.45, 0.95, z0, z0 + length, TYRE_COLOUR)
    cargo_box = _Box(x0, x1, 0.95, height, cargo[0], cargo[1], cargo_colour)
    cab_box = _Box(x0 + 0.05, x1 - 0.05, 0.5, cab_h, cab[0], cab[1], body)
    # painter's order inside the vehicle: the farther of cab and cargo first
    boxes = (chassis, cargo_box, cab_box) if oncoming else (chassis, cab_box, cargo_box)
    cab_index = 2 if oncoming else 1
    windows = ((cab_index, cab[0] + 0.3, cab[1] - 0.4, cab_h * 0.6, cab_h - 0.2),)
    screen = ((cab_index, x0 + 0.25, x1 - 0.25, cab_h * 0.6, cab_h - 0.15),) if oncoming else ()
    lights = ((x0 + 0.05, x0 + 0.3, 1.0, 1.2), (x1 - 0.3, x1 - 0.05, 1.0, 1.2))
    axles = [cab[0] + 1.1, cargo[0] + 1.2] + ([cargo[0] + 2.5] if length > 8.0 else [])
    return _VehiclePlan(boxes, windows, screen, lights, tuple((z, 0.5) for z in axles))


def _tractor_plan(rng: np.random.Generator, x0: float, x1: float, z0: float, size: tuple, body: Colour,
                  oncoming: bool) -> _VehiclePlan:
    """Low bonnet, a tall glazed cab over big rear wheels, small front wheels (other vehicle)."""
    length, _, height = size
    front, rear = (z0, z0 + 0.45 * length), (z0 + 0.45 * length, z0 + length)
    if not oncoming:
        front, rear = (z0 + 0.55 * length, z0 + length), (z0, z0 + 0.55 * length)
    chassis = _Box(x0 + 0.3, x1 - 0.3, 0.45, 0.9, z0, z0 + length, TYRE_COLOUR)
    bonnet = _Box(x0 + 0.25, x1 - 0.25, 0.7, 1.5, front[0], front[1], body)
    cab = _Box(x0 + 0.1, x1 - 0.1, 0.9, height, rear[0], rear[1], body)
    # painter's order inside the vehicle: the chassis (its near face carries the lights), then far to near
    boxes, cab_index = ((chassis, cab, bonnet), 1) if oncoming else ((chassis, bonnet, cab), 2)
    windows = ((cab_index, rear[0] + 0.15, rear[1] - 0.15, 1.6, height - 0.1),)
    screen = ((cab_index, x0 + 0.2, x1 - 0.2, 1.6, height - 0.1),)
    lights = ((x0 + 0.3, x0 + 0.5, 1.2, 1.35), (x1 - 0.5, x1 - 0.3, 1.2, 1.35))
    wheels = ((sum(rear) / 2, 0.75), (sum(front) / 2, 0.45))
    return _VehiclePlan(boxes, windows, screen, lights, wheels, plate=False)


def _long_plan(rng: np.random.Generator, x0: float, x1: float, z0: float, size: tuple, body: Colour,
               pitch: float, floor: float, wheel: float) -> _VehiclePlan:
    """Single long box with a window band (bus, train, caravan, trailer)."""
    length, _, height = size
    boxes = (_Box(x0, x1, floor, height, z0, z0 + length, body),)
    n = max(1, int((length - 1.5) / pitch))
    starts = z0 + 0.8 + np.arange(n) * (length - 1.3) / n
    band = (floor + 0.75 * (height - floor) * 0.55, floor + 0.9 * (height - floor))
    windows = tuple((0, float(s), float(s + 0.8 * (length - 1.3) / n), band[0], band[1]) for s in starts)
    screen = ((0, x0 + 0.15, x1 - 0.15, band[0], band[1]),)
    lights = ((x0 + 0.05, x0 + 0.3, floor + 0.3, floor + 0.5), (x1 - 0.3, x1 - 0.05, floor + 0.3, floor + 0.5))
    axles = (z0 + 0.2 * length, z0 + 0.8 * length) if length > 8 else (z0 + 0.55 * length,)
    return _VehiclePlan(boxes, windows, screen, lights, tuple((z, wheel) for z in axles))


def _vehicle_plan(rng: np.random.Generator, kind: str, x0: float, x1: float, z0: float, size: tuple,
                  body: Colour, oncoming: bool) -> _VehiclePlan:
    """Dispatch to the shape model of one vehicle class."""
    if kind == "car":
        return _car_plan(rng, x0, x1, z0, size, body, oncoming)
    if kind == "truck":
        return _truck_plan(rng, x0, x1, z0, size, body, oncoming)
    if kind == "other":
        return _tractor_plan(rng, x0, x1, z0, size, body, oncoming)
    if kind == "trailer":
        plan = _long_plan(rng, x0, x1, z0, size, body, 99.0, 0.55, 0.38)
        return replace(plan, side_windows=(), end_windows=())
    pitch, floor, wheel = {"bus": (1.7, 0.3, 0.5), "train": (1.9, 0.6, 0.4), "caravan": (2.6, 0.4, 0.34)}[kind]
    plan = _long_plan(rng, x0, x1, z0, size, body, pitch, floor, wheel)
    return replace(plan, plate=False) if kind == "train" else plan


def _draw_vehicle_details(canvas: _Canvas, cam: _Camera, plan: _VehiclePlan, label: SceneLabel, instance: int,
                          oncoming: bool) -> list[Polygon]:
    """Glass, lights and wheels drawn over the body; returns the wheel polygons."""
    for i, z0, z1, y0, y1 in plan.side_windows:
        box = plan.boxes[i]
        side_x = box.x0 if box.x0 > 0 else (box.x1 if box.x1 < 0 else None)
        if side_x is not None:
            canvas.fill(list(_side_quads(cam, side_x, z0, z1, y0, y1)), label, VEHICLE_GLASS, TEX_GLASS, instance)
    for i, x0, x1, y0, y1 in plan.end_windows:
        quad = _front_quads(cam, plan.boxes[i].z0, x0, x1, y0, y1)
        canvas.fill(list(quad), label, VEHICLE_GLASS, TEX_GLASS, instance)
    z_end = plan.boxes[0].z0
    lamp = HEAD_LIGHT if oncoming else REAR_LIGHT
    canvas.fill([_front_quads(cam, z_end, *light)[0] for light in plan.lights], label, lamp, TEX_PAINT, instance)
    if plan.plate:
        first = plan.boxes[0]
        xc, y0 = (first.x0 + first.x1) / 2, first.y0 + 0.06
        plate = _front_quads(cam, z_end, xc - 0.26, xc + 0.26, y0, y0 + 0.12)
        canvas.fill(list(plate), label, PLATE_COLOUR, TEX_PAINT, instance)
    x0, x1 = min(b.x0 for b in plan.boxes), max(b.x1 for b in plan.boxes)
    side_x = x0 if x0 > 0 else (x1 if x1 < 0 else None)
    wheels = []
    if side_x is not None:
        for zc, r in plan.wheels:
            t = np.linspace(0, 2 * np.pi, 14, endpoint=False)
            tyre = cam.project(side_x, r + r * np.sin(t), zc + r * np.cos(t))
            hub = cam.project(side_x, r + 0.55 * r * np.sin(t), zc + 0.55 * r * np.cos(t))
            canvas.fill([tyre], label, TYRE_COLOUR, TEX_PAINT, instance)
            canvas.fill([hub], label, HUB_COLOUR, TEX_METAL, instance)
            wheels.append(tyre)
    return wheels


def _draw_transit_end(canvas: _Canvas, cam: _Camera, rng: np.random.Generator, kind: str,
                      xs: tuple[float, float], z0: float, height: float, instance: int) -> None:
    """Bus/train end face extras: a skirt stripe and a destination display."""
    label, (x0, x1) = VEHICLE_LABELS[kind], xs
    floor = 0.6 if kind == "train" else 0.3
    stripe = _jitter(rng, _pick(rng, VEHICLE_COLOURS))
    canvas.fill(list(_front_quads(cam, z0, x0, x1, floor, floor + 0.45)), label, stripe, TEX_PAINT, instance)
    display = _front_quads(cam, z0, x0 + 0.4, x1 - 0.4, height - 0.42, height - 0.12)
    canvas.fill(list(display), label, TYRE_COLOUR, TEX_GLASS, instance)
    canvas.fill(list(_front_quads(cam, z0, x0 + 0.6, x0 + 1.4, height - 0.34, height - 0.2)), label,
                LAMP_ON_COLOURS[1], TEX_PAINT, instance)


def _draw_pantograph(canvas: _Canvas, cam: _Camera, xs: tuple[float, float], z0: float, height: float,
                     instance: int) -> list[Polygon]:
    """Current collector on a tram roof; drawn before the body so the roof edge hides it when near."""
    xc, zp = (xs[0] + xs[1]) / 2, z0 + 2.5
    w = _min_width(cam, zp, 0.05)
    arms = [_limb((xc - 0.5, height), (xc, height + 0.75), w), _limb((xc + 0.5, height), (xc, height + 0.75), w),
            _limb((xc - 0.7, height + 0.75), (xc + 0.7, height + 0.75), w)]
    polys = [_frontal(cam, 0.0, zp, arm) for arm in arms]
    canvas.fill(polys, TRAIN, TYRE_COLOUR, TEX_METAL, instance)
    return polys


def _draw_vehicle(canvas: _Canvas, cam: _Camera, rng: np.random.Generator, kind: str, x: float, z0: float,
                  size: tuple, oncoming: bool) -> None:
    """One vehicle instance: end tyres, body faces, details, contact shadow, outline."""
    label = VEHICLE_LABELS[kind]
    instance = canvas.new_instance(label)
    body = _jitter(rng, _pick(rng, VEHICLE_COLOURS))
    x0, x1 = x - size[1] / 2, x + size[1] / 2
    plan = _vehicle_plan(rng, kind, x0, x1, z0, size, body, oncoming)
    zt = z0 + 0.25 * min(size[0], 4.0)
    tyres = list(_front_quads(cam, zt, [x0 + 0.08, x1 - 0.33], [x0 + 0.33, x1 - 0.08], 0.0, 0.55))
    canvas.fill(tyres, label, TYRE_COLOUR, TEX_PAINT, instance)
    polys = list(tyres)
    if kind == "train":
        polys += _draw_pantograph(canvas, cam, (x0, x1), z0, size[2], instance)
    for box in plan.boxes:
        for face, shade in _box_faces(cam, box):
            canvas.fill([face], label, _scaled(box.colour, shade), TEX_PAINT, instance)
            polys.append(face)
    polys += _draw_vehicle_details(canvas, cam, plan, label, instance, oncoming)
    if kind in ("bus", "train"):
        _draw_transit_end(canvas, cam, rng, kind, (x0, x1), z0, size[2], instance)
    canvas.shadows.append((_ground_quad(cam, x0 - 0.2, x1 + 0.2, z0 - 0.3, z0 + size[0]), 0.5))
    outline = _outline(polys, cam.height, cam.width)
    if outline is not None:
        canvas.record(label, outline)


def _vehicle_kinds(rng: np.random.Generator) -> list[str]:
    """Which road vehicles appear in this scene (biggest first, to place them first)."""
    kinds = [k for k in ("truck", "bus", "caravan", "trailer") if rng.random() < PRESENCE[k]]
    if rng.random() < PRESENCE["cars"]:
        kinds += ["car"] * int(rng.integers(1, 8))
    return kinds


def _vehicle_slots(street: _Street) -> list[tuple[int, float, bool]]:
    """Candidate (occupancy key, centre X, oncoming) positions: lanes and parking spots."""
    slots = []
    for i in range(street.n_lanes):
        slots.append((i, -street.road[0] + (i + 0.5) * street.lane_width, i < street.oncoming_lanes))
    for side, sign in SIDES:
        if street.guard_rail[side]:
            continue
        key = (-1 - side) if street.curb[side] > street.road[side] else (0 if side == 0 else street.n_lanes - 1)
        slots.append((key, sign * (street.curb[side] - 1.15), False))
    return slots


def _free(occupied: dict[int, list[tuple[float, float]]], key: int, z0: float, z1: float) -> bool:
    """True when the depth range is free in that lane or parking slot (with a gap)."""
    return all(z1 + 1.5 < a or z0 > b + 1.5 for a, b in occupied.get(key, []))


def _vehicle_items(cam: _Camera, street: _Street, rng: np.random.Generator,
                   occupied: dict[int, list[tuple[float, float]]] | None = None) -> list[tuple[float, _DrawFn]]:
    """Cars, trucks, buses, caravans, trailers in lanes or parked, and a tram on its rails.

    The depth ranges taken per lane or parking slot are recorded in ``occupied`` (for the vehicles
    only Mapillary adds).
    """
    occupied = {} if occupied is None else occupied
    items = []
    kinds = _vehicle_kinds(rng)
    if street.rail_x is not None and rng.random() < PRESENCE["train_on_rails"]:
        lane = int(round((street.rail_x + street.road[0]) / street.lane_width - 0.5))
        kinds.insert(0, ("train", (lane, street.rail_x, lane < street.oncoming_lanes)))
    slots = _vehicle_slots(street)
    for kind in kinds:
        kind, fixed = kind if isinstance(kind, tuple) else (kind, None)
        size = tuple(rng.uniform(*r) for r in VEHICLE_SIZES[kind])
        z_max = 60.0 if kind == "car" else 45.0
        for _ in range(8):
            key, x, oncoming = fixed or slots[int(rng.integers(len(slots)))]
            if key < 0 and kind in ("bus", "truck", "train"):
                continue
            z0 = _log_uniform(rng, street.z_bottom * 0.9, z_max)
            if _free(occupied, key, z0, z0 + size[0]):
                occupied.setdefault(key, []).append((z0, z0 + size[0]))
                x += rng.uniform(-0.25, 0.25) if fixed is None else 0.0
                items.append((z0, functools.partial(_draw_vehicle, kind=kind, x=x, z0=z0, size=size,
                                                    oncoming=oncoming)))
                break
    return items


def _draw_boat(canvas: _Canvas, cam: _Camera, rng: np.random.Generator, x: float, z0: float, length: float,
               base: float, sign: float) -> None:
    """A boat lying along the street with its side on the plane X = x: hull with a raised bow, stern
    face, cabin with windows; ``sign`` points away from the camera across the hull."""
    hull_colour, cabin_colour = (_jitter(rng, _pick(rng, VEHICLE_COLOURS)) for _ in range(2))
    width, top = rng.uniform(1.8, 2.4), base + rng.uniform(0.8, 1.1)
    zs = np.array([z0, z0 + length - 1.2, z0 + length, z0])
    ys = np.array([base, base, top + 0.25, top])
    hull = cam.project(x, ys, zs)
    stern = _front_quads(cam, z0, min(x, x + sign * width), max(x, x + sign * width), base, top)
    canvas.fill(list(stern), BOAT, _scaled(hull_colour, 0.8), TEX_PAINT)
    canvas.fill([hull], BOAT, hull_colour, TEX_PAINT)
    cabin = (z0 + 0.25 * length, z0 + 0.6 * length)
    inset = x + sign * 0.3
    canvas.fill(list(_side_quads(cam, inset, *cabin, top, top + 1.1)), BOAT, cabin_colour, TEX_PAINT)
    canvas.fill(list(_side_quads(cam, inset, cabin[0] + 0.2, cabin[1] - 0.2, top + 0.5, top + 0.95)), BOAT,
                VEHICLE_GLASS, TEX_GLASS)


def _draw_boat_trailer(canvas: _Canvas, cam: _Camera, rng: np.random.Generator, x: float, z0: float,
                       size: tuple) -> None:
    """A low trailer carrying a boat (trailer and boat labels), parked facing away."""
    _draw_vehicle(canvas, cam, rng, "trailer", x, z0, size, False)
    x0, x1 = x - size[1] / 2, x + size[1] / 2
    near_x, sign = (x0, 1.0) if x0 > 0 else ((x1, -1.0) if x1 < 0 else (x0, 1.0))
    _draw_boat(canvas, cam, rng, near_x, z0 - 0.3, size[0] + 0.6, size[2], sign)


def _mapillary_vehicle_items(cam: _Camera, street: _Street, detail: _StreetDetail,
                             occupied: dict[int, list[tuple[float, float]]]) -> list[tuple[float, _DrawFn]]:
    """An other vehicle in a lane, a boat on a trailer in a free slot, a boat moored on the water, and
    more of the rare caravans and trailers (so that their classes have training images)."""
    rng = detail.rng
    items = []
    slots = _vehicle_slots(street)
    for kind, key in (("other", "other_vehicle"), ("boat_trailer", "boat_on_trailer"), ("caravan", "extra_caravan"),
                      ("trailer", "extra_trailer")):
        if rng.random() > MAPILLARY_PRESENCE[key]:
            continue
        size = tuple(rng.uniform(*r) for r in (BOAT_TRAILER_SIZE if kind == "boat_trailer" else VEHICLE_SIZES[kind]))
        for _ in range(8):
            slot, x, oncoming = slots[int(rng.integers(len(slots)))]
            z0 = _log_uniform(rng, street.z_bottom * 0.9, 40.0)
            if _free(occupied, slot, z0, z0 + size[0]):
                occupied.setdefault(slot, []).append((z0, z0 + size[0]))
                draw = (functools.partial(_draw_boat_trailer, x=x, z0=z0, size=size) if kind == "boat_trailer"
                        else functools.partial(_draw_vehicle, kind=kind, x=x, z0=z0, size=size, oncoming=oncoming))
                items.append((z0, draw))
                break
    if detail.water_side is not None and rng.random() < MAPILLARY_PRESENCE["boat_on_water"]:
        side, sign = SIDES[detail.water_side]
        x = sign * (street.line[side] + rng.uniform(3.0, 5.0))
        z0 = _depth_in_view(rng, cam, x, max(street.z_bottom * 1.5, 8.0), 35.0)
        items.append((z0, functools.partial(_draw_boat, x=x, z0=z0, length=rng.uniform(5.0, 9.0), base=WATER_LEVEL,
                                            sign=sign)))
    return items
