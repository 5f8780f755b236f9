"""Label constants: every drawable label pairs a Cityscapes name and id with a Mapillary Vistas v2.0
index. A Mapillary class that Cityscapes merges into a parent (lane markings and crosswalks into road,
curbs into sidewalk, sign fronts and backs into traffic sign, bicyclists and motorcyclists into rider)
is a label of its own with the parent's Cityscapes id.

The first block is what both formats draw; the second the classes drawn only for Mapillary (each with
the Cityscapes id the same pixels would get, though Cityscapes output never contains them)."""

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

# --------------------------------------------------------------------------
# Drawn only for Mapillary (data/scene/* with ``detail``), grouped as in the Mapillary tree.
# --------------------------------------------------------------------------

# void
CAR_MOUNT = SceneLabel("ego vehicle", 1, 118)
DYNAMIC = SceneLabel("dynamic", 5, 119)
GROUND = SceneLabel("ground", 6, 121)
# nature
MOUNTAIN = SceneLabel("vegetation", 21, 59)
SAND = SceneLabel("terrain", 22, 60)
SNOW = SceneLabel("terrain", 22, 62)
WATER = SceneLabel("terrain", 22, 65)
# construction: flat
BIKE_LANE = SceneLabel("sidewalk", 8, 13)
CROSSWALK_PLAIN = SceneLabel("road", 7, 14)
CURB_CUT = SceneLabel("sidewalk", 8, 15)
DRIVEWAY = SceneLabel("sidewalk", 8, 16)
PARKING_AISLE = SceneLabel("parking", 9, 18)
PEDESTRIAN_AREA = SceneLabel("sidewalk", 8, 19)
ROAD_SHOULDER = SceneLabel("road", 7, 22)
SERVICE_LANE = SceneLabel("road", 7, 23)
TRAFFIC_ISLAND = SceneLabel("sidewalk", 8, 25)
# construction: barriers
CONCRETE_BLOCK = SceneLabel("wall", 12, 3)
OTHER_BARRIER = SceneLabel("fence", 13, 7)
ROAD_MEDIAN = SceneLabel("sidewalk", 8, 8)
ROAD_SIDE = SceneLabel("ground", 6, 9)
SEPARATOR = SceneLabel("guard rail", 14, 10)
TEMPORARY_BARRIER = SceneLabel("fence", 13, 11)
# construction: structures
BRIDGE = SceneLabel("bridge", 15, 26)
GARAGE = SceneLabel("building", 11, 28)
TUNNEL = SceneLabel("tunnel", 16, 29)
# human
OTHER_RIDER = SceneLabel("rider", 25, 34)
# animal
BIRD = SceneLabel("dynamic", 5, 0)
GROUND_ANIMAL = SceneLabel("dynamic", 5, 1)
# marking (paint on the carriageway)
LANE_ZIGZAG = SceneLabel("road", 7, 37)
ARROW_LEFT = SceneLabel("road", 7, 39)
ARROW_OTHER = SceneLabel("road", 7, 40)
ARROW_RIGHT = SceneLabel("road", 7, 41)
ARROW_SPLIT_LEFT = SceneLabel("road", 7, 42)
ARROW_SPLIT_RIGHT = SceneLabel("road", 7, 43)
ARROW_STRAIGHT = SceneLabel("road", 7, 44)
GIVE_WAY_ROW = SceneLabel("road", 7, 46)
GIVE_WAY_SINGLE = SceneLabel("road", 7, 47)
HATCHED_CHEVRON = SceneLabel("road", 7, 48)
HATCHED_DIAGONAL = SceneLabel("road", 7, 49)
OTHER_MARKING = SceneLabel("road", 7, 50)
STOP_LINE = SceneLabel("road", 7, 51)
SYMBOL_BICYCLE = SceneLabel("sidewalk", 8, 52)
SYMBOL_OTHER = SceneLabel("road", 7, 53)
MARKING_TEXT = SceneLabel("road", 7, 54)
# marking-only (paint off the carriageway: shared path, side road, parking lot and strips)
PATH_DASHED = SceneLabel("sidewalk", 8, 55)
SIDE_ROAD_ZEBRA = SceneLabel("road", 7, 56)
BAY_LINE = SceneLabel("parking", 9, 57)
OFF_ROAD_TEXT = SceneLabel("road", 7, 58)
# object: static-flat
CATCH_BASIN = SceneLabel("road", 7, 69)
MANHOLE = SceneLabel("road", 7, 74)
POTHOLE = SceneLabel("road", 7, 77)
# object: street furniture
BANNER = SceneLabel("static", 4, 66)
BENCH = SceneLabel("static", 4, 67)
BIKE_RACK = SceneLabel("static", 4, 68)
CCTV_CAMERA = SceneLabel("static", 4, 70)
FIRE_HYDRANT = SceneLabel("static", 4, 71)
JUNCTION_BOX = SceneLabel("static", 4, 72)
MAILBOX = SceneLabel("static", 4, 73)
PARKING_METER = SceneLabel("static", 4, 75)
PHONE_BOOTH = SceneLabel("static", 4, 76)
STREET_LIGHT = SceneLabel("pole", 17, 84)
TRAFFIC_CONE = SceneLabel("static", 4, 89)
TRASH_CAN = SceneLabel("static", 4, 104)
WATER_VALVE = SceneLabel("static", 4, 117)
# object: signage (not traffic signs)
AD_SIGN = SceneLabel("static", 4, 78)
SIGNAGE_BACK = SceneLabel("static", 4, 80)
INFO_SIGN = SceneLabel("static", 4, 81)
OTHER_SIGN = SceneLabel("static", 4, 82)
STORE_SIGN = SceneLabel("static", 4, 83)
# object: supports
SIGN_FRAME = SceneLabel("pole", 17, 87)
UTILITY_POLE = SceneLabel("pole", 17, 88)
# object: traffic lights (the shared three-lamp light is upright, the two-lamp one pedestrians)
LIGHT_PEDESTRIANS = SceneLabel("traffic light", 19, 91)
LIGHT_UPRIGHT = SceneLabel("traffic light", 19, 92)
LIGHT_HORIZONTAL = SceneLabel("traffic light", 19, 93)
LIGHT_CYCLISTS = SceneLabel("traffic light", 19, 94)
LIGHT_OTHER = SceneLabel("traffic light", 19, 95)
# object: traffic signs
DIRECTION_BACK = SceneLabel("traffic sign", 20, 98)
DIRECTION_FRONT = SceneLabel("traffic sign", 20, 99)
PARKING_SIGN = SceneLabel("traffic sign", 20, 101)
TEMPORARY_SIGN_BACK = SceneLabel("traffic sign", 20, 102)
TEMPORARY_SIGN_FRONT = SceneLabel("traffic sign", 20, 103)
# object: vehicles
BOAT = SceneLabel("dynamic", 5, 106)
OTHER_VEHICLE = SceneLabel("dynamic", 5, 112)
WHEELED_SLOW = SceneLabel("dynamic", 5, 116)

#: Cityscapes ids whose pixels get ``id * 1000 + k`` in the instance map.
INSTANCE_CLASS_IDS = frozenset(range(24, 34))
