"""Street layout: lanes, parking strips, curbs, sidewalks, verges, building lines, guard rails, tram
track and crosswalk, as distances |X| in metres per side, plus the depth range drawn; and the
Mapillary-only layout on top of it (cycle tracks, shoulders, centre islands, outer areas, crossings,
side roads, road works) with the random stream its details are drawn from."""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from topics.data.scene.camera import _Camera
from topics.data.scene.presence import CENTRE_FEATURE_PROBS, CENTRE_FEATURES, MAPILLARY_PRESENCE, PRESENCE

SIDES = ((0, -1.0), (1, 1.0))  # (index, sign of X) for the left and right side


@dataclass(frozen=True)
class _Street:
    """Lateral layout of the street; distances are |X| in metres per side (left, right)."""

    road: tuple[float, float]  # road edge
    curb: tuple[float, float]  # curb (road edge plus an optional parking strip)
    walk: tuple[float, float]  # outer edge of the sidewalk (== curb when none)
    line: tuple[float, float]  # building line (outer edge of the terrain verge)
    lane_width: float
    n_lanes: int
    oncoming_lanes: int  # lanes counted from the left that carry oncoming traffic
    curb_height: float
    buildings: tuple[bool, bool]
    guard_rail: tuple[bool, bool]
    rail_x: float | None  # centre X of a tram track, if any
    crosswalk_z: float | None
    z_near: float  # nearest depth drawn (below the bottom image row)
    z_bottom: float  # depth seen at the bottom image row
    z_far: float  # depth of the far end of the street
    z_end: float  # where side buildings stop (a cross facade may close the street)


def _random_side_widths(rng: np.random.Generator, road: tuple[float, float], guard_rail: bool) -> dict:
    """Per side parking, sidewalk and verge widths; one side may get a guard rail instead of a sidewalk."""
    rail_side = int(rng.integers(2)) if guard_rail else -1
    out = {"curb": [], "walk": [], "line": [], "rail": []}
    for side, _ in SIDES:
        guarded = side == rail_side
        parking = 2.3 if (not guarded and rng.random() < PRESENCE["parking_per_side"]) else 0.0
        curb = road[side] + parking
        walk = curb if guarded else curb + rng.uniform(1.8, 4.5)
        verge = rng.uniform(3.0, 8.0) if guarded else (
            rng.uniform(1.0, 4.0) if rng.random() < PRESENCE["verge_per_side"] else 0.0)
        for key, value in (("curb", curb), ("walk", walk), ("line", walk + verge), ("rail", guarded)):
            out[key].append(value)
    return out


def _random_street(rng: np.random.Generator, cam: _Camera) -> _Street:
    """Lanes, sidewalks, verges, buildings, tram track and crosswalk of one street."""
    lane_w = rng.uniform(2.9, 3.6)
    n_lanes = int(rng.integers(2, 5))
    ego = int(rng.integers(n_lanes))
    left = max(0.8, (ego + 0.5) * lane_w + rng.uniform(-0.5, 0.5))
    road = (left, max(0.8, n_lanes * lane_w - left))
    rails = rng.random() < PRESENCE["rails"]
    sides = _random_side_widths(rng, road, rng.random() < PRESENCE["guard_rail"])
    buildings = tuple(bool(rng.random() < PRESENCE["buildings_per_side"]) and not sides["rail"][s]
                      for s, _ in SIDES)
    z_bottom = cam.depth_of_row(cam.height)
    z_far = rng.uniform(250.0, 400.0)
    cross = rng.random() < PRESENCE["cross_facade"]
    oncoming = ego if rng.random() < PRESENCE["two_way"] else 0
    return _Street(
        road=road, curb=tuple(sides["curb"]), walk=tuple(sides["walk"]), line=tuple(sides["line"]),
        lane_width=lane_w, n_lanes=n_lanes, oncoming_lanes=oncoming,
        curb_height=rng.uniform(0.1, 0.16), buildings=buildings, guard_rail=tuple(sides["rail"]),
        rail_x=(-left + (rng.integers(n_lanes) + 0.5) * lane_w) if rails else None,
        crosswalk_z=rng.uniform(max(8.0, z_bottom), 30.0) if rng.random() < PRESENCE["crosswalk"] else None,
        z_near=0.6 * z_bottom, z_bottom=z_bottom, z_far=z_far,
        z_end=rng.uniform(60.0, 150.0) if cross else z_far,
    )


class _Span(NamedTuple):
    """A stretch of one side of the street: side index and depth range."""

    side: int
    z0: float
    z1: float


@dataclass(frozen=True)
class _StreetDetail:
    """Mapillary-only layout of a street and ``rng``, the stream every Mapillary-only draw uses.

    Widths are metres (0: none); ``None``: absent. The shared scene never reads it, so rendering for
    Cityscapes consumes the scene's own stream exactly as without it.
    """

    rng: np.random.Generator
    bike_lane: tuple[float, float]  # width of a cycle track along each curb, on the sidewalk
    shoulder: tuple[float, float]  # width of a shoulder inside each road edge (sides without parking)
    road_side: tuple[bool, bool]  # gravel edge beside a guard rail, or between sidewalk and verge
    centre: str | None  # one of CENTRE_FEATURES along the lane line at centre_x
    centre_x: float
    centre_z: tuple[float, float]
    water_side: int | None  # an open side running down to water
    parking_lot: _Span | None  # beside an open side's sidewalk
    pedestrian_area: _Span | None  # a plaza over the sidewalk and verge
    plain_crosswalk_z: float | None  # a crossing without zebra stripes
    stop_line_z: float | None  # across the lanes of the camera's direction
    give_way_z: float | None  # a row of give-way triangles instead of a stop line
    driveway: _Span | None  # across a sidewalk, to a garage
    service_lane: _Span | None  # a side road leaving the street
    road_works: _Span | None  # the outer lane of a side closed off


def _ego_lanes(street: _Street) -> tuple[float, float]:
    """X range of the lanes in the camera's direction of travel."""
    return -street.road[0] + street.oncoming_lanes * street.lane_width, street.road[1]


def _centre_feature(rng: np.random.Generator, street: _Street) -> tuple[str | None, float, tuple[float, float]]:
    """Kind, X and depth range of the feature along the centre lane line (or none)."""
    if rng.random() > MAPILLARY_PRESENCE["centre_feature"]:
        return None, 0.0, (0.0, 0.0)
    kind = CENTRE_FEATURES[int(rng.choice(len(CENTRE_FEATURES), p=CENTRE_FEATURE_PROBS))]
    line = street.oncoming_lanes or int(rng.integers(1, street.n_lanes))
    x = -street.road[0] + line * street.lane_width
    near = max(street.z_bottom * 1.2, 7.0)
    z0 = rng.uniform(near, near + 15.0)
    length = {"median": (30.0, 150.0), "island": (4.0, 10.0), "hatched": (12.0, 35.0), "separator": (15.0, 60.0)}[kind]
    return kind, x, (z0, z0 + rng.uniform(*length))


def _span(rng: np.random.Generator, cam: _Camera, street: _Street, sides: list[int], near: float, far: float,
          length: tuple[float, float], key: str) -> _Span | None:
    """A stretch on one of ``sides`` starting between ``near`` and ``far`` (or where that side's road
    edge comes into view), with presence ``key``."""
    if not sides or rng.random() > MAPILLARY_PRESENCE[key]:
        return None
    side = sides[int(rng.integers(len(sides)))]
    near = max(near, 1.1 * cam.depth_in_view(SIDES[side][1] * street.road[side]))
    z0 = rng.uniform(near, max(far, near + 5.0))
    return _Span(side, z0, z0 + rng.uniform(*length))


def _random_street_detail(rng: np.random.Generator, cam: _Camera, street: _Street) -> _StreetDetail:
    """The Mapillary-only layout, drawn from ``rng`` (the detail stream, not the scene's own)."""
    p = MAPILLARY_PRESENCE
    near = max(street.z_bottom * 1.3, 6.0)
    walks = [s for s, _ in SIDES if street.walk[s] > street.curb[s]]
    open_sides = [s for s, _ in SIDES if not street.buildings[s]]
    bike = tuple(rng.uniform(1.2, 1.8) if street.walk[s] - street.curb[s] >= 3.0 and rng.random() < p["bike_lane_per_side"]
                 else 0.0 for s, _ in SIDES)
    shoulder = tuple(rng.uniform(0.6, 1.2) if street.curb[s] == street.road[s] and rng.random() < p["shoulder_per_side"]
                     else 0.0 for s, _ in SIDES)
    road_side = tuple(street.guard_rail[s] or (street.line[s] > street.walk[s] and rng.random() < p["road_side_per_side"])
                      for s, _ in SIDES)
    centre, centre_x, centre_z = _centre_feature(rng, street)
    water = open_sides[int(rng.integers(len(open_sides)))] if open_sides and rng.random() < p["water"] else None
    lot_sides = [s for s in open_sides if s in walks and s != water]
    plain = rng.uniform(max(8.0, street.z_bottom), 35.0) if rng.random() < p["plain_crosswalk"] else None
    if plain is not None and street.crosswalk_z is not None and abs(plain - street.crosswalk_z) < 6.0:
        plain = None
    crossing = street.crosswalk_z if street.crosswalk_z is not None else plain
    stop_at = (crossing if crossing is not None else rng.uniform(12.0, 30.0)) - rng.uniform(1.5, 3.0)
    stop = rng.random() < p["stop_line"]
    give_way = not stop and rng.random() < p["give_way_row"]
    visible = stop_at > street.z_bottom
    return _StreetDetail(
        rng=rng, bike_lane=bike, shoulder=shoulder, road_side=road_side,
        centre=centre, centre_x=centre_x, centre_z=centre_z, water_side=water,
        parking_lot=_span(rng, cam, street, lot_sides, near, 15.0, (20.0, 50.0), "parking_lot"),
        pedestrian_area=_span(rng, cam, street, walks, near, 25.0, (8.0, 25.0), "pedestrian_area"),
        plain_crosswalk_z=plain,
        stop_line_z=stop_at if stop and visible else None,
        give_way_z=stop_at if give_way and visible else None,
        driveway=_span(rng, cam, street, walks, near, 22.0, (2.6, 3.5), "driveway"),
        service_lane=_span(rng, cam, street, walks, max(near, 10.0), 28.0, (4.0, 6.0), "service_lane"),
        road_works=_span(rng, cam, street, walks, near, 25.0, (8.0, 20.0), "road_works"),
    )
