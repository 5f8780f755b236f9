"""MiB + AWT (Goswami et al., WACV 2023): MiB whose new classifiers start from the background
classifier's weights on the embedding channels that matter most for the background.

Before the step, integrated gradients (zero baseline, ``ig_steps`` steps) of the old model's summed
background logit with respect to the classifier input (the embedding) are computed on the step's
training images, masked to the pixels of the new classes; the attribution is averaged over images,
max-pooled over space, and the top ``top_percent`` % channels m get w_new = w_init + m ⊙ w_bg, with
PyTorch's default random w_init and bias (no MiB bias shift).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import torch
import torch.nn.functional as F
from torch import Tensor

from topics.errors import ConfigError
from topics.trainer.choices import HeadKind
from topics.trainer.heads import EuclideanHead, NewClassInit
from topics.trainer.methods.base import FlatMethod, StepContext
from topics.trainer.methods.mib import mib_loss
from topics.trainer.model import NetOutput, SegmentationNet


@dataclass(frozen=True, kw_only=True)
class AWTOptions:
    kd_weight: float = 10.0
    top_percent: float = 25.0
    ig_steps: int = 20
    attribution_images: int = 64

    def __post_init__(self) -> None:
        if not 0 < self.top_percent <= 100:
            raise ConfigError(f"method_options.top_percent must be in (0, 100], got {self.top_percent}")
        if self.ig_steps < 1 or self.attribution_images < 1:
            raise ConfigError("method_options.ig_steps and attribution_images must be >= 1")


def integrated_gradients(function, x: Tensor, steps: int) -> Tensor:
    """IG of scalar ``function`` at ``x`` with a zero baseline: x ⊙ mean_{k=1..steps} ∇f(k/steps · x)."""
    total = torch.zeros_like(x)
    for k in range(1, steps + 1):
        point = (x * (k / steps)).detach().requires_grad_(True)
        (grad,) = torch.autograd.grad(function(point), point)
        total += grad
    return x * total / steps


def channel_attribution(old_model: SegmentationNet, data: Any, new_classes: list[int], steps: int, limit: int) -> Tensor | None:
    """(D,) background attribution per embedding channel over images holding new-class pixels."""
    maps = []
    for index in range(len(data)):
        image, label = data[index]
        mask = torch.isin(label, torch.tensor(new_classes))
        if not mask.any():
            continue
        with torch.no_grad():
            embedding = old_model.forward_embedding(old_model.forward_features(image[None]))
        attribution = integrated_gradients(lambda e: old_model.forward_head(e)[:, 0].sum(), embedding, steps)[0]
        small = F.interpolate(mask[None, None].float(), size=attribution.shape[-2:], mode="nearest")[0, 0]
        maps.append(attribution * small)
        if len(maps) == limit:
            break
    if not maps:
        return None
    return torch.stack(maps).mean(dim=0).amax(dim=(1, 2))


class MiBAWT(FlatMethod):
    name = "mib-awt"
    Options = AWTOptions
    default_head = HeadKind.EUCLIDEAN


    def init_new_classes(self, model: SegmentationNet, ctx: StepContext) -> None:
        model.grow([-1] * len(ctx.step.new_classes), NewClassInit.ORIGIN, ctx.generator)
        if not isinstance(model.head, EuclideanHead):
            raise ConfigError("MiB+AWT needs the Euclidean head (--head euclidean)")

    def prepare(self, model: SegmentationNet, ctx: StepContext, data: Any) -> None:
        if ctx.old_model is None:
            return
        new = list(ctx.step.new_classes)
        scores = channel_attribution(ctx.old_model, data, new, self.options.ig_steps, self.options.attribution_images)
        if scores is None:
            return
        keep = max(1, round(len(scores) * self.options.top_percent / 100))
        mask = torch.zeros_like(scores)
        mask[scores.topk(keep).indices] = 1.0
        with torch.no_grad():
            model.head.weight[new] += mask * model.head.weight[0].clone()
        self.selected_channels = mask

    def loss(self, model: SegmentationNet, out: NetOutput, old_out: NetOutput | None, labels: Tensor,
             ctx: StepContext) -> dict[str, Tensor]:
        return mib_loss(out, old_out, labels, ctx, self.options.kd_weight)
