"""Imprinted initialisation of new classes (not in the paper): each new node starts as the
hyperplane that separates its labelled pixels from the step's other labelled pixels in the old
model's feature space, instead of a hyperplane through the origin.

Why: a hyperplane through the origin is positive on about half of all pixels at the initial logit
scale (×14.3), so the first iterations of a step push the new node down everywhere; the gradient
norm then exceeds the clipping norm 10–25× and the short increments barely move it
(benchmarks/results/increment_dynamics_notes.md). Imprinting (Qi et al., CVPR 2018, "Low-shot
learning with imprinted weights") starts the node positive on its own pixels only.

For new class k, with u = exp(α)·f the scaled embedding at the output stride (the head's tangent
vectors at the origin, before the exp map), μ_k the mean u over the sampled cells labelled k and
ν_k the mean u over the other labelled cells:

    d = (μ_k − ν_k)/‖μ_k − ν_k‖,  t = ⟨(μ_k + ν_k)/2, d⟩,  p_k = project(expmap0(t·d)),  r_k = d/√c,

so the geodesic hyperplane through p_k orthogonal to the d axis splits the two means, positive on
the μ_k side; ‖r_k‖ = 1/√c is the expected norm of the reference's random normals
(N(0, D⁻¹/c) per entry), which keeps the initial logit scale. The Euclidean head takes
w_k = d (unit norm, as its random rows have about) and b_k = −t.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
import torch.nn.functional as F
from torch import Tensor

from topics.evenly_spaced import evenly_spaced_indices
from topics.label_specs import IGNORE_INDEX
from topics.trainer import poincare
from topics.trainer.heads import EuclideanHead, HyperbolicHead
from topics.trainer.model import SegmentationNet


@torch.no_grad()
def sampled_features(model: SegmentationNet, data, images: int) -> tuple[Tensor, Tensor]:
    """(u (N, D) float32, labels (N,) long): the scaled embedding and the label of every labelled
    cell (labels taken at the output stride, nearest) of up to ``images`` evenly spaced samples."""
    head = model.head
    scale = head.feature_scale() if isinstance(head, HyperbolicHead) else 1.0
    features, labels = [], []
    was_training = model.training
    model.eval()
    for index in evenly_spaced_indices(len(data), images):
        image, label = data[index]
        u = (model.forward_embedding(model.forward_features(image[None])) * scale)[0].float()  # (D, h, w)
        small = F.interpolate(label[None, None].float(), size=u.shape[-2:], mode="nearest")[0, 0].long().flatten()
        keep = small != IGNORE_INDEX
        features.append(u.flatten(1).T[keep])
        labels.append(small[keep])
    model.train(was_training)
    return torch.cat(features), torch.cat(labels)


def class_splits(u: Tensor, labels: Tensor, classes: Sequence[int], rest_quantile: float = 0.0) -> tuple[Tensor, Tensor]:
    """(direction (K, D), split (K,)) float64 per class of ``classes``: d and t of the module
    docstring from the cells ``u`` (N, D) labelled ``labels``, t raised to the ``rest_quantile`` q
    of ⟨u, d⟩ over the other cells where that is larger, so that the node starts negative on a
    share ≥ q of them (q = 0: the midpoint, which is always larger); d = 0 for a class with no
    cell, or no other cell, to split."""
    u = u.double()
    directions, splits = [], []
    for k in classes:
        mine = labels == k
        if not mine.any() or mine.all():
            directions.append(torch.zeros(u.shape[1], dtype=torch.float64))
            splits.append(0.0)
            continue
        inside, outside = u[mine].mean(dim=0), u[~mine].mean(dim=0)
        gap = inside - outside
        d = gap / gap.norm().clamp_min(1e-12)
        t = float(((inside + outside) / 2) @ d)
        t = max(t, float(torch.quantile(u[~mine] @ d, rest_quantile)))
        directions.append(d)
        splits.append(t)
    return torch.stack(directions), torch.tensor(splits, dtype=torch.float64)


@torch.no_grad()
def imprint(head: HyperbolicHead | EuclideanHead, rows: Sequence[int], direction: Tensor, split: Tensor) -> None:
    """Set the hyperplanes of head channels ``rows``: unit directions d (K, D), splits t (K,)
    (module docstring)."""
    rows, split = list(rows), split[:, None]
    if isinstance(head, HyperbolicHead):
        c = head.curvature
        offsets = poincare.project(poincare.expmap0(split * direction, c=c, dim=1), c=c, dim=1)
        head.offsets[rows] = offsets.to(head.offsets.dtype)
        head.normals[rows] = (direction / c ** 0.5).to(head.normals.dtype)
    else:
        head.weight[rows] = direction.to(head.weight.dtype)
        head.bias[rows] = -split[:, 0].to(head.bias.dtype)


def imprint_new_classes(model: SegmentationNet, data, new_classes: Sequence[int], images: int,
                        rest_quantile: float = 0.0) -> int:
    """Imprint every new class seen in the sampled images; returns how many were imprinted (a class
    without labelled cells there keeps its origin initialisation)."""
    u, labels = sampled_features(model, data, images)
    direction, split = class_splits(u, labels, new_classes, rest_quantile)
    seen = [row for row in range(len(new_classes)) if direction[row].any()]
    if seen:
        imprint(model.head, [new_classes[row] for row in seen], direction[seen], split[seen])
    return len(seen)
