"""Presence probabilities: how often each part of a scene appears (per scene, or per side of the
street where the key says so). ``PRESENCE`` is what both formats draw; ``MAPILLARY_PRESENCE`` the
parts drawn only for Mapillary, set so that every class shows up in a useful share of the images
while the long tail stays (road, sky and cars in nearly every image; animals and boats in few)."""

from __future__ import annotations

from types import MappingProxyType

PRESENCE = MappingProxyType({
    "buildings_per_side": 0.8, "cross_facade": 0.25, "distant_band": 0.85,
    "verge_per_side": 0.25, "wall_per_side": 0.33, "fence_per_side": 0.33,
    "hedge_per_side": 0.2, "guard_rail": 0.06, "parking_per_side": 0.08,
    "rails": 0.1, "train_on_rails": 0.8, "crosswalk": 0.3, "trees_per_side": 0.6,
    "poles": 0.75, "statics": 0.15, "persons": 0.62, "riders": 0.3,
    "parked_bicycles": 0.3, "parked_motorcycles": 0.08, "cars": 0.96,
    "truck": 0.15, "bus": 0.13, "caravan": 0.03, "trailer": 0.03,
    "ego_vehicle": 0.3, "rectification_border": 0.15, "unlabeled_clutter": 0.25,
    "building_shadow": 0.35, "sidewalk_joints": 0.5, "two_way": 0.6, "tree_pits_per_side": 0.3,
})

# Keys that only apply where their part can be (water and parking lots beside an open side, a shore
# beside water, a zebra across a side road, words in a lot or on a cycle track, a rider on a scooter,
# a boat on water) give the odds given that part.
MAPILLARY_PRESENCE = MappingProxyType({
    # street layout (street._random_street_detail)
    "bike_lane_per_side": 0.3, "shoulder_per_side": 0.2, "road_side_per_side": 0.35, "centre_feature": 0.7,
    "water": 0.45, "parking_lot": 0.7, "pedestrian_area": 0.2, "plain_crosswalk": 0.3, "stop_line": 0.4,
    "give_way_row": 0.2, "driveway": 0.25, "service_lane": 0.22, "road_works": 0.24,
    # nature
    "mountains": 0.18, "snow": 0.12, "sand_patch": 0.06, "sand_shore": 0.7,
    # markings
    "arrows": 0.5, "give_way_single": 0.15, "marking_text": 0.18, "symbol_other": 0.14, "zigzag": 0.14,
    "side_road_zebra": 0.75, "lot_text": 0.7, "track_text": 0.4, "path_dashes": 0.3,
    # roadside and structures
    "concrete_blocks": 0.12, "bollards": 0.16, "guard_rail_segment": 0.1, "store_sign_per_facade": 0.35,
    "name_plate_per_facade": 0.12, "wall_advert_per_facade": 0.06, "bridge": 0.12, "tunnel": 0.1,
    # furniture on poles
    "mapillary_lights": 0.45, "utility_poles": 0.25, "direction_signs": 0.22, "parking_sign": 0.16,
    "banner": 0.15, "cctv_camera": 0.15, "billboard": 0.12, "info_board": 0.2,
    # street objects
    "bench": 0.2, "bike_rack": 0.15, "fire_hydrant": 0.18, "junction_box": 0.18, "mailbox": 0.16,
    "parking_meter": 0.18, "phone_booth": 0.11, "trash_can": 0.25, "traffic_cones": 0.1, "water_valve": 0.2,
    "dynamic": 0.2, "manhole": 0.35, "catch_basin": 0.25, "pothole": 0.18,
    # people, animals, vehicles, overlays
    "kick_scooters": 0.22, "scooter_ridden": 0.6, "dog": 0.13, "birds": 0.18, "boat_on_water": 0.8,
    "boat_on_trailer": 0.05, "other_vehicle": 0.13, "extra_caravan": 0.1, "extra_trailer": 0.06,
    "car_mount": 0.12,
})

#: Odds of the feature along the centre lane line (when there is one, ``centre_feature``).
CENTRE_FEATURES = ("median", "island", "hatched", "separator")
CENTRE_FEATURE_PROBS = (0.25, 0.25, 0.25, 0.25)
