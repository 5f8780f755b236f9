"""Background: sky, ground, distant skyline and the street surface (road, parking strips, tram track,
lane markings, crosswalk, curbs, sidewalks, verges), drawn below every standing object; for Mapillary
also the mountains, the nature ground, the extra flat surfaces and the extra markings."""

from __future__ import annotations

import numpy as np

from topics.data.scene.camera import _Camera
from topics.data.scene.canvas import _Canvas
from topics.data.scene.geometry import _front_quads, _frontal, _ground_quad, _ground_quads_x, _side_quads, _visible
from topics.data.scene.labels import (
    BAY_LINE,
    BUILDING,
    CROSSWALK,
    CURB,
    LANE_DASHED,
    LANE_SOLID,
    PARKING,
    RAIL_TRACK,
    ROAD,
    SIDEWALK,
    SKY,
    TERRAIN,
    UNLABELED,
    VEGETATION,
    SceneLabel,
)
from topics.data.scene.look import _Look
from topics.data.scene.markings import _draw_mapillary_markings
from topics.data.scene.nature import _draw_mountains, _draw_nature_ground
from topics.data.scene.palette import (
    CONSTRUCTION_COLOURS,
    METAL_COLOURS,
    TERRAIN_COLOURS,
    TEX_ASPHALT,
    TEX_FOLIAGE,
    TEX_GRASS,
    TEX_METAL,
    TEX_PAINT,
    TEX_PLASTER,
    TEX_SKY,
    UNLABELED_COLOURS,
    VEGETATION_COLOURS,
    _jitter,
    _pick,
    _scaled,
)
from topics.data.scene.presence import PRESENCE
from topics.data.scene.street import SIDES, _Street, _StreetDetail
from topics.data.scene.surfaces import _draw_surfaces

SKY_BANDS = 32  # the sky gradient is drawn as this many horizontal bands


def _draw_ground(canvas: _Canvas, cam: _Camera, street: _Street, rng: np.random.Generator) -> None:
    """Base ground below the horizon: terrain beside open sides, unlabeled behind buildings."""
    for side, sign in SIDES:
        extent = sign * 3.0 * street.z_far
        quad = _ground_quad(cam, 0.0, extent, street.z_near, street.z_far)
        if street.buildings[side]:
            canvas.fill([quad], UNLABELED, _jitter(rng, _pick(rng, UNLABELED_COLOURS)), TEX_ASPHALT, record=True)
        else:
            canvas.fill([quad], TERRAIN, _jitter(rng, _pick(rng, TERRAIN_COLOURS)), TEX_GRASS, record=True)


def _draw_distant_band(canvas: _Canvas, cam: _Camera, street: _Street, rng: np.random.Generator) -> None:
    """A far skyline or tree line along the horizon, closing the view."""
    if rng.random() > PRESENCE["distant_band"]:
        return
    z = street.z_far
    if rng.random() < 0.5:
        edges = np.cumsum(rng.uniform(0.03, 0.12, 40) * z) - 1.5 * z
        edges = edges[edges < 1.5 * z]
        heights = rng.uniform(3.0, 18.0, len(edges))
        xs = np.repeat(edges, 2)[1:]
        ys = np.repeat(heights, 2)[:-1]
        label, colour, tex = BUILDING, _scaled(_pick(rng, CONSTRUCTION_COLOURS), 0.85), TEX_PLASTER
    else:
        xs = np.linspace(-1.5 * z, 1.5 * z, 60)
        ys = 8.0 + np.convolve(rng.uniform(-6, 6, 64), np.ones(5) / 5, "valid")
        label, colour, tex = VEGETATION, _pick(rng, VEGETATION_COLOURS), TEX_FOLIAGE
    local = np.concatenate(([[xs[0], 0.0]], np.stack((xs, ys[:len(xs)]), -1), [[xs[-1], 0.0]]))
    canvas.fill([_frontal(cam, 0.0, z, local)], label, _jitter(rng, colour), tex, record=True)
    if rng.random() < PRESENCE["unlabeled_clutter"]:
        band = _front_quads(cam, z * 0.8, -0.4 * z, 0.4 * z, 0.0, rng.uniform(1.5, 4.0))
        canvas.fill(list(band), UNLABELED, _jitter(rng, _pick(rng, UNLABELED_COLOURS)), TEX_PLASTER,
                    record=True)


def _draw_road(canvas: _Canvas, cam: _Camera, street: _Street, look: _Look, rng: np.random.Generator,
               bay_lines: SceneLabel = PARKING) -> None:
    """Road surface, parking strips (their bay lines labelled ``bay_lines``) and the tram track."""
    zn, zf = street.z_near, street.z_far
    road = _ground_quad(cam, -street.road[0], street.road[1], zn, zf)
    canvas.fill([road], ROAD, look.road, TEX_ASPHALT, record=True)
    for side, sign in SIDES:
        if street.curb[side] > street.road[side]:
            strip = _ground_quad(cam, sign * street.road[side], sign * street.curb[side], zn, zf)
            canvas.fill([strip], PARKING, _jitter(rng, look.road, 4.0), TEX_ASPHALT, record=True)
            zs = np.arange(street.z_bottom, 60.0, 5.5)
            lines = _ground_quads_x(cam, sign * street.road[side], sign * street.curb[side], zs, zs + 0.15)
            canvas.fill(_visible(lines), bay_lines, look.paint, TEX_PAINT)
    if street.rail_x is not None:
        x = street.rail_x
        band = _ground_quad(cam, x - 1.3, x + 1.3, zn, zf)
        canvas.fill([band], RAIL_TRACK, _jitter(rng, _scaled(look.road, 0.9), 4.0), TEX_ASPHALT, record=True)
        rails = [_ground_quad(cam, x + o - 0.04, x + o + 0.04, zn, min(zf, cam.focal * 0.08)) for o in (-0.72, 0.72)]
        canvas.fill(rails, RAIL_TRACK, _pick(rng, METAL_COLOURS), TEX_METAL)


def _draw_markings(canvas: _Canvas, cam: _Camera, street: _Street, look: _Look, rng: np.random.Generator) -> None:
    """Dashed lane lines, solid edge lines and an optional zebra crosswalk."""
    zn = street.z_near
    z_limit = min(street.z_far, cam.focal * 0.14 / 0.5)  # beyond this the line is under half a pixel
    dash, gap = (3.0, 6.0) if rng.random() < 0.6 else (6.0, 12.0)
    starts = np.arange(zn - rng.uniform(0, dash + gap), z_limit, dash + gap)
    starts = starts[starts + dash > zn + 0.1]
    dashes = []
    for i in range(1, street.n_lanes):
        x = -street.road[0] + i * street.lane_width
        solid = i == street.oncoming_lanes
        if not solid:
            dashes += [_ground_quad(cam, x - 0.07, x + 0.07, max(z, zn), z + dash) for z in starts]
        else:
            canvas.fill([_ground_quad(cam, x - 0.08, x + 0.08, zn, z_limit)], LANE_SOLID, look.paint, TEX_PAINT)
    canvas.fill(dashes, LANE_DASHED, look.paint, TEX_PAINT)
    edges = [_ground_quad(cam, s * (street.road[i] - 0.3) - 0.07, s * (street.road[i] - 0.3) + 0.07, zn, z_limit)
             for i, s in SIDES if rng.random() < 0.7]
    canvas.fill(edges, LANE_SOLID, look.paint, TEX_PAINT)
    if street.crosswalk_z is not None:
        xs = np.arange(-street.road[0] + 0.3, street.road[1] - 0.5, 1.0)
        z0 = street.crosswalk_z
        stripes = [_ground_quad(cam, x, x + 0.5, z0, z0 + 3.0) for x in xs]
        canvas.fill(stripes, CROSSWALK, look.paint, TEX_PAINT)


def _draw_sidewalks(canvas: _Canvas, cam: _Camera, street: _Street, look: _Look, rng: np.random.Generator) -> None:
    """Curb faces, raised sidewalks with optional joints, and terrain verges."""
    zn, zf, h = street.z_near, street.z_far, street.curb_height
    curb_colour = _jitter(rng, _scaled(look.sidewalk, 1.25), 4.0)
    for side, sign in SIDES:
        inner, outer, line = (sign * street.curb[side], sign * street.walk[side], sign * street.line[side])
        if street.walk[side] > street.curb[side]:
            canvas.fill(list(_side_quads(cam, inner, zn, zf, 0.0, h)), CURB, curb_colour, TEX_ASPHALT, record=True)
            canvas.fill([_ground_quad(cam, inner, outer, zn, zf, h)], SIDEWALK, look.sidewalk, TEX_ASPHALT,
                        record=True)
            if rng.random() < PRESENCE["sidewalk_joints"]:
                zs = np.arange(zn, 80.0, rng.uniform(1.2, 2.5))
                joints = _ground_quads_x(cam, inner, outer, zs, zs + 0.05, h)
                canvas.fill(_visible(joints, 0.8), SIDEWALK, _scaled(look.sidewalk, 0.85), TEX_ASPHALT)
        if street.line[side] > street.walk[side]:
            colour = _jitter(rng, _pick(rng, TERRAIN_COLOURS))
            canvas.fill([_ground_quad(cam, outer, line, zn, zf, h)], TERRAIN, colour, TEX_GRASS, record=True)


def _draw_sky(canvas: _Canvas, cam: _Camera, look: _Look) -> None:
    """Sky gradient as horizontal bands, top colour to horizon colour (image only)."""
    edges = np.linspace(0.0, cam.horizon + 0.1 * cam.height, SKY_BANDS + 1)
    top, horizon = np.asarray(look.sky_top), np.asarray(look.sky_horizon)
    bands = []
    for i in range(1, SKY_BANDS):
        colour = tuple(float(c) for c in top + (horizon - top) * (i / (SKY_BANDS - 1)) ** 1.25)
        quad = np.array([[-1, edges[i]], [cam.width, edges[i]], [cam.width, edges[i + 1]], [-1, edges[i + 1]]])
        bands.append((quad, colour))
    for quad, colour in bands:
        canvas.fill([quad], SKY, colour, TEX_SKY)


def _draw_background(canvas: _Canvas, cam: _Camera, street: _Street, look: _Look, rng: np.random.Generator,
                     detail: _StreetDetail | None = None) -> None:
    """Sky, ground, distant band and the street surface (below every standing object).

    With ``detail`` (Mapillary) the mountains go behind the distant band, the parking strips' bay
    lines are a marking, and the nature ground, extra surfaces and extra markings go on top.
    """
    _draw_sky(canvas, cam, look)
    _draw_ground(canvas, cam, street, rng)
    if detail is not None:
        _draw_mountains(canvas, cam, street, look, detail)
    _draw_distant_band(canvas, cam, street, rng)
    _draw_road(canvas, cam, street, look, rng, PARKING if detail is None else BAY_LINE)
    _draw_markings(canvas, cam, street, look, rng)
    _draw_sidewalks(canvas, cam, street, look, rng)
    if detail is not None:
        _draw_nature_ground(canvas, cam, street, look, detail)
        _draw_surfaces(canvas, cam, street, look, detail)
        _draw_mapillary_markings(canvas, cam, street, look, detail)
