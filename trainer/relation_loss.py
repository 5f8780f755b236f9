"""L_rel, hierarchical relation distillation (TOPICS §III-D): keep the constellation of the old
classes' hyperplanes.

Distances between classes are |d(o_i, H_j)|, the absolute signed distance of class i's offset to
class j's hyperplane, over the old classes (every old channel except the background, 0). Before the
step, the old model fixes for every anchor i its k = 3 positives P(i): the hyperplanes nearest to
o_i (j ≠ i). During the step, with s_ij = 1 − d_ij / max_j d_ij on the current parameters,

    L_rel = mean over (i, p ∈ P(i)) of −log( e^{s_ip/τ} / (e^{s_ip/τ} + Σ_{n ∉ P(i) ∪ {i}} e^{s_in/τ}) ),

with τ = 0.07. The row maximum d_max runs over all old columns of the row.
"""

from __future__ import annotations

import torch
from torch import Tensor

from topics.trainer import poincare


def offset_plane_distances(offsets: Tensor, normals: Tensor, *, c: float) -> Tensor:
    """(K, K) |d(o_i, H_j)| for the given rows of class offsets and normals (K, D)."""
    return poincare.point_hyperplane_distance(offsets, offsets, normals, c=c).abs()


def relation_positives(distances: Tensor, top_k: int = 3) -> Tensor:
    """(K, K) bool: the k nearest hyperplanes of every anchor, excluding itself and the background."""
    k = distances.shape[0]
    masked = distances.clone()
    masked.fill_diagonal_(float("inf"))
    masked[:, 0] = float("inf")
    positives = torch.zeros(k, k, dtype=torch.bool)
    top_k = min(top_k, k - 2)
    if top_k > 0:
        positives.scatter_(1, masked.topk(top_k, dim=1, largest=False).indices, True)
    positives[0] = False  # the background is never an anchor
    return positives


def relation_loss(distances: Tensor, positives: Tensor, tau: float = 0.07) -> Tensor:
    """InfoNCE over the fixed positives; 0 when there are none (fewer than 3 old classes)."""
    k = distances.shape[0]
    if not positives.any():
        return distances.new_zeros(())
    similarity = 1.0 - distances / distances.amax(dim=1, keepdim=True).clamp_min(poincare.NORM_FLOOR)
    logits = similarity / tau
    eye = torch.eye(k, dtype=torch.bool)
    negatives = ~positives & ~eye
    negatives[:, 0] = False
    neg_logits = logits.masked_fill(~negatives, float("-inf"))
    neg_lse = torch.logsumexp(neg_logits, dim=1, keepdim=True)  # (K, 1)
    pairs = positives.nonzero(as_tuple=True)
    pos = logits[pairs]
    denominator = torch.logaddexp(pos, neg_lse[pairs[0], 0])
    return (denominator - pos).mean()
