"""Label constants: every drawable label pairs a Cityscapes name and id with a Mapillary Vistas v2.0
index. A Mapillary class that Cityscapes merges into a parent (lane markings and crosswalks into road,
curbs into sidewalk, sign fronts and backs into traffic sign, bicyclists and motorcyclists into rider)
is a label of its own with the parent's Cityscapes id."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class SceneLabel:
    """A drawable label: Cityscapes name and id plus the Mapillary v2.0 index."""

    name: str
    cs_id: int
    mp_id: int


UNLABELED = SceneLabel("unlabeled", 0, 123)
EGO_VEHICLE = SceneLabel("ego vehicle", 1, 120)
RECTIFICATION_BORDER = SceneLabel("rectification border", 2, 123)
STATIC = SceneLabel("static", 4, 122)
ROAD = SceneLabel("road", 7, 21)
LANE_DASHED = SceneLabel("road", 7, 35)
LANE_SOLID = SceneLabel("road", 7, 36)
CROSSWALK = SceneLabel("road", 7, 45)
SIDEWALK = SceneLabel("sidewalk", 8, 24)
CURB = SceneLabel("sidewalk", 8, 4)
PARKING = SceneLabel("parking", 9, 17)
RAIL_TRACK = SceneLabel("rail track", 10, 20)
BUILDING = SceneLabel("building", 11, 27)
WALL = SceneLabel("wall", 12, 12)
FENCE = SceneLabel("fence", 13, 5)
GUARD_RAIL = SceneLabel("guard rail", 14, 6)
POLE = SceneLabel("pole", 17, 85)
TRAFFIC_LIGHT = SceneLabel("traffic light", 19, 90)
SIGN_FRONT = SceneLabel("traffic sign", 20, 100)
SIGN_BACK = SceneLabel("traffic sign", 20, 97)
VEGETATION = SceneLabel("vegetation", 21, 64)
TERRAIN = SceneLabel("terrain", 22, 63)
SKY = SceneLabel("sky", 23, 61)
PERSON = SceneLabel("person", 24, 30)
BICYCLIST = SceneLabel("rider", 25, 32)
MOTORCYCLIST = SceneLabel("rider", 25, 33)
CAR = SceneLabel("car", 26, 108)
TRUCK = SceneLabel("truck", 27, 114)
BUS = SceneLabel("bus", 28, 107)
CARAVAN = SceneLabel("caravan", 29, 109)
TRAILER = SceneLabel("trailer", 30, 113)
TRAIN = SceneLabel("train", 31, 111)
MOTORCYCLE = SceneLabel("motorcycle", 32, 110)
BICYCLE = SceneLabel("bicycle", 33, 105)

#: Cityscapes ids whose pixels get ``id * 1000 + k`` in the instance map.
INSTANCE_CLASS_IDS = frozenset(range(24, 34))
