"""Label specs of the datasets the toolkit knows: their label tables and which ids mean void (background).

A taxonomy maps its leaves to the ids of one of these datasets; ids that exist in the dataset but
not in the taxonomy are ignored (255) in training and evaluation.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

from topics.errors import ConfigError
from topics.label_tables import CITYSCAPES_LABELS, MAPILLARY_V2_LABELS, DatasetLabel

IGNORE_INDEX = 255
"""Label value that losses and metrics skip."""


@dataclass(frozen=True)
class DatasetSpec:
    """A dataset's label table. ``void_ids`` are the ids that form the background class;
    ``unlabeled_id`` is the id label maps use for "no class"."""

    name: str
    labels: tuple[DatasetLabel, ...]
    void_ids: tuple[int, ...]
    unlabeled_id: int

    @cached_property
    def by_id(self) -> dict[int, DatasetLabel]:
        return {label.id: label for label in self.labels}

    @cached_property
    def pixel_ids(self) -> frozenset[int]:
        """Ids that may appear in a label PNG (Cityscapes' license plate, -1, is never drawn)."""
        return frozenset(label.id for label in self.labels if 0 <= label.id < IGNORE_INDEX)

    def label_name(self, label_id: int) -> str:
        return self.by_id[label_id].name


CITYSCAPES = DatasetSpec(name="cityscapes", labels=CITYSCAPES_LABELS, void_ids=(0,), unlabeled_id=0)
MAPILLARY = DatasetSpec(name="mapillary", labels=MAPILLARY_V2_LABELS, void_ids=(118, 119, 120, 121, 122, 123), unlabeled_id=123)

DATASETS: dict[str, DatasetSpec] = {spec.name: spec for spec in (CITYSCAPES, MAPILLARY)}


def get_dataset(name: str) -> DatasetSpec:
    """Return the spec of a known dataset, or raise ``ConfigError`` naming the choices."""
    try:
        return DATASETS[name]
    except KeyError:
        raise ConfigError(f"unknown dataset {name!r}; choose one of: {', '.join(DATASETS)}") from None
