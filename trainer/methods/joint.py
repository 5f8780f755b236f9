"""Joint training, the upper bound: the last step's classes learned offline, in one step, on all
training images with all labels, for at least as many iterations as the whole incremental run
(see ``joint_epochs``). ``hierarchical`` picks the TOPICS loss and decision (default, the bound of
TOPICS itself, with the same rules as ``topics``: ``HierarchyRules``) or flat softmax
cross-entropy (the bound of flat methods)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from torch import Tensor

from topics.protocol import ProtocolStep
from topics.trainer.config import OptimConfig, ScheduleConfig
from topics.trainer.decision import DecisionRule
from topics.trainer.hierarchy_rules import HierarchyRules
from topics.trainer.methods.base import Method, StepContext, TrainingStep
from topics.trainer.methods.flat_losses import flat_cross_entropy
from topics.trainer.model import NetOutput, SegmentationNet


@dataclass(frozen=True, kw_only=True)
class JointOptions(HierarchyRules):
    hierarchical: bool = True


def joint_epochs(incremental_iterations: Sequence[int], images: int, batch_size: int) -> int:
    """Epochs over ``images`` that give at least the incremental run's iterations (their sum)."""
    per_epoch = max(1, images // batch_size)
    return max(1, math.ceil(sum(incremental_iterations) / per_epoch))


class Joint(Method):
    name = "joint"
    Options = JointOptions

    def class_spaces(self, steps: tuple[ProtocolStep, ...]) -> tuple[ProtocolStep, ...]:
        """One step: the last step's classes (taxonomy nodes, or flat), all labelled, nothing old."""
        last = steps[-1] if self.options.hierarchical else steps[-1].flattened()
        return (last.as_joint(),)

    def training_steps(self, steps: tuple[ProtocolStep, ...], images: Sequence[np.ndarray], all_images: np.ndarray,
                       schedule: ScheduleConfig, optim: OptimConfig) -> tuple[TrainingStep, ...]:
        """One step on every image, at the base learning rate, for as many iterations as the
        incremental run would take over its steps' ``images``."""
        iterations = [schedule.epochs(step.step) * max(1, len(subset) // schedule.batch_size) for step, subset in zip(steps, images)]
        epochs = joint_epochs(iterations, len(all_images), schedule.batch_size)
        return (TrainingStep(self.class_spaces(steps)[0], all_images, epochs, optim.lr(0)),)

    @property
    def decision_rule(self) -> DecisionRule:
        return self.options.decision

    def loss(self, model: SegmentationNet, out: NetOutput, old_out: NetOutput | None, labels: Tensor,
             ctx: StepContext) -> dict[str, Tensor]:
        if ctx.step.flat:
            return {"ce": flat_cross_entropy(out, labels)}
        return self.options.loss_terms(out.full_logits(labels.shape[-2:]), labels, ctx.hierarchy, base_step=True)
