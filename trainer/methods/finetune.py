"""Fine-tuning, the lower bound: a flat softmax classifier trained on each step's labels alone
(old and future classes are background), with no pseudo-labels and no distillation."""

from __future__ import annotations

from dataclasses import dataclass

from torch import Tensor

from topics.trainer.choices import HeadKind
from topics.trainer.methods.base import FlatMethod, StepContext
from topics.trainer.methods.flat_losses import flat_cross_entropy
from topics.trainer.model import NetOutput, SegmentationNet


@dataclass(frozen=True, kw_only=True)
class FineTuneOptions:
    pass


class FineTune(FlatMethod):
    name = "finetune"
    Options = FineTuneOptions
    default_head = HeadKind.EUCLIDEAN


    def loss(self, model: SegmentationNet, out: NetOutput, old_out: NetOutput | None, labels: Tensor,
             ctx: StepContext) -> dict[str, Tensor]:
        return {"ce": flat_cross_entropy(out, labels)}
