"""MicroSeg (Zhang et al., NeurIPS 2022): classification of class-agnostic region proposals, with
a frozen network and sigmoid pseudo-labels in incremental steps.

Deviation: the paper's proposals come from a pretrained Mask2Former, which cannot exist here; ours
are superpixels (``topics.data.proposals``: k-means on colour and position) computed at the output
stride. The unseen-cluster mining (K clusters and L_ua) is not implemented: background pixels stay
background. What remains is the paper's "micro" mechanism: embeddings are averaged inside each
proposal, the pooled vector is classified, and the result is painted back on the proposal's
pixels; sigmoid BCE (summed over classes, mean over labelled pixels); background pixels on which
the old model predicts an old foreground class with sigmoid >= 0.7 take that class; at t > 0 the
backbone, ASPP, embedding and old classifiers are frozen (only the new classes' and the
background's classifier rows train) and batch norm keeps its statistics.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F
from torch import Tensor, nn

from topics.data.proposals import superpixels
from topics.errors import ConfigError
from topics.label_specs import IGNORE_INDEX
from topics.trainer.choices import HeadKind
from topics.trainer.methods.base import FlatMethod, StepContext
from topics.trainer.methods.flat_losses import channel_bce
from topics.trainer.model import NetOutput, SegmentationNet


@dataclass(frozen=True, kw_only=True)
class MicroSegOptions:
    proposals: int = 32
    pseudo_threshold: float = 0.7

    def __post_init__(self) -> None:
        if self.proposals < 2 or not 0 < self.pseudo_threshold < 1:
            raise ConfigError("method_options: proposals >= 2 and 0 < pseudo_threshold < 1 are required")


def region_ids(images: Tensor, size: tuple[int, int], count: int) -> Tensor:
    """(B, 3, H, W) normalised images -> (B, h, w) proposal ids at the output stride."""
    small = F.interpolate(images, size=size, mode="area").permute(0, 2, 3, 1).numpy()
    return torch.from_numpy(np.stack([superpixels(image, count) for image in small]))


def region_logits(head: nn.Module, embedding: Tensor, regions: Tensor, count: int) -> Tensor:
    """Average the embedding inside each region, classify the mean, paint it back: (B, C, h, w)."""
    batch, dim = embedding.shape[:2]
    one_hot = F.one_hot(regions.flatten(1), count).float()  # (B, h·w, R)
    sums = torch.einsum("bdn,bnr->bdr", embedding.flatten(2), one_hot)
    means = sums / one_hot.sum(dim=1).clamp_min(1.0)[:, None, :]
    per_region = head(means[:, :, :, None])[:, :, :, 0]  # (B, C, R)
    return torch.einsum("bcr,bnr->bcn", per_region, one_hot).view(batch, -1, *embedding.shape[2:])


class MicroSeg(FlatMethod):
    name = "microseg"
    Options = MicroSegOptions
    default_head = HeadKind.EUCLIDEAN
    exportable = False


    def outputs(self, model: SegmentationNet, images: Tensor, out: NetOutput) -> NetOutput:
        regions = region_ids(images, out.embedding.shape[-2:], self.options.proposals)
        return NetOutput(region_logits(model.head, out.embedding, regions, self.options.proposals), out.embedding, out.features)

    def prepare(self, model: SegmentationNet, ctx: StepContext, data: Any) -> None:
        self.frozen = ctx.old_model is not None
        if not self.frozen:
            return
        for part in (model.backbone, model.aspp, model.embed):
            part.requires_grad_(False)
        trainable = torch.zeros(ctx.step.num_classes, 1)
        trainable[[0, *ctx.step.new_classes]] = 1.0
        for name, parameter in model.head.named_parameters():
            parameter.register_hook(lambda grad, mask=trainable: grad * (mask if grad.dim() == 2 else mask[:, 0]))

    def train_mode(self, model: SegmentationNet) -> None:
        model.train()
        if getattr(self, "frozen", False):
            model.eval()  # every batch-norm layer is frozen; the head has none

    def loss(self, model: SegmentationNet, out: NetOutput, old_out: NetOutput | None, labels: Tensor,
             ctx: StepContext) -> dict[str, Tensor]:
        size = labels.shape[-2:]
        if old_out is not None:
            with torch.no_grad():
                old_scores = torch.sigmoid(old_out.full_logits(size))
                best, predicted = old_scores[:, 1:].max(dim=1)
                take = (labels == 0) & (best >= self.options.pseudo_threshold)
                labels = torch.where(take, predicted + 1, labels)
        valid = labels != IGNORE_INDEX
        targets = F.one_hot(labels.clamp_max(ctx.step.num_classes - 1), ctx.step.num_classes).permute(0, 3, 1, 2).float()
        return {"bce": channel_bce(out.full_logits(size), targets, valid)}
