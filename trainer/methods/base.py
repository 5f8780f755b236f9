"""The contract every CISS method implements, and what the trainer hands it for one step.

The training loop never branches on a method's name: it asks the method for its class space per
step (``class_spaces``), for the steps it trains and on which images (``training_steps``), for how
new classes start (``init_new_classes``), for anything to precompute before the step
(``prepare``), for the loss of a batch (``loss``) and for predictions (``decide``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
import torch
from torch import Tensor

from topics.protocol import ProtocolStep
from topics.trainer.choices import HeadKind
from topics.trainer.config import OptimConfig, ScheduleConfig
from topics.trainer.decision import DecisionRule, decide_at
from topics.trainer.heads import NewClassInit
from topics.trainer.hierarchy import Hierarchy
from topics.trainer.model import NetOutput, SegmentationNet


@dataclass
class StepContext:
    """One step as the method sees it: its class space now and before, the hierarchy tensors,
    and the frozen previous model (None at the base step and for joint training)."""

    step: ProtocolStep
    previous: ProtocolStep | None
    old_model: SegmentationNet | None
    generator: torch.Generator
    hierarchy: Hierarchy = field(init=False)
    decode: Tensor = field(init=False)
    candidates: Tensor = field(init=False)

    def __post_init__(self) -> None:
        self.hierarchy = Hierarchy.from_step(self.step)
        self.decode = torch.from_numpy(self.step.decode_matrix)
        self.candidates = torch.tensor(self.step.candidates, dtype=torch.long)

    @property
    def incremental(self) -> bool:
        return self.old_model is not None

    @property
    def old_decode(self) -> Tensor:
        return torch.from_numpy(self.previous.decode_matrix)

    @property
    def old_candidates(self) -> Tensor:
        return torch.tensor(self.previous.candidates, dtype=torch.long)


@dataclass(frozen=True, eq=False)
class TrainingStep:
    """One step as a method trains it: its class space, its training images (indices into the
    training samples), its epochs and its learning rate."""

    space: ProtocolStep
    images: np.ndarray
    epochs: int
    lr: float


class Method:
    """Base class: override what differs. ``Options`` is the method's frozen options dataclass."""

    name: ClassVar[str]
    Options: ClassVar[type]
    default_head: ClassVar[HeadKind] = HeadKind.HYPERBOLIC  # used unless the user picks a head
    exportable: ClassVar[bool] = True  # False: its decision needs more than topics-export folds

    def __init__(self, options: Any) -> None:
        self.options = options

    def class_spaces(self, steps: tuple[ProtocolStep, ...]) -> tuple[ProtocolStep, ...]:
        """The class space of every step this method trains, from the protocol's ``steps``
        (default: the taxonomy's nodes, one step per protocol step)."""
        return steps

    def training_steps(self, steps: tuple[ProtocolStep, ...], images: Sequence[np.ndarray], all_images: np.ndarray,
                       schedule: ScheduleConfig, optim: OptimConfig) -> tuple[TrainingStep, ...]:
        """What the run trains: per protocol step its class space on that step's ``images``
        (``all_images``: every training image the protocol may use), epochs and learning rate."""
        return tuple(TrainingStep(space, subset, schedule.epochs(space.step), optim.lr(space.step))
                     for space, subset in zip(self.class_spaces(steps), images))

    def init_new_classes(self, model: SegmentationNet, ctx: StepContext) -> None:
        """Append the step's new channels to the head (default: offsets at the origin)."""
        parents = [int(ctx.step.parent[c]) for c in ctx.step.new_classes]
        model.grow(parents, NewClassInit.ORIGIN, ctx.generator)

    def prepare(self, model: SegmentationNet, ctx: StepContext, data: Any) -> None:
        """Precompute what the step needs from the old model and the step's training samples
        ``data`` (a ``SegmentationSamples``), before the optimiser is built (default: nothing)."""

    def train_mode(self, model: SegmentationNet) -> None:
        """Put the model in training mode (a method may keep parts frozen)."""
        model.train()

    def outputs(self, model: SegmentationNet, images: Tensor, out: NetOutput) -> NetOutput:
        """The network output the method works with (default: unchanged); called on every forward."""
        return out

    def loss(self, model: SegmentationNet, out: NetOutput, old_out: NetOutput | None, labels: Tensor,
             ctx: StepContext) -> dict[str, Tensor]:
        raise NotImplementedError

    @property
    def decision_rule(self) -> DecisionRule:
        """How candidates are scored (``topics.trainer.decision``); the export follows it."""
        return DecisionRule.PATH_PRODUCT

    def decide(self, logits: Tensor, size: tuple[int, int], ctx: StepContext) -> Tensor:
        """Predicted channel per pixel (B, H, W) at ``size`` from logits at the output stride, as
        the exported model decides (``topics.trainer.decision.decide_at``)."""
        return decide_at(logits, size, ctx.decode, ctx.candidates, self.decision_rule)[0]


class FlatMethod(Method):
    """A flat classifier: one channel per labelled class, no taxonomy nodes."""

    def class_spaces(self, steps: tuple[ProtocolStep, ...]) -> tuple[ProtocolStep, ...]:
        return tuple(step.flattened() for step in steps)
