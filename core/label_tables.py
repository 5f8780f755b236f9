"""Label tables of the datasets we read: Cityscapes (labelIds) and Mapillary Vistas v2.0.

These are facts about the public datasets (ids, names, colours, evaluation flags), kept here so that
no dataset package is needed at run time. Cityscapes follows cityscapesscripts' ``labels.py``;
Mapillary follows ``config_v2.0.json`` (the position in its ``labels`` list is the pixel value).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class DatasetLabel:
    """One label of a dataset's on-disk label maps.

    ``id`` is the pixel value in the label PNG; ``evaluated`` is the dataset's own evaluation flag
    (Cityscapes: ``not ignoreInEval``; Mapillary: ``evaluate``).
    """

    id: int
    name: str
    readable: str
    color: tuple[int, int, int]
    evaluated: bool
    has_instances: bool
    category: str


def _cs(name: str, id_: int, category: str, inst: bool, evaluated: bool, rgb: tuple[int, int, int]) -> DatasetLabel:
    return DatasetLabel(id_, name, name, rgb, evaluated, inst, category)


def _mv(id_: int, name: str, readable: str, inst: bool, evaluated: bool, rgb: tuple[int, int, int]) -> DatasetLabel:
    return DatasetLabel(id_, name, readable, rgb, evaluated, inst, name.split("--")[0])


# name, labelId, category, hasInstances, evaluated (= not ignoreInEval), colour (RGB)
CITYSCAPES_LABELS: tuple[DatasetLabel, ...] = (
    _cs("unlabeled", 0, "void", False, False, (0, 0, 0)),
    _cs("ego vehicle", 1, "void", False, False, (0, 0, 0)),
    _cs("rectification border", 2, "void", False, False, (0, 0, 0)),
    _cs("out of roi", 3, "void", False, False, (0, 0, 0)),
    _cs("static", 4, "void", False, False, (0, 0, 0)),
    _cs("dynamic", 5, "void", False, False, (111, 74, 0)),
    _cs("ground", 6, "void", False, False, (81, 0, 81)),
    _cs("road", 7, "flat", False, True, (128, 64, 128)),
    _cs("sidewalk", 8, "flat", False, True, (244, 35, 232)),
    _cs("parking", 9, "flat", False, False, (250, 170, 160)),
    _cs("rail track", 10, "flat", False, False, (230, 150, 140)),
    _cs("building", 11, "construction", False, True, (70, 70, 70)),
    _cs("wall", 12, "construction", False, True, (102, 102, 156)),
    _cs("fence", 13, "construction", False, True, (190, 153, 153)),
    _cs("guard rail", 14, "construction", False, False, (180, 165, 180)),
    _cs("bridge", 15, "construction", False, False, (150, 100, 100)),
    _cs("tunnel", 16, "construction", False, False, (150, 120, 90)),
    _cs("pole", 17, "object", False, True, (153, 153, 153)),
    _cs("polegroup", 18, "object", False, False, (153, 153, 153)),
    _cs("traffic light", 19, "object", False, True, (250, 170, 30)),
    _cs("traffic sign", 20, "object", False, True, (220, 220, 0)),
    _cs("vegetation", 21, "nature", False, True, (107, 142, 35)),
    _cs("terrain", 22, "nature", False, True, (152, 251, 152)),
    _cs("sky", 23, "sky", False, True, (70, 130, 180)),
    _cs("person", 24, "human", True, True, (220, 20, 60)),
    _cs("rider", 25, "human", True, True, (255, 0, 0)),
    _cs("car", 26, "vehicle", True, True, (0, 0, 142)),
    _cs("truck", 27, "vehicle", True, True, (0, 0, 70)),
    _cs("bus", 28, "vehicle", True, True, (0, 60, 100)),
    _cs("caravan", 29, "vehicle", True, False, (0, 0, 90)),
    _cs("trailer", 30, "vehicle", True, False, (0, 0, 110)),
    _cs("train", 31, "vehicle", True, True, (0, 80, 100)),
    _cs("motorcycle", 32, "vehicle", True, True, (0, 0, 230)),
    _cs("bicycle", 33, "vehicle", True, True, (119, 11, 32)),
    _cs("license plate", -1, "vehicle", False, False, (0, 0, 142)),
)

# index (pixel value), name, readable, instances, evaluate, colour (RGB)
MAPILLARY_V2_LABELS: tuple[DatasetLabel, ...] = (
    _mv(0, "animal--bird", "Bird", True, True, (165, 42, 42)),
    _mv(1, "animal--ground-animal", "Ground Animal", True, True, (0, 192, 0)),
    _mv(2, "construction--barrier--ambiguous", "Ambiguous Barrier", False, False, (250, 170, 31)),
    _mv(3, "construction--barrier--concrete-block", "Concrete Block", False, True, (250, 170, 32)),
    _mv(4, "construction--barrier--curb", "Curb", False, True, (196, 196, 196)),
    _mv(5, "construction--barrier--fence", "Fence", False, True, (190, 153, 153)),
    _mv(6, "construction--barrier--guard-rail", "Guard Rail", False, True, (180, 165, 180)),
    _mv(7, "construction--barrier--other-barrier", "Barrier", False, True, (90, 120, 150)),
    _mv(8, "construction--barrier--road-median", "Road Median", False, True, (250, 170, 33)),
    _mv(9, "construction--barrier--road-side", "Road Side", False, True, (250, 170, 34)),
    _mv(10, "construction--barrier--separator", "Lane Separator", False, True, (128, 128, 128)),
    _mv(11, "construction--barrier--temporary", "Temporary Barrier", True, True, (250, 170, 35)),
    _mv(12, "construction--barrier--wall", "Wall", False, True, (102, 102, 156)),
    _mv(13, "construction--flat--bike-lane", "Bike Lane", False, True, (128, 64, 255)),
    _mv(14, "construction--flat--crosswalk-plain", "Crosswalk - Plain", True, True, (140, 140, 200)),
    _mv(15, "construction--flat--curb-cut", "Curb Cut", False, True, (170, 170, 170)),
    _mv(16, "construction--flat--driveway", "Driveway", True, True, (250, 170, 36)),
    _mv(17, "construction--flat--parking", "Parking", False, True, (250, 170, 160)),
    _mv(18, "construction--flat--parking-aisle", "Parking Aisle", False, True, (250, 170, 37)),
    _mv(19, "construction--flat--pedestrian-area", "Pedestrian Area", False, True, (96, 96, 96)),
    _mv(20, "construction--flat--rail-track", "Rail Track", False, True, (230, 150, 140)),
    _mv(21, "construction--flat--road", "Road", False, True, (128, 64, 128)),
    _mv(22, "construction--flat--road-shoulder", "Road Shoulder", False, True, (110, 110, 110)),
    _mv(23, "construction--flat--service-lane", "Service Lane", False, True, (110, 110, 110)),
    _mv(24, "construction--flat--sidewalk", "Sidewalk", False, True, (244, 35, 232)),
    _mv(25, "construction--flat--traffic-island", "Traffic Island", False, True, (128, 196, 128)),
    _mv(26, "construction--structure--bridge", "Bridge", False, True, (150, 100, 100)),
    _mv(27, "construction--structure--building", "Building", False, True, (70, 70, 70)),
    _mv(28, "construction--structure--garage", "Garage", False, True, (150, 150, 150)),
    _mv(29, "construction--structure--tunnel", "Tunnel", False, True, (150, 120, 90)),
    _mv(30, "human--person--individual", "Person", True, True, (220, 20, 60)),
    _mv(31, "human--person--person-group", "Person Group", False, False, (220, 20, 60)),
    _mv(32, "human--rider--bicyclist", "Bicyclist", True, True, (255, 0, 0)),
    _mv(33, "human--rider--motorcyclist", "Motorcyclist", True, True, (255, 0, 100)),
    _mv(34, "human--rider--other-rider", "Other Rider", True, True, (255, 0, 200)),
    _mv(35, "marking--continuous--dashed", "Lane Marking - Dashed Line", False, True, (255, 255, 255)),
    _mv(36, "marking--continuous--solid", "Lane Marking - Straight Line", False, True, (255, 255, 255)),
    _mv(37, "marking--continuous--zigzag", "Lane Marking - Zigzag Line", False, True, (250, 170, 29)),
    _mv(38, "marking--discrete--ambiguous", "Lane Marking - Ambiguous", False, False, (250, 170, 28)),
    _mv(39, "marking--discrete--arrow--left", "Lane Marking - Arrow (Left)", True, True, (250, 170, 26)),
    _mv(40, "marking--discrete--arrow--other", "Lane Marking - Arrow (Other)", True, True, (250, 170, 25)),
    _mv(41, "marking--discrete--arrow--right", "Lane Marking - Arrow (Right)", True, True, (250, 170, 24)),
    _mv(42, "marking--discrete--arrow--split-left-or-straight", "Lane Marking - Arrow (Split Left or Straight)", True, True, (250, 170, 22)),
    _mv(43, "marking--discrete--arrow--split-right-or-straight", "Lane Marking - Arrow (Split Right or Straight)", True, True, (250, 170, 21)),
    _mv(44, "marking--discrete--arrow--straight", "Lane Marking - Arrow (Straight)", True, True, (250, 170, 20)),
    _mv(45, "marking--discrete--crosswalk-zebra", "Lane Marking - Crosswalk", True, True, (255, 255, 255)),
    _mv(46, "marking--discrete--give-way-row", "Lane Marking - Give Way (Row)", True, True, (250, 170, 19)),
    _mv(47, "marking--discrete--give-way-single", "Lane Marking - Give Way (Single)", True, True, (250, 170, 18)),
    _mv(48, "marking--discrete--hatched--chevron", "Lane Marking - Hatched (Chevron)", False, True, (250, 170, 12)),
    _mv(49, "marking--discrete--hatched--diagonal", "Lane Marking - Hatched (Diagonal)", False, True, (250, 170, 11)),
    _mv(50, "marking--discrete--other-marking", "Lane Marking - Other", True, True, (255, 255, 255)),
    _mv(51, "marking--discrete--stop-line", "Lane Marking - Stop Line", True, True, (255, 255, 255)),
    _mv(52, "marking--discrete--symbol--bicycle", "Lane Marking - Symbol (Bicycle)", True, True, (250, 170, 16)),
    _mv(53, "marking--discrete--symbol--other", "Lane Marking - Symbol (Other)", True, True, (250, 170, 15)),
    _mv(54, "marking--discrete--text", "Lane Marking - Text", True, True, (250, 170, 15)),
    _mv(55, "marking-only--continuous--dashed", "Lane Marking (only) - Dashed Line", False, True, (255, 255, 255)),
    _mv(56, "marking-only--discrete--crosswalk-zebra", "Lane Marking (only) - Crosswalk", False, True, (255, 255, 255)),
    _mv(57, "marking-only--discrete--other-marking", "Lane Marking (only) - Other", False, True, (255, 255, 255)),
    _mv(58, "marking-only--discrete--text", "Lane Marking (only) - Test", False, True, (255, 255, 255)),
    _mv(59, "nature--mountain", "Mountain", False, True, (64, 170, 64)),
    _mv(60, "nature--sand", "Sand", False, True, (230, 160, 50)),
    _mv(61, "nature--sky", "Sky", False, True, (70, 130, 180)),
    _mv(62, "nature--snow", "Snow", False, True, (190, 255, 255)),
    _mv(63, "nature--terrain", "Terrain", False, True, (152, 251, 152)),
    _mv(64, "nature--vegetation", "Vegetation", False, True, (107, 142, 35)),
    _mv(65, "nature--water", "Water", False, True, (0, 170, 30)),
    _mv(66, "object--banner", "Banner", True, True, (255, 255, 128)),
    _mv(67, "object--bench", "Bench", True, True, (250, 0, 30)),
    _mv(68, "object--bike-rack", "Bike Rack", True, True, (100, 140, 180)),
    _mv(69, "object--catch-basin", "Catch Basin", True, True, (220, 128, 128)),
    _mv(70, "object--cctv-camera", "CCTV Camera", True, True, (222, 40, 40)),
    _mv(71, "object--fire-hydrant", "Fire Hydrant", True, True, (100, 170, 30)),
    _mv(72, "object--junction-box", "Junction Box", True, True, (40, 40, 40)),
    _mv(73, "object--mailbox", "Mailbox", True, True, (33, 33, 33)),
    _mv(74, "object--manhole", "Manhole", True, True, (100, 128, 160)),
    _mv(75, "object--parking-meter", "Parking Meter", True, True, (20, 20, 255)),
    _mv(76, "object--phone-booth", "Phone Booth", True, True, (142, 0, 0)),
    _mv(77, "object--pothole", "Pothole", False, True, (70, 100, 150)),
    _mv(78, "object--sign--advertisement", "Signage - Advertisement", True, True, (250, 171, 30)),
    _mv(79, "object--sign--ambiguous", "Signage - Ambiguous", True, False, (250, 172, 30)),
    _mv(80, "object--sign--back", "Signage - Back", True, True, (250, 173, 30)),
    _mv(81, "object--sign--information", "Signage - Information", True, True, (250, 174, 30)),
    _mv(82, "object--sign--other", "Signage - Other", True, True, (250, 175, 30)),
    _mv(83, "object--sign--store", "Signage - Store", True, True, (250, 176, 30)),
    _mv(84, "object--street-light", "Street Light", True, True, (210, 170, 100)),
    _mv(85, "object--support--pole", "Pole", True, True, (153, 153, 153)),
    _mv(86, "object--support--pole-group", "Pole Group", False, False, (153, 153, 153)),
    _mv(87, "object--support--traffic-sign-frame", "Traffic Sign Frame", True, True, (128, 128, 128)),
    _mv(88, "object--support--utility-pole", "Utility Pole", True, True, (0, 0, 80)),
    _mv(89, "object--traffic-cone", "Traffic Cone", True, True, (210, 60, 60)),
    _mv(90, "object--traffic-light--general-single", "Traffic Light - General (Single)", True, True, (250, 170, 30)),
    _mv(91, "object--traffic-light--pedestrians", "Traffic Light - Pedestrians", True, True, (250, 170, 30)),
    _mv(92, "object--traffic-light--general-upright", "Traffic Light - General (Upright)", True, True, (250, 170, 30)),
    _mv(93, "object--traffic-light--general-horizontal", "Traffic Light - General (Horizontal)", True, True, (250, 170, 30)),
    _mv(94, "object--traffic-light--cyclists", "Traffic Light - Cyclists", True, True, (250, 170, 30)),
    _mv(95, "object--traffic-light--other", "Traffic Light - Other", True, True, (250, 170, 30)),
    _mv(96, "object--traffic-sign--ambiguous", "Traffic Sign - Ambiguous", True, False, (192, 192, 192)),
    _mv(97, "object--traffic-sign--back", "Traffic Sign (Back)", True, True, (192, 192, 192)),
    _mv(98, "object--traffic-sign--direction-back", "Traffic Sign - Direction (Back)", True, True, (192, 192, 192)),
    _mv(99, "object--traffic-sign--direction-front", "Traffic Sign - Direction (Front)", True, True, (220, 220, 0)),
    _mv(100, "object--traffic-sign--front", "Traffic Sign (Front)", True, True, (220, 220, 0)),
    _mv(101, "object--traffic-sign--information-parking", "Traffic Sign - Parking", True, True, (0, 0, 196)),
    _mv(102, "object--traffic-sign--temporary-back", "Traffic Sign - Temporary (Back)", True, True, (192, 192, 192)),
    _mv(103, "object--traffic-sign--temporary-front", "Traffic Sign - Temporary (Front)", True, True, (220, 220, 0)),
    _mv(104, "object--trash-can", "Trash Can", True, True, (140, 140, 20)),
    _mv(105, "object--vehicle--bicycle", "Bicycle", True, True, (119, 11, 32)),
    _mv(106, "object--vehicle--boat", "Boat", True, True, (150, 0, 255)),
    _mv(107, "object--vehicle--bus", "Bus", True, True, (0, 60, 100)),
    _mv(108, "object--vehicle--car", "Car", True, True, (0, 0, 142)),
    _mv(109, "object--vehicle--caravan", "Caravan", True, True, (0, 0, 90)),
    _mv(110, "object--vehicle--motorcycle", "Motorcycle", True, True, (0, 0, 230)),
    _mv(111, "object--vehicle--on-rails", "On Rails", True, True, (0, 80, 100)),
    _mv(112, "object--vehicle--other-vehicle", "Other Vehicle", True, True, (128, 64, 64)),
    _mv(113, "object--vehicle--trailer", "Trailer", True, True, (0, 0, 110)),
    _mv(114, "object--vehicle--truck", "Truck", True, True, (0, 0, 70)),
    _mv(115, "object--vehicle--vehicle-group", "Vehicle Group", False, False, (0, 0, 142)),
    _mv(116, "object--vehicle--wheeled-slow", "Wheeled Slow", True, True, (0, 0, 192)),
    _mv(117, "object--water-valve", "Water Valve", True, True, (170, 170, 170)),
    _mv(118, "void--car-mount", "Car Mount", False, True, (32, 32, 32)),
    _mv(119, "void--dynamic", "Dynamic", False, True, (111, 74, 0)),
    _mv(120, "void--ego-vehicle", "Ego Vehicle", False, True, (120, 10, 10)),
    _mv(121, "void--ground", "Ground", False, True, (81, 0, 81)),
    _mv(122, "void--static", "Static", False, True, (111, 111, 0)),
    _mv(123, "void--unlabeled", "Unlabeled", False, False, (0, 0, 0)),
)
