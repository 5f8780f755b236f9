"""MiB (Cermelli et al., CVPR 2020): unbiased cross-entropy and unbiased knowledge distillation,
with background-based initialisation of the new classifiers.

Loss at step t > 0: UNCE + λ_kd · UNKD (λ_kd = 10); the base step uses plain cross-entropy. New
classes start as copies of the background classifier with bias b_bg − log(|C_t| + 1), and the
background bias is lowered by the same amount, so at the start of the step the old classes'
probabilities are unchanged and the background's is split evenly with the new classes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from torch import Tensor

from topics.errors import ConfigError
from topics.label_specs import IGNORE_INDEX
from topics.trainer.choices import HeadKind
from topics.trainer.heads import EuclideanHead, NewClassInit
from topics.trainer.methods.base import FlatMethod, StepContext
from topics.trainer.methods.flat_losses import cross_entropy, unbiased_cross_entropy, unbiased_distillation
from topics.trainer.model import NetOutput, SegmentationNet


@dataclass(frozen=True, kw_only=True)
class MiBOptions:
    kd_weight: float = 10.0
    background_init: bool = True

    def __post_init__(self) -> None:
        if self.kd_weight < 0:
            raise ConfigError(f"method_options.kd_weight must be >= 0, got {self.kd_weight}")


def background_init(model: SegmentationNet, ctx: StepContext) -> None:
    """Grow the Euclidean head by the step's classes, initialised from the background classifier."""
    new = list(ctx.step.new_classes)
    model.grow([-1] * len(new), NewClassInit.ORIGIN, ctx.generator)
    head = model.head
    if not isinstance(head, EuclideanHead):
        raise ConfigError("background initialisation needs the Euclidean head (--head euclidean)")
    with torch.no_grad():
        shift = math.log(len(new) + 1)
        head.weight[new] = head.weight[0].clone()
        head.bias[new] = head.bias[0].clone() - shift
        head.bias[0] -= shift


def mib_loss(out: NetOutput, old_out: NetOutput | None, labels: Tensor, ctx: StepContext, kd_weight: float) -> dict[str, Tensor]:
    logits = out.full_logits(labels.shape[-2:])
    if old_out is None:
        return {"ce": cross_entropy(logits, labels)}
    old_logits = old_out.full_logits(labels.shape[-2:]).detach()
    terms = {"unce": unbiased_cross_entropy(logits, labels, ctx.step.num_old)}
    if kd_weight > 0:
        terms["unkd"] = kd_weight * unbiased_distillation(logits, old_logits, labels != IGNORE_INDEX)
    return terms


class MiB(FlatMethod):
    name = "mib"
    Options = MiBOptions
    default_head = HeadKind.EUCLIDEAN


    def init_new_classes(self, model: SegmentationNet, ctx: StepContext) -> None:
        if self.options.background_init:
            background_init(model, ctx)
        else:
            super().init_new_classes(model, ctx)

    def loss(self, model: SegmentationNet, out: NetOutput, old_out: NetOutput | None, labels: Tensor,
             ctx: StepContext) -> dict[str, Tensor]:
        return mib_loss(out, old_out, labels, ctx, self.options.kd_weight)
