"""Figures: one model shared by persons and riders (outfit, standing or seated joints, body parts),
and the pedestrians on sidewalks and crosswalks."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from topics.data.scene.camera import _Camera
from topics.data.scene.canvas import _Canvas, _DrawFn
from topics.data.scene.geometry import _circle, _frontal, _limb, _log_uniform, _outline
from topics.data.scene.labels import PERSON, SceneLabel
from topics.data.scene.palette import CLOTHING_COLOURS, HAIR_COLOURS, SKIN_COLOURS, TEX_FABRIC, TEX_PAINT, Colour, _jitter, _pick
from topics.data.scene.presence import PRESENCE
from topics.data.scene.street import SIDES, _Street


@dataclass(frozen=True)
class _Outfit:
    """Colours of one figure: shirt, trousers, skin, hair (or helmet), shoes."""

    shirt: Colour
    pants: Colour
    skin: Colour
    hair: Colour


def _random_outfit(rng: np.random.Generator, helmet: bool = False) -> _Outfit:
    """Colours from the shared human palette."""
    hair = _pick(rng, CLOTHING_COLOURS if helmet else HAIR_COLOURS)
    return _Outfit(_jitter(rng, _pick(rng, CLOTHING_COLOURS)), _jitter(rng, _pick(rng, CLOTHING_COLOURS)),
                   _jitter(rng, _pick(rng, SKIN_COLOURS), 5.0), hair)


def _standing_joints(h: float, phase: float) -> dict[str, tuple[float, float]]:
    """Joint positions (local metres) of a walking figure of height ``h``."""
    stride, swing = 0.13 * h * phase, 0.07 * h * phase
    return {
        "hip": (0.0, 0.53 * h), "shoulder": (0.0, 0.81 * h), "head": (0.0, 0.915 * h),
        "l_hip": (-0.05 * h, 0.53 * h), "r_hip": (0.05 * h, 0.53 * h),
        "l_knee": (-0.055 * h + stride / 2, 0.28 * h), "r_knee": (0.055 * h - stride / 2, 0.28 * h),
        "l_foot": (-0.055 * h + stride, 0.02 * h), "r_foot": (0.055 * h - stride, 0.02 * h),
        "l_shoulder": (-0.12 * h, 0.79 * h), "r_shoulder": (0.12 * h, 0.79 * h),
        "l_hand": (-0.15 * h - swing, 0.44 * h), "r_hand": (0.15 * h + swing, 0.44 * h),
    }


def _knee(hip: np.ndarray, foot: np.ndarray, length: float) -> np.ndarray:
    """Knee of a two-segment leg (equal segments) bending forward (+u)."""
    d = foot - hip
    dist = float(np.hypot(*d))
    if dist >= 2 * length:
        return hip + d / 2
    mid = hip + d / 2
    perp = np.array([d[1], -d[0]]) / max(dist, 1e-6)
    if perp[0] < 0:
        perp = -perp
    return mid + perp * math.sqrt(length ** 2 - (dist / 2) ** 2)


def _seated_joints(h: float, hip: Sequence[float], hands: Sequence[float], pedals: Sequence[Sequence[float]],
                   lean: float) -> dict[str, tuple[float, float]]:
    """Joint positions of a figure sitting on a two-wheeler (side view, facing +u)."""
    hip = np.asarray(hip, float)
    axis = np.array([math.sin(lean), math.cos(lean)])
    shoulder = hip + 0.28 * h * axis
    head = shoulder + 0.11 * h * np.array([math.sin(lean * 0.5), math.cos(lean * 0.5)])
    feet = [np.asarray(p, float) for p in pedals]
    knees = [_knee(hip, f, 0.245 * h) for f in feet]
    return {
        "hip": tuple(hip), "shoulder": tuple(shoulder), "head": tuple(head),
        "l_hip": tuple(hip), "r_hip": tuple(hip), "l_knee": tuple(knees[0]), "r_knee": tuple(knees[1]),
        "l_foot": tuple(feet[0]), "r_foot": tuple(feet[1]),
        "l_shoulder": tuple(shoulder), "r_shoulder": tuple(shoulder),
        "l_hand": tuple(hands), "r_hand": tuple(hands),
    }


def _figure_parts(j: dict[str, tuple[float, float]], h: float, torso_w: float) -> list[tuple[np.ndarray, str]]:
    """Local polygons of a figure with the outfit field colouring each part."""
    hip, shoulder = np.asarray(j["hip"]), np.asarray(j["shoulder"])
    parts = []
    for s in ("l", "r"):
        parts.append((_limb(j[s + "_hip"], j[s + "_knee"], 0.08 * h), "pants"))
        parts.append((_limb(j[s + "_knee"], j[s + "_foot"], 0.065 * h), "pants"))
    axis = shoulder - hip
    n = np.array([-axis[1], axis[0]]) / max(float(np.hypot(*axis)), 1e-6)
    torso = np.array([hip + n * torso_w * 0.4, shoulder + n * torso_w * 0.5,
                      shoulder - n * torso_w * 0.5, hip - n * torso_w * 0.4])
    parts.append((torso, "shirt"))
    for s in ("l", "r"):
        parts.append((_limb(j[s + "_shoulder"], j[s + "_hand"], 0.055 * h), "shirt"))
    head = np.asarray(j["head"])
    parts.append((_circle(head, 0.065 * h, 0.07 * h, 12), "skin"))
    parts.append((_circle(head + [0, 0.025 * h], 0.062 * h, 0.045 * h, 10), "hair"))
    return parts


def _draw_figure(canvas: _Canvas, cam: _Camera, label: SceneLabel, parts: list[tuple[np.ndarray, str]],
                 outfit: _Outfit, x: float, z: float, direction: float, base: float) -> None:
    """Draw figure parts as one instance and record its outline."""
    instance = canvas.new_instance(label)
    polys = []
    tex = {"shirt": TEX_FABRIC, "pants": TEX_FABRIC, "skin": TEX_PAINT, "hair": TEX_FABRIC}
    for local, field in parts:
        poly = _frontal(cam, x, z, local, direction, base)
        canvas.fill([poly], label, getattr(outfit, field), tex[field], instance)
        polys.append(poly)
    outline = _outline(polys, cam.height, cam.width)
    if outline is not None:
        canvas.record(label, outline)


def _draw_person(canvas: _Canvas, cam: _Camera, rng: np.random.Generator, x: float, z: float, base: float,
                 height: float) -> None:
    """A walking pedestrian."""
    parts = _figure_parts(_standing_joints(height, rng.uniform(-1, 1)), height, 0.25 * height)
    _draw_figure(canvas, cam, PERSON, parts, _random_outfit(rng), x, z, 1.0, base)


def _person_items(cam: _Camera, street: _Street, rng: np.random.Generator) -> list[tuple[float, _DrawFn]]:
    """Pedestrians on the sidewalks and on the crosswalk."""
    sides = [(s, g) for s, g in SIDES if street.walk[s] > street.curb[s]]
    if not sides or rng.random() > PRESENCE["persons"]:
        return []
    items = []
    for _ in range(int(rng.integers(1, 7))):
        height = rng.uniform(1.55, 1.95) if rng.random() > 0.1 else rng.uniform(1.0, 1.4)
        if street.crosswalk_z is not None and rng.random() < 0.25:
            z = street.crosswalk_z + rng.uniform(0.5, 2.5)
            x, base = rng.uniform(-street.road[0], street.road[1]), 0.0
        else:
            side, sign = sides[int(rng.integers(len(sides)))]
            z = _log_uniform(rng, street.z_bottom * 1.05, 45.0)
            x, base = sign * rng.uniform(street.curb[side] + 0.3, street.walk[side] - 0.2), street.curb_height
        items.append((z, functools.partial(_draw_person, x=x, z=z, base=base, height=height)))
    return items
