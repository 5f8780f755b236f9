"""Presence probabilities: how often each part of a scene appears (per scene, or per side of the
street where the key says so)."""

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
