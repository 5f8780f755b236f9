"""The hierarchical-loss alternatives of the TOPICS ablation (paper Table "hierarchical loss").

- path BCE / path CE: the class scores are path log-probabilities S_c = Σ_{a ∈ A(c)} log σ(z_a)
  (``decision.candidate_scores``); BCE against the one-hot class (log(1 − p) = log(−expm1(S))), or a
  softmax cross-entropy with S as logits;
- margin: HSSN's tree-triplet term on L2-normalised embeddings, d = 1 − cos: an anchor pixel of
  class c, a positive of a sibling class (same parent), a negative of a class with another parent,
  mean ReLU(d(a, p) − d(a, n) + m) with m = 0.6, at most ``per_class`` anchors per class (the first
  in raster order, as HSSN).
- flat BCE: independent sigmoids with one-hot targets over a flat class space.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor

from topics.label_specs import IGNORE_INDEX
from topics.trainer.decision import candidate_scores
from topics.trainer.reduction import masked_mean

MARGIN = 0.6


def candidate_targets(labels: Tensor, candidates: Tensor, num_classes: int) -> Tensor:
    """Channel labels -> position among the candidates, 255 for non-candidates and ignore."""
    lut = torch.full((num_classes + 1,), IGNORE_INDEX, dtype=torch.long)
    lut[candidates] = torch.arange(len(candidates))
    return lut[labels.clamp_max(num_classes)]


def path_bce(logits: Tensor, labels: Tensor, decode: Tensor, candidates: Tensor) -> Tensor:
    scores = candidate_scores(logits, decode)  # (B, N, H, W) log p
    target = candidate_targets(labels, candidates, logits.shape[1])
    valid = target != IGNORE_INDEX
    one_hot = F.one_hot(target.clamp_max(len(candidates) - 1), len(candidates)).permute(0, 3, 1, 2).bool()
    log_not = torch.log(-torch.expm1(scores.clamp_max(-1e-7)))
    per_pixel = -torch.where(one_hot, scores, log_not).sum(dim=1)
    return masked_mean(per_pixel, valid)


def path_cross_entropy(logits: Tensor, labels: Tensor, decode: Tensor, candidates: Tensor) -> Tensor:
    scores = candidate_scores(logits, decode)
    target = candidate_targets(labels, candidates, logits.shape[1])
    per_pixel = F.cross_entropy(scores, target, ignore_index=IGNORE_INDEX, reduction="none")
    return masked_mean(per_pixel, target != IGNORE_INDEX)


def flat_bce(logits: Tensor, labels: Tensor) -> Tensor:
    valid = labels != IGNORE_INDEX
    target = F.one_hot(labels.clamp_max(logits.shape[1] - 1), logits.shape[1]).permute(0, 3, 1, 2).float()
    per_pixel = F.binary_cross_entropy_with_logits(logits, target, reduction="none").sum(dim=1)
    return masked_mean(per_pixel, valid)


def margin_loss(embedding: Tensor, labels: Tensor, parent: Tensor, per_class: int = 200) -> Tensor:
    """Tree-triplet margin on (B, D, h, w) embeddings with labels at that size; parent: (C,) long."""
    features = F.normalize(embedding.permute(0, 2, 3, 1).reshape(-1, embedding.shape[1]), dim=1)
    flat = labels.reshape(-1)
    present = [int(c) for c in torch.unique(flat) if c != IGNORE_INDEX and c < len(parent)]
    losses = []
    for c in present:
        siblings = [s for s in present if s != c and parent[s] == parent[c]]
        others = [s for s in present if parent[s] != parent[c]]
        if not siblings or not others:
            continue
        anchor = features[flat == c][:per_class]
        positive = features[torch.isin(flat, torch.tensor(siblings))][: len(anchor)]
        negative = features[torch.isin(flat, torch.tensor(others))][: len(anchor)]
        n = min(len(anchor), len(positive), len(negative))
        d_pos = 1 - (anchor[:n] * positive[:n]).sum(dim=1)
        d_neg = 1 - (anchor[:n] * negative[:n]).sum(dim=1)
        losses.append(F.relu(d_pos - d_neg + MARGIN).mean())
    return torch.stack(losses).mean() if losses else embedding.new_zeros(())
