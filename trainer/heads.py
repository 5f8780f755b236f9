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


PARENT_INIT_NOISE = 0.1
"""Relative perturbation of a copied normal, so a child can leave its parent's hyperplane."""


class HyperbolicHead(nn.Module):
    """Poincaré MLR: clip (Guo et al.) → exp map at the origin → one hyperplane per class.

    ``offsets`` p (K, D) are points on the ball (trained with Riemannian SGD); ``normals`` a (K, D)
    are Euclidean. Logits ζ_k = 2‖a_k‖·d(x; p_k, a_k), computed in the folded one-matmul form.
    """

    def __init__(self, embed_dim: int, num_classes: int, *, curvature: float, clip_radius: float) -> None:
        super().__init__()
        self.curvature = curvature
        self.clip_radius = clip_radius
        self.embed_dim = embed_dim
        self.offsets = nn.Parameter(torch.zeros(num_classes, embed_dim))
        self.normals = nn.Parameter(torch.randn(num_classes, embed_dim) * self.normal_std)

    @property
    def normal_std(self) -> float:
        """Initial normal scale D^-1/2 / √c, as in the TOPICS reference."""
        return 1.0 / math.sqrt(self.embed_dim) / math.sqrt(self.curvature)

    @property
    def num_classes(self) -> int:
        return self.offsets.shape[0]

    def forward(self, embedding: Tensor) -> Tensor:
        return poincare.mlr_logits(embedding, self.offsets, self.normals, c=self.curvature, radius=self.clip_radius)

    def radius(self, embedding: Tensor) -> Tensor:
        """(B, 1, h, w) geodesic distance of each pixel's ball point to the origin."""
        return poincare.dist0_from_features(embedding, c=self.curvature, radius=self.clip_radius)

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
