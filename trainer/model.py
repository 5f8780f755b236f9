"""The segmentation network: backbone → ASPP → embedding → classifier head.

Contract (after timm): ``forward_features`` gives the backbone stages and the ASPP output,
``forward_embedding`` the D-dimensional Euclidean embedding at the output stride, ``forward_head``
the logits at the output stride, and ``forward`` all of it (``NetOutput``). ``grow`` appends
classes to the head for an incremental step.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import torch
from torch import Tensor, nn

from topics.trainer.aspp import ASPP, interpolate_like
from topics.trainer.backbone import ResNetLite
from topics.trainer.choices import HeadKind
from topics.trainer.config import ModelConfig
from topics.trainer.heads import EuclideanHead, HyperbolicHead, NewClassInit


@dataclass
class NetOutput:
    """logits (B, K, h, w) and embedding (B, D, h, w) at the output stride; ``features`` are the
    four backbone stages followed by the ASPP output (for feature distillation)."""

    logits: Tensor
    embedding: Tensor
    features: list[Tensor]

    def full_logits(self, size: tuple[int, int]) -> Tensor:
        """Logits bilinearly upsampled to ``size`` (the losses work at input resolution)."""
        return interpolate_like(self.logits, size)


def build_head(config: ModelConfig, num_classes: int) -> HyperbolicHead | EuclideanHead:
    if config.head is HeadKind.HYPERBOLIC:
        return HyperbolicHead(config.embed_dim, num_classes, curvature=config.curvature, clip_radius=config.clip_radius,
                              scales=config.learnable_scales)
    return EuclideanHead(config.embed_dim, num_classes)


class SegmentationNet(nn.Module):
    """DeepLabV3-style network for ``num_classes`` classes."""

    def __init__(self, config: ModelConfig, num_classes: int) -> None:
        super().__init__()
        self.config = config
        self.backbone = ResNetLite(config.width, config.output_stride)
        self.aspp = ASPP(self.backbone.out_channels, config.aspp_channels, config.aspp_rates)
        self.embed = nn.Conv2d(config.aspp_channels, config.embed_dim, 1)
        nn.init.xavier_uniform_(self.embed.weight)
        nn.init.zeros_(self.embed.bias)
        self.head = build_head(config, num_classes)

    @property
    def num_classes(self) -> int:
        return self.head.num_classes

    def forward_features(self, image: Tensor) -> list[Tensor]:
        stages = self.backbone(image)
        return stages + [self.aspp(stages[-1])]

    def forward_embedding(self, features: list[Tensor]) -> Tensor:
        return self.embed(features[-1])

    def forward_head(self, embedding: Tensor) -> Tensor:
        return self.head(embedding)

    def forward(self, image: Tensor) -> NetOutput:
        """image: (B, 3, H, W) normalised float32. Under bf16 autocast (``topics.trainer.precision``)
        the features are bf16; the embedding and the logits are always float32."""
        features = self.forward_features(image)
        embedding = self.forward_embedding(features)
        with torch.autocast("cpu", enabled=False):  # the head's hyperbolic maths needs float32
            embedding = embedding.float()
            return NetOutput(self.forward_head(embedding), embedding, features)

    def grow(self, parents: Sequence[int], init: NewClassInit, generator: torch.Generator | None = None) -> None:
        """Append ``len(parents)`` classes (see the heads' ``grow``)."""
        self.head.grow(parents, init, generator)

    def ball_parameters(self) -> list[nn.Parameter]:
        return self.head.ball_parameters()
