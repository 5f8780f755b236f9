"""The contract every CISS method implements, and what the trainer hands it for one step.

The training loop never branches on a method's name: it asks the method for its class space
(``flat``), for how new classes start (``init_new_classes``), for anything to precompute before
the step (``prepare``), for the loss of a batch (``loss``) and for predictions (``decide``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, ClassVar

import torch
from torch import Tensor

from topics.protocol import ProtocolStep
from topics.trainer.config import HeadKind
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


class Method:
    """Base class: override what differs. ``Options`` is the method's frozen options dataclass."""

    name: ClassVar[str]
    Options: ClassVar[type]
    joint: ClassVar[bool] = False  # True: train the last step's classes offline, in one step
    default_head: ClassVar[HeadKind] = HeadKind.HYPERBOLIC  # used unless the user picks a head
    exportable: ClassVar[bool] = True  # False: its decision needs more than topics-export folds
    flat_classes: ClassVar[bool] = False  # True: one channel per labelled class, no taxonomy nodes

    def __init__(self, options: Any) -> None:
        self.options = options

    @property
    def flat(self) -> bool:
        """True: one channel per labelled class and no taxonomy nodes (flat classifiers)."""
        return self.flat_classes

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
