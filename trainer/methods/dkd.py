"""DKD (Baek et al., NeurIPS 2022): sigmoid classifiers, decomposed knowledge distillation and an
auxiliary classifier, with frozen batch normalisation in incremental steps.

Channel 0 is the auxiliary classifier (AC), fed with *detached* embeddings and trained to say
"no" everywhere; a pixel is background when no foreground sigmoid exceeds 0.5. Logits decompose
as z_c = p_c + n_c + b_c with p_c = f·max(w_c, 0) and n_c = f·min(w_c, 0). Step t > 0:
1·BCE(new classes) + 5·KD(old logits) + 5·KD(p) + 5·KD(n) + 1·BCE(AC, 0), KD being BCE against the
old model's sigmoids; the base step uses the first and last terms. New classes start as copies of
the AC. Deviations: our embedding is not ReLU-ed, so p and n are the positive- and negative-weight
parts of the logit without the sign guarantee on f; weight decay is not switched off for old layers.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from topics.errors import ConfigError
from topics.label_specs import IGNORE_INDEX
from topics.trainer.aspp import interpolate_like
from topics.trainer.choices import HeadKind
from topics.trainer.heads import EuclideanHead, NewClassInit
from topics.trainer.methods.base import FlatMethod, StepContext
from topics.trainer.methods.flat_losses import channel_bce
from topics.trainer.model import NetOutput, SegmentationNet


@dataclass(frozen=True, kw_only=True)
class DKDOptions:
    kd_weight: float = 5.0
    dkd_weight: float = 5.0
    ac_weight: float = 1.0
    freeze_bn: bool = True


def decomposed(embedding: Tensor, head: EuclideanHead, channels: slice, size) -> tuple[Tensor, Tensor]:
    """(p, n) for ``channels`` at label size: the embedding against the positive / negative weights."""
    weight = head.weight[channels][:, :, None, None]
    return (interpolate_like(F.conv2d(embedding, weight.clamp_min(0)), size),
            interpolate_like(F.conv2d(embedding, weight.clamp_max(0)), size))


class DKD(FlatMethod):
    name = "dkd"
    Options = DKDOptions
    default_head = HeadKind.EUCLIDEAN
    exportable = False


    def init_new_classes(self, model: SegmentationNet, ctx: StepContext) -> None:
        new = list(ctx.step.new_classes)
        model.grow([-1] * len(new), NewClassInit.ORIGIN, ctx.generator)
        if not isinstance(model.head, EuclideanHead):
            raise ConfigError("DKD needs the Euclidean head (--head euclidean)")
        with torch.no_grad():
            model.head.weight[new] = model.head.weight[0].clone()
            model.head.bias[new] = model.head.bias[0].clone()

    def prepare(self, model: SegmentationNet, ctx: StepContext, data: Any) -> None:
        self.frozen = ctx.old_model is not None and self.options.freeze_bn
        if self.frozen:
            for module in model.modules():
                if isinstance(module, nn.BatchNorm2d):
                    module.requires_grad_(False)

    def train_mode(self, model: SegmentationNet) -> None:
        model.train()
        if getattr(self, "frozen", False):
            for module in model.modules():
                if isinstance(module, nn.BatchNorm2d):
                    module.eval()  # running statistics stay as the previous step left them

    def loss(self, model: SegmentationNet, out: NetOutput, old_out: NetOutput | None, labels: Tensor,
             ctx: StepContext) -> dict[str, Tensor]:
        size = labels.shape[-2:]
        valid = labels != IGNORE_INDEX
        logits = out.full_logits(size)
        new = list(ctx.step.new_classes) if old_out is not None else list(range(1, ctx.step.num_classes))
        targets = (labels[:, None] == torch.tensor(new)[None, :, None, None]).float()
        head = model.head
        aux = interpolate_like(F.conv2d(out.embedding.detach(), head.weight[:1, :, None, None], head.bias[:1]), size)
        terms = {"bce": channel_bce(logits[:, new], targets, valid), "ac": self.options.ac_weight * channel_bce(aux, torch.zeros_like(aux), valid)}
        if old_out is None:
            return terms
        old = slice(1, ctx.step.num_old)
        old_logits = old_out.full_logits(size)
        terms["kd"] = self.options.kd_weight * channel_bce(logits[:, old], torch.sigmoid(old_logits[:, old]).detach(), valid)
        p, n = decomposed(out.embedding, head, old, size)
        with torch.no_grad():
            p_old, n_old = decomposed(old_out.embedding, ctx.old_model.head, old, size)
        terms["dkd_pos"] = self.options.dkd_weight * channel_bce(p, torch.sigmoid(p_old), valid)
        terms["dkd_neg"] = self.options.dkd_weight * channel_bce(n, torch.sigmoid(n_old), valid)
        return terms

    def decide(self, logits: Tensor, size: tuple[int, int], ctx: StepContext) -> Tensor:
        """Background (0) unless some foreground sigmoid exceeds 0.5; then the best foreground
        (on logits upsampled to ``size``; DKD is not exported)."""
        scores, best = interpolate_like(logits, size)[:, 1:].max(dim=1)
        return torch.where(scores > 0, best + 1, torch.zeros_like(best))
