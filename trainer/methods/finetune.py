"""Fine-tuning, the lower bound: a flat softmax classifier trained on each step's labels alone
(old and future classes are background), with no pseudo-labels and no distillation."""

from __future__ import annotations

from dataclasses import dataclass

import torch.nn.functional as F
from torch import Tensor

from topics.datasets import IGNORE_INDEX
from topics.trainer.config import HeadKind
from topics.trainer.methods.base import Method, StepContext
from topics.trainer.model import NetOutput, SegmentationNet


@dataclass(frozen=True, kw_only=True)
class FineTuneOptions:
    pass


def flat_cross_entropy(out: NetOutput, labels: Tensor) -> Tensor:
    """Softmax cross-entropy over all channels, mean over non-ignored pixels (global batch)."""
    from topics.trainer.reduction import global_mean

    logits = out.full_logits(labels.shape[-2:])
    total = F.cross_entropy(logits, labels, ignore_index=IGNORE_INDEX, reduction="sum")
    return global_mean(total, (labels != IGNORE_INDEX).sum())


class FineTune(Method):
    name = "finetune"
    Options = FineTuneOptions
    default_head = HeadKind.EUCLIDEAN

    flat_classes = True

    def loss(self, model: SegmentationNet, out: NetOutput, old_out: NetOutput | None, labels: Tensor,
             ctx: StepContext) -> dict[str, Tensor]:
        return {"ce": flat_cross_entropy(out, labels)}
