"""Class-incremental protocols and their per-step plans.

A protocol lists, per task, the *labelled* nodes: the classes whose pixels get ground truth in that
task. Internal nodes enter the model together with their first labelled descendant. Protocol file
format (``*.protocol``)::

    name: 14-1
    dataset: cityscapes
    setting: background        # new classes come from the background; "hierarchical": they refine known classes
    task: void road sidewalk ... car
    task: truck

Step t (0 = base) derives from the protocol and a taxonomy:

- ``classes``: the model's output channels (taxonomy node indices); old channels keep their
  positions and each step appends its new nodes, so channel 0 is always the background.
- ownership: every dataset id belongs to the deepest labelled node introduced so far on its path
  (a parent stands for its not-yet-learned children); ids with no owner yet are future classes.
- ``train_lut``: the overlapped setting: ids owned by this task's labelled nodes map to their
  channel, ids the taxonomy ignores to 255, everything else (void, old and future classes) to 0.
- ``eval_lut``: ids map to their owner's channel; future classes and ignored ids to 255.
- ``candidates``: channels that own ids; the decision ranks only these.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from functools import cached_property
from pathlib import Path

import numpy as np

from topics.builtin_files import BuiltinFiles
from topics.errors import ProtocolError
from topics.label_specs import IGNORE_INDEX, get_dataset
from topics.taxonomy import Taxonomy

VAL_FRACTION = 0.2
"""Share of the training images held out as the validation split (for monitoring and model choice)."""

BASE_SHARE = 0.5
"""Hierarchical settings: share of the training pool that the base task receives."""


class Setting(str, Enum):
    BACKGROUND = "background"  # new classes emerge from the background (14-1, 10-1, 51-30, 71-10)
    HIERARCHICAL = "hierarchical"  # new classes refine known ones (7-18h, 7-5-4h, 39-84h, 39-21h)


BUILTIN_PROTOCOLS: dict[tuple[str, str], str] = {
    ("cityscapes", "14-1"): "cityscapes_14-1.protocol",
    ("cityscapes", "10-1"): "cityscapes_10-1.protocol",
    ("cityscapes", "7-18h"): "cityscapes_7-18h.protocol",
    ("cityscapes", "7-5-4h"): "cityscapes_7-5-4h.protocol",
    ("mapillary", "51-30"): "mapillary_51-30.protocol",
    ("mapillary", "71-10"): "mapillary_71-10.protocol",
    ("mapillary", "39-84h"): "mapillary_39-84h.protocol",
    ("mapillary", "39-21h"): "mapillary_39-21h.protocol",
}
PROTOCOL_FILES = BuiltinFiles(kind="protocol", noun="protocol", folder="protocols", builtins=BUILTIN_PROTOCOLS, error=ProtocolError)


@dataclass(frozen=True)
class Protocol:
    """A named sequence of tasks; each task is a tuple of labelled node names."""

    name: str
    dataset: str
    setting: Setting
    tasks: tuple[tuple[str, ...], ...]
    source: str = field(default="<memory>", compare=False)

    def __post_init__(self) -> None:
        if not self.tasks or any(not task for task in self.tasks):
            raise ProtocolError(f"{self.source}: every protocol needs at least one task, and no task may be empty")
        seen: set[str] = set()
        for t, task in enumerate(self.tasks):
            for name in task:
                if name in seen:
                    raise ProtocolError(f"{self.source}: class {name!r} is labelled twice (again in task {t + 1})")
                seen.add(name)

    @property
    def num_steps(self) -> int:
        return len(self.tasks)

    def to_dict(self) -> dict:
        return {"name": self.name, "dataset": self.dataset, "setting": self.setting.value, "tasks": [list(t) for t in self.tasks]}

    @classmethod
    def from_dict(cls, data: dict, source: str = "<dict>") -> Protocol:
        try:
            return cls(
                name=str(data["name"]),
                dataset=str(data["dataset"]),
                setting=Setting(data["setting"]),
                tasks=tuple(tuple(str(n) for n in task) for task in data["tasks"]),
                source=source,
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise ProtocolError(f"{source}: malformed protocol record ({exc})") from None


def parse_protocol(text: str, source: str = "<text>") -> Protocol:
    """Parse the ``*.protocol`` format; errors name ``source`` and the line."""
    header: dict[str, str] = {}
    tasks: list[tuple[str, ...]] = []
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        key, sep, value = line.partition(":")
        key, value = key.strip(), value.split()
        if not sep or key not in ("name", "dataset", "setting", "task"):
            raise ProtocolError(f"{source}:{number}: expected 'name:', 'dataset:', 'setting:' or 'task:', got {line!r}")
        if key == "task":
            tasks.append(tuple(value))
        elif len(value) != 1:
            raise ProtocolError(f"{source}:{number}: {key!r} takes exactly one value, got {line!r}")
        else:
            header[key] = value[0]
    for key in ("name", "dataset", "setting"):
        if key not in header:
            raise ProtocolError(f"{source}: missing header line '{key}: ...'")
    try:
        setting = Setting(header["setting"])
    except ValueError:
        raise ProtocolError(f"{source}: setting must be 'background' or 'hierarchical', got {header['setting']!r}") from None
    return Protocol(name=header["name"], dataset=header["dataset"], setting=setting, tasks=tuple(tasks), source=source)


def load_protocol(spec: str | Path, dataset: str) -> Protocol:
    """Load a built-in protocol by name (``14-1``, ``7-18h``, ...) or a ``*.protocol`` file."""
    get_dataset(dataset)
    return PROTOCOL_FILES.load(spec, dataset, lambda text, source, name: parse_protocol(text, source=source))


@dataclass(frozen=True, eq=False)
class ProtocolStep:
    """Everything step ``step`` needs: channels, label mappings and the decision's candidates.

    ``labelled`` are the channels this task labels; ``known_labelled`` all labelled channels so far;
    ``task_of_class[c]`` is the task that introduced channel c.
    """

    step: int
    taxonomy: Taxonomy
    classes: tuple[int, ...]
    num_old: int
    labelled: tuple[int, ...]
    known_labelled: tuple[int, ...]
    task_of_class: tuple[int, ...]
    train_lut: np.ndarray
    eval_lut: np.ndarray
    flat: bool = False

    @property
    def num_classes(self) -> int:
        return len(self.classes)

    @property
    def new_classes(self) -> tuple[int, ...]:
        return tuple(range(self.num_old, self.num_classes))

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(self.taxonomy.names[node] for node in self.classes)

    @cached_property
    def parent(self) -> np.ndarray:
        """(C,) int64: channel of each channel's parent, -1 under the root (always, when flat)."""
        if self.flat:
            return np.full(self.num_classes, -1, dtype=np.int64)
        channel = {node: c for c, node in enumerate(self.classes)}
        return np.array([channel.get(int(self.taxonomy.parent_index[node]), -1) for node in self.classes], dtype=np.int64)

    @cached_property
    def depth(self) -> np.ndarray:
        return self.taxonomy.depth[list(self.classes)]

    @cached_property
    def ancestor_matrix(self) -> np.ndarray:
        """(C, C) bool in channel order: ``[i, j]`` when channel j ∈ A(i) (inclusive ancestors)."""
        if self.flat:
            return np.eye(self.num_classes, dtype=bool)
        idx = list(self.classes)
        return self.taxonomy.ancestor_matrix[np.ix_(idx, idx)]

    @cached_property
    def candidates(self) -> tuple[int, ...]:
        """Channels that own dataset ids at this step (background first): what the decision ranks."""
        owned = set(int(v) for v in np.unique(self.eval_lut) if v != IGNORE_INDEX)
        return tuple(sorted(owned))

    @cached_property
    def decode_matrix(self) -> np.ndarray:
        """(N_candidates, 2C) float32 0/1 selection for the log-space decision.

        score_v = Σ_{a ∈ A(v)} log σ(z_a) + Σ_{c ∈ children(v)} log σ(−z_c), where the second sum
        runs over v's children that exist at this step: a partly refined parent keeps the
        probability that the pixel is none of its known children. For a leaf it is the plain
        ancestor product. Columns [0, C) select log σ(z), columns [C, 2C) select log σ(−z).
        """
        c = self.num_classes
        matrix = np.zeros((len(self.candidates), 2 * c), dtype=np.float32)
        for row, v in enumerate(self.candidates):
            matrix[row, :c] = self.ancestor_matrix[v]
            matrix[row, c:] = self.parent == v
        return matrix

    def flattened(self) -> ProtocolStep:
        """The same step for a flat classifier: one channel per labelled class, no internal nodes.

        Channels are the labelled classes in order of introduction; the mappings are re-indexed.
        """
        if self.flat:
            return self
        keep = list(self.known_labelled)
        remap = np.full(256, IGNORE_INDEX, dtype=np.uint8)
        remap[keep] = np.arange(len(keep))
        old = sum(1 for c in keep if c < self.num_old)
        return ProtocolStep(
            step=self.step,
            taxonomy=self.taxonomy,
            classes=tuple(self.classes[c] for c in keep),
            num_old=old,
            labelled=tuple(int(remap[c]) for c in self.labelled),
            known_labelled=tuple(range(len(keep))),
            task_of_class=tuple(self.task_of_class[c] for c in keep),
            train_lut=remap[self.train_lut],
            eval_lut=remap[self.eval_lut],
            flat=True,
        )

    def as_joint(self) -> ProtocolStep:
        """This step trained offline: every known class labelled at once, nothing old."""
        return ProtocolStep(
            step=self.step,
            taxonomy=self.taxonomy,
            classes=self.classes,
            num_old=0,
            labelled=self.known_labelled,
            known_labelled=self.known_labelled,
            task_of_class=self.task_of_class,
            train_lut=self.eval_lut.copy(),
            eval_lut=self.eval_lut,
            flat=self.flat,
        )

    def classes_of_task(self, task: int) -> tuple[int, ...]:
        """Labelled channels that ``task`` (0-based) introduced."""
        return tuple(c for c in self.known_labelled if self.task_of_class[c] == task)


def plan_protocol(protocol: Protocol, taxonomy: Taxonomy) -> tuple[ProtocolStep, ...]:
    """Derive every step of ``protocol`` on ``taxonomy``; ``ProtocolError`` names the bad class."""
    if protocol.dataset != taxonomy.dataset:
        raise ProtocolError(f"{protocol.source}: protocol is for {protocol.dataset!r} but taxonomy {taxonomy.name!r} is for {taxonomy.dataset!r}")
    tasks = [[_resolve(protocol, taxonomy, name, t) for name in task] for t, task in enumerate(protocol.tasks)]
    if taxonomy.background not in tasks[0]:
        raise ProtocolError(f"{protocol.source}: the first task must label the background class {taxonomy.names[taxonomy.background]!r}")
    classes: list[int] = []
    task_of_class: list[int] = []
    labelled: list[int] = []
    steps = []
    for t, task in enumerate(tasks):
        _check_refines(protocol, taxonomy, task, labelled, t)
        num_old = len(classes)
        new_nodes = sorted({a for node in task for a in taxonomy.ancestors(node)} - set(classes))
        if t == 0:
            new_nodes.remove(taxonomy.background)
            new_nodes.insert(0, taxonomy.background)
        classes += new_nodes
        task_of_class += [t] * len(new_nodes)
        labelled += task
        steps.append(_make_step(protocol, taxonomy, t, classes, num_old, labelled, task, task_of_class))
    return tuple(steps)


def _resolve(protocol: Protocol, taxonomy: Taxonomy, name: str, task: int) -> int:
    if name not in taxonomy.index:
        raise ProtocolError(f"{protocol.source}: task {task + 1} labels {name!r}, which taxonomy {taxonomy.name!r} does not have")
    return taxonomy.index[name]


def _check_refines(protocol: Protocol, taxonomy: Taxonomy, task: list[int], labelled: list[int], t: int) -> None:
    """A task may refine earlier classes, never coarsen them (label an ancestor of a known class)."""
    anc = taxonomy.ancestor_matrix
    for node in task:
        for old in labelled:
            if anc[old, node]:
                raise ProtocolError(
                    f"{protocol.source}: task {t + 1} labels {taxonomy.names[node]!r}, an ancestor of "
                    f"{taxonomy.names[old]!r} from an earlier task; tasks may only refine known classes"
                )


def _make_step(protocol, taxonomy, t, classes, num_old, labelled, task, task_of_class) -> ProtocolStep:
    channel = {node: c for c, node in enumerate(classes)}
    owner = _ownership(taxonomy, set(labelled))
    spec = get_dataset(taxonomy.dataset)
    train_lut = np.full(256, IGNORE_INDEX, dtype=np.uint8)
    eval_lut = np.full(256, IGNORE_INDEX, dtype=np.uint8)
    background = channel[taxonomy.background]
    task_set = set(task)
    for label_id in spec.pixel_ids:
        node = owner.get(label_id)
        if label_id not in taxonomy.leaf_of_id:
            continue  # an id the taxonomy ignores: 255 in both mappings
        train_lut[label_id] = channel[node] if node in task_set else background
        eval_lut[label_id] = IGNORE_INDEX if node is None else channel[node]
    for node in task:
        if not np.any(eval_lut == channel[node]):
            raise ProtocolError(f"{protocol.source}: task {t + 1} labels {taxonomy.names[node]!r}, which owns no label id at that step")
    return ProtocolStep(
        step=t,
        taxonomy=taxonomy,
        classes=tuple(classes),
        num_old=num_old,
        labelled=tuple(channel[n] for n in task),
        known_labelled=tuple(sorted(channel[n] for n in labelled)),
        task_of_class=tuple(task_of_class),
        train_lut=train_lut,
        eval_lut=eval_lut,
    )


def _ownership(taxonomy: Taxonomy, labelled: set[int]) -> dict[int, int | None]:
    """Dataset id -> deepest labelled node on its leaf's path (None: not introduced yet)."""
    owner: dict[int, int | None] = {}
    for label_id, leaf in taxonomy.leaf_of_id.items():
        path = taxonomy.ancestors(leaf)
        owner[label_id] = next((node for node in reversed(path) if node in labelled), None)
    return owner
