"""Joint training, the upper bound: the last step's classes learned offline, in one step, on all
training images with all labels, for at least as many iterations as the whole incremental run
(see ``joint_epochs``). ``hierarchical`` picks the TOPICS loss and decision (default, the bound of
TOPICS itself, with the same rules as ``topics``: ``HierarchyRules``) or flat softmax
cross-entropy (the bound of flat methods)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from torch import Tensor

from topics.trainer.decision import DecisionRule
from topics.trainer.hierarchy_rules import HierarchyRules
from topics.trainer.methods.base import Method, StepContext
from topics.trainer.methods.finetune import flat_cross_entropy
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
    joint = True

    @property
    def flat(self) -> bool:
        return not self.options.hierarchical

    @property
    def decision_rule(self) -> DecisionRule:
        return self.options.decision

    def loss(self, model: SegmentationNet, out: NetOutput, old_out: NetOutput | None, labels: Tensor,
             ctx: StepContext) -> dict[str, Tensor]:
        if ctx.step.flat:
            return {"ce": flat_cross_entropy(out, labels)}
        return self.options.loss_terms(out.full_logits(labels.shape[-2:]), labels, ctx.hierarchy)
