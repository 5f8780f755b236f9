"""Joint training, the upper bound: the last step's classes learned offline, in one step, on all
training images with all labels. ``hierarchical`` picks the TOPICS loss (default, the bound of
TOPICS itself) or flat softmax cross-entropy (the bound of flat methods)."""

from __future__ import annotations

from dataclasses import dataclass

from torch import Tensor

from topics.trainer.hierarchical_loss import hierarchical_loss
from topics.trainer.methods.base import Method, StepContext
from topics.trainer.methods.finetune import flat_cross_entropy
from topics.trainer.model import NetOutput, SegmentationNet


@dataclass(frozen=True, kw_only=True)
class JointOptions:
    hierarchical: bool = True
    tree_min_weight: float = 5.0
    level_ce_weight: float = 1.0


class Joint(Method):
    name = "joint"
    Options = JointOptions
    joint = True

    @property
    def flat(self) -> bool:
        return not self.options.hierarchical

    def loss(self, model: SegmentationNet, out: NetOutput, old_out: NetOutput | None, labels: Tensor,
             ctx: StepContext) -> dict[str, Tensor]:
        if ctx.step.flat:
            return {"ce": flat_cross_entropy(out, labels)}
        logits = out.full_logits(labels.shape[-2:])
        return hierarchical_loss(logits, labels, ctx.hierarchy, self.options.tree_min_weight, self.options.level_ce_weight)
