"""Classifier heads: the Poincaré MLR head of TOPICS and a Euclidean 1×1 head, one contract.

A head maps the Euclidean embedding (B, D, h, w) to logits (B, K, h, w), can ``grow`` by new
classes at the end (an incremental step), and reports ``ball_parameters`` for the Riemannian
optimiser (none for the Euclidean head).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from enum import Enum

import torch
from torch import Tensor, nn

from topics.trainer import poincare


class NewClassInit(str, Enum):
    ORIGIN = "origin"  # offset at the origin, random normal (the TOPICS reference)
    PARENT = "parent"  # copy the parent node's hyperplane, with a small perturbation of the normal
    IMPRINT = "imprint"  # origin here; the method then imprints the hyperplane from the step's data (topics.trainer.imprint)


PARENT_INIT_NOISE = 0.1
"""Relative perturbation of a copied normal, so a child can leave its parent's hyperplane."""


LOGIT_SCALE_INIT = math.log(1 / 0.07)
"""Initial log logit scale s: logits start multiplied by exp(s) = 1/0.07 ≈ 14.3 (the reference)."""

LOGIT_SCALE_MAX = math.log(100.0)
"""s is clamped to ≤ ln 100 on every forward (the reference, after CLIP/MERU)."""


class HyperbolicHead(nn.Module):
    """Poincaré MLR as the TOPICS reference has it: feature scale → exp map at the origin →
    projection inside the ball → one hyperplane per class → logit scale.

    u = exp(α)·f with α learnable, initialised to ln D^−½ and clamped to ≤ 0 (MERU); optionally
    clipped to ‖u‖ ≤ ``clip_radius`` (Guo et al., an ablation; None = off, the reference);
    x = project(expmap0(u)); ζ_k = exp(s)·2‖a_k‖·d(x; p_k, a_k) with a_k = (1 − c‖p_k‖²)·r_k,
    s learnable, initialised to ln(1/0.07) and clamped to ≤ ln 100. ``offsets`` p (K, D) are points
    on the ball (Riemannian SGD); ``normals`` r (K, D) are Euclidean. ``scales=False`` fixes
    exp(α) = exp(s) = 1 (the head before the reference's scales, an ablation).
    """

    def __init__(self, embed_dim: int, num_classes: int, *, curvature: float, clip_radius: float | None = None,
                 scales: bool = True) -> None:
        super().__init__()
        self.curvature = curvature
        self.clip_radius = clip_radius
        self.embed_dim = embed_dim
        self.offsets = nn.Parameter(torch.zeros(num_classes, embed_dim))
        self.normals = nn.Parameter(torch.randn(num_classes, embed_dim) * self.normal_std)
        self.learnable_scales = scales
        if scales:
            self.feature_log_scale = nn.Parameter(torch.tensor(-0.5 * math.log(embed_dim)))
            self.logit_log_scale = nn.Parameter(torch.tensor(LOGIT_SCALE_INIT))

    @property
    def normal_std(self) -> float:
        """Initial normal scale D^-1/2 / √c, as in the TOPICS reference."""
        return 1.0 / math.sqrt(self.embed_dim) / math.sqrt(self.curvature)

    @property
    def num_classes(self) -> int:
        return self.offsets.shape[0]

    @property
    def radius_limit(self) -> float:
        """Largest norm of the scaled feature u: the projection's, or the clipping radius if smaller."""
        limit = poincare.projection_radius(self.curvature)
        return limit if self.clip_radius is None else min(limit, self.clip_radius)

    def feature_scale(self) -> Tensor:
        """exp(min(α, 0)), a 0-d tensor (1 without learnable scales)."""
        if not self.learnable_scales:
            return self.offsets.new_ones(())
        return _clamped(self.feature_log_scale, 0.0, self.training).exp()

    def logit_scale(self) -> Tensor:
        """exp(min(s, ln 100)), a 0-d tensor (1 without learnable scales)."""
        if not self.learnable_scales:
            return self.offsets.new_ones(())
        return _clamped(self.logit_log_scale, LOGIT_SCALE_MAX, self.training).exp()

    def transported_normals(self) -> Tensor:
        """a = (1 − c‖p‖²)·r, (K, D)."""
        return poincare.transported_normals(self.offsets, self.normals, c=self.curvature)

    def forward(self, embedding: Tensor) -> Tensor:
        u = embedding * self.feature_scale()
        distances = poincare.mlr_logits(u, self.offsets, self.transported_normals(), c=self.curvature, radius=self.radius_limit)
        return self.logit_scale() * distances

    def radius(self, embedding: Tensor) -> Tensor:
        """(B, 1, h, w) geodesic distance of each pixel's ball point to the origin."""
        return poincare.dist0_from_features(embedding * self.feature_scale(), c=self.curvature, radius=self.radius_limit)

    def ball_parameters(self) -> list[nn.Parameter]:
        return [self.offsets]

    @torch.no_grad()
    def grow(self, parents: Sequence[int], init: NewClassInit, generator: torch.Generator | None = None) -> None:
        """Append ``len(parents)`` classes; ``parents[i]`` is the new class's parent channel or -1."""
        old, new = self.num_classes, len(parents)
        offsets = torch.cat([self.offsets.data, torch.zeros(new, self.embed_dim)])
        normals = torch.cat([self.normals.data, torch.randn(new, self.embed_dim, generator=generator) * self.normal_std])
        if NewClassInit(init) is NewClassInit.PARENT:
            for i, parent in enumerate(parents):
                if 0 <= parent < old + i:  # a parent new in this step is copied once it is initialised itself
                    offsets[old + i] = offsets[parent]
                    normals[old + i] = normals[parent] * (1 + PARENT_INIT_NOISE * torch.randn(self.embed_dim, generator=generator))
        self.offsets = nn.Parameter(offsets)
        self.normals = nn.Parameter(normals)


def _clamped(log_scale: nn.Parameter, ceiling: float, training: bool) -> Tensor:
    """min(log_scale, ceiling). In training the parameter itself is clamped first, as the
    reference does on every forward: a functional clamp alone would leave a parameter that
    crossed the ceiling there for good, with zero gradient."""
    if training and log_scale.item() > ceiling:  # only then: an in-place write invalidates earlier uses in the graph
        with torch.no_grad():
            log_scale.clamp_(max=ceiling)
    return log_scale.clamp(max=ceiling)


class EuclideanHead(nn.Module):
    """A 1×1 convolution with bias: the Euclidean counterpart for ablations and baselines."""

    def __init__(self, embed_dim: int, num_classes: int) -> None:
        super().__init__()
        self.embed_dim = embed_dim
        self.weight = nn.Parameter(torch.randn(num_classes, embed_dim) / math.sqrt(embed_dim))
        self.bias = nn.Parameter(torch.zeros(num_classes))

    @property
    def num_classes(self) -> int:
        return self.weight.shape[0]

    def forward(self, embedding: Tensor) -> Tensor:
        return nn.functional.conv2d(embedding, self.weight[:, :, None, None], self.bias)

    def radius(self, embedding: Tensor) -> Tensor:
        return torch.linalg.vector_norm(embedding, dim=1, keepdim=True)

    def ball_parameters(self) -> list[nn.Parameter]:
        return []

    @torch.no_grad()
    def grow(self, parents: Sequence[int], init: NewClassInit, generator: torch.Generator | None = None) -> None:
        old, new = self.num_classes, len(parents)
        weight = torch.cat([self.weight.data, torch.randn(new, self.embed_dim, generator=generator) / math.sqrt(self.embed_dim)])
        bias = torch.cat([self.bias.data, torch.zeros(new)])
        if NewClassInit(init) is NewClassInit.PARENT:
            for i, parent in enumerate(parents):
                if 0 <= parent < old + i:  # a parent new in this step is copied once it is initialised itself
                    weight[old + i] = weight[parent] * (1 + PARENT_INIT_NOISE * torch.randn(self.embed_dim, generator=generator))
                    bias[old + i] = bias[parent]
        self.weight = nn.Parameter(weight)
        self.bias = nn.Parameter(bias)
