"""Procedural street-scene renderer with Cityscapes and Mapillary Vistas labels.

``render_scene`` draws one synthetic driving scene in memory: an RGB image, a
Cityscapes labelId map, a Mapillary Vistas v2.0 label-index map for the same
pixels, a Cityscapes-style instance map and the Cityscapes polygons in drawing
order. With ``mapillary_detail=True`` it also draws every class only the
Mapillary tree has, from a random stream of its own, over the same scene. Only
numpy, OpenCV and the standard library are used.

How it works:

* A pinhole camera looks down a straight street. Every part of the scene is
  placed in metres and projected, so sizes shrink with depth and all geometry
  scales with the image size.
* Shapes are drawn far-to-near (painter's order) into a single *region-code*
  map. Each code stands for (Cityscapes id, Mapillary id, instance id, base
  colour, texture family), so labels and image can never disagree and each
  shape costs one ``cv2.fillPoly`` call.
* The image is composed at the end from the code table: base colour, texture
  noise per texture family, then per-image nuisance (illumination, white
  balance, haze, cast shadows, blur, sensor noise).
* Siblings (e.g. car/truck/bus) share one colour palette and texture model and
  differ by shape, size, parts and context; different parent categories use
  different colour/texture families. A colour-only classifier therefore
  separates parents far better than leaves, while shape and position still
  identify the leaves.

One module per concept; a module imports only the ones listed before it:

* ``labels``, ``palette``, ``presence``: the label constants, the colour and
  texture families, how often each part appears;
* ``camera``, ``geometry``, ``canvas``, ``street``, ``look``: projection, shape
  helpers, the region-code canvas, the street layout (and its Mapillary-only
  additions), the per-image look;
* ``nature`` (mountains, water, sand, snow), ``surfaces`` (the Mapillary-only
  flat surfaces), ``markings`` (the Mapillary-only markings), ``background``
  (sky, ground, street surface), ``signage`` (shop signs, adverts, boards),
  ``roadside`` (facades, walls, fences, guard rails, barriers, bridges,
  tunnels), ``furniture`` (trees, poles, signs, traffic lights, bins),
  ``street_objects`` (benches, hydrants, cones, manholes, ...), ``people``,
  ``animals``, ``two_wheelers``, ``vehicles``, ``overlays`` (ego vehicle, car
  mount, rectification border): what is drawn, each label next to its siblings
  (a Mapillary-only class goes where its Cityscapes parent is drawn);
* ``composition`` (the image from the region codes) and ``render``
  (``render_scene``, which puts it all together).
"""

from topics.data.scene.labels import INSTANCE_CLASS_IDS, SceneLabel
from topics.data.scene.render import Scene, render_scene

__all__ = ["Scene", "SceneLabel", "render_scene", "INSTANCE_CLASS_IDS"]
