"""Street layout: lanes, parking strips, curbs, sidewalks, verges, building lines, guard rails, tram
track and crosswalk, as distances |X| in metres per side, plus the depth range drawn."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from topics.data.scene.camera import _Camera
from topics.data.scene.presence import PRESENCE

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
