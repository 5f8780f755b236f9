"""PLOP (Douillard et al., CVPR 2021): entropy-thresholded pseudo-labels and Local POD.

Pseudo-labels: a background pixel takes the old model's class ĉ when its normalised entropy
u = H(softmax(z_old)) / log|C_old| is below τ_ĉ, the median of u over the background pixels the
old model assigns to ĉ on the step's training images (floored at 0.001); otherwise it is ignored.
The reference approximates the median with a histogram; we compute the exact median. The
cross-entropy of every image is weighted by ν, its share of confidently pseudo-labelled background.

Local POD on the four backbone stages and the ASPP output: activations are squared; for scales
s ∈ {1, 2, 4} the map is cut into s×s patches whose width- and height-pooled means are
concatenated; L_pod = mean over maps of λ·sqrt(|C_0:t| / |C_t|)·‖Φ_new − Φ_old‖₂ (per image,
averaged over the batch), λ = 0.01. New classifiers use MiB's background initialisation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
from torch import Tensor

from topics.errors import ConfigError
from topics.label_specs import IGNORE_INDEX
from topics.trainer.choices import HeadKind
from topics.trainer.methods.base import FlatMethod, StepContext
from topics.trainer.methods.flat_losses import cross_entropy
from topics.trainer.methods.mib import background_init
from topics.trainer.model import NetOutput, SegmentationNet
from topics.trainer.pseudo_thresholds import background_values_by_class

SCALES = (1, 2, 4)


@dataclass(frozen=True, kw_only=True)
class PLOPOptions:
    pod_weight: float = 0.01
    threshold_floor: float = 0.001
    median_images: int = 128

    def __post_init__(self) -> None:
        if self.pod_weight < 0 or not 0 <= self.threshold_floor < 1 or self.median_images < 1:
            raise ConfigError("method_options: pod_weight >= 0, 0 <= threshold_floor < 1 and median_images >= 1 are required")


def normalized_entropy(logits: Tensor) -> Tensor:
    """(B, C, H, W) -> (B, H, W): entropy of the softmax divided by log C, in [0, 1]."""
    log_p = torch.log_softmax(logits, dim=1)
    return -(log_p.exp() * log_p).sum(dim=1) / math.log(logits.shape[1])


def pod_embedding(feature: Tensor) -> Tensor:
    """(B, C, H, W) -> (B, F): width- and height-pooled means of squared activations per patch."""
    squared = feature * feature
    parts = []
    for s in SCALES:
        for rows in torch.tensor_split(squared, s, dim=2):
            for patch in torch.tensor_split(rows, s, dim=3):
                parts.append(patch.mean(dim=3).flatten(1))
                parts.append(patch.mean(dim=2).flatten(1))
    return torch.cat(parts, dim=1)


def local_pod(features: list[Tensor], old_features: list[Tensor], factor: float) -> Tensor:
    """Features may be bf16 (bf16 training): the distillation is computed in float32."""
    distances = [torch.linalg.vector_norm(pod_embedding(f.float()) - pod_embedding(o.detach().float()), dim=1).mean()
                 for f, o in zip(features, old_features)]
    return factor * torch.stack(distances).mean()


class PLOP(FlatMethod):
    name = "plop"
    Options = PLOPOptions
    default_head = HeadKind.EUCLIDEAN


    def init_new_classes(self, model: SegmentationNet, ctx: StepContext) -> None:
        background_init(model, ctx)

    @torch.no_grad()
    def prepare(self, model: SegmentationNet, ctx: StepContext, data: Any) -> None:
        """Per old class, the median normalised entropy of background pixels assigned to it."""
        self.thresholds = None
        if ctx.old_model is None:
            return
        values = background_values_by_class(ctx.old_model, data, self.options.median_images, ctx.step.num_old,
                                            lambda logits: (logits.argmax(dim=1), normalized_entropy(logits)))
        medians = [float(np.median(v.double().numpy())) if len(v) else 1.0 for v in values]
        self.thresholds = torch.tensor([max(m, self.options.threshold_floor) for m in medians])

    def loss(self, model: SegmentationNet, out: NetOutput, old_out: NetOutput | None, labels: Tensor,
             ctx: StepContext) -> dict[str, Tensor]:
        logits = out.full_logits(labels.shape[-2:])
        if old_out is None:
            return {"ce": cross_entropy(logits, labels)}
        with torch.no_grad():
            old_logits = old_out.full_logits(labels.shape[-2:])
            entropy, predicted = normalized_entropy(old_logits), old_logits.argmax(dim=1)
            background = labels == 0
            confident = background & (entropy < self.thresholds[predicted])
            targets = torch.where(confident, predicted, torch.where(background, torch.full_like(labels, IGNORE_INDEX), labels))
            nu = confident.flatten(1).sum(1).float() / (background.flatten(1).sum(1).float() + 1e-6)
            weight = torch.where(background.flatten(1).any(1), nu, torch.ones_like(nu))[:, None, None].expand_as(labels)
        terms = {"ce": cross_entropy(logits, targets, weight)}
        if self.options.pod_weight > 0:
            factor = self.options.pod_weight * math.sqrt(ctx.step.num_classes / len(ctx.step.new_classes))
            terms["pod"] = local_pod(out.features, old_out.features, factor)
        return terms
