"""Turning logits into predictions: the hierarchical decision and pseudo-labels, under two rules.

- ``path-product`` (the paper's text): score_v = Σ_{a ∈ A(v)} log σ(z_a) + Σ_{c ∈ children(v)}
  log σ(−z_c), the log-probability of the root-to-v path, times, for a partly refined parent, the
  probability of none of its known children. log σ(z) = min(z, 0) − log1p(exp(−|z|)) is finite
  for any z (torch's fused ``logsigmoid`` evaluates exactly this), and log σ(−z) = log σ(z) − z.
- ``path-sum`` (the reference code): score_v = Σ_{a ∈ A(v)} z_a, the raw logits summed along the
  path; its confidence is σ(score_v). Linear in z, so deciding before or after a bilinear
  upsampling of the logits gives the same scores.

Both are one matrix product with ``ProtocolStep.decode_matrix`` (path-sum uses its first C
columns), the same 1×1 convolution the ONNX export uses; the candidates are the step's channels
that own dataset ids.

Evaluation decides as the exported model does (``decide_at``): candidate scores at the output
stride, upsampled bilinearly to the image, then the best candidate, so that the mIoU a run
reports is the mIoU of the model it ships.
"""

from __future__ import annotations

import math
from enum import Enum

import torch
from torch import Tensor

from topics.label_specs import IGNORE_INDEX


class DecisionRule(str, Enum):
    PATH_PRODUCT = "path-product"  # Π σ(z) along the path (the paper's text)
    PATH_SUM = "path-sum"  # Σ z along the path, σ of the sum as confidence (the reference code)


def stable_logsigmoid(z: Tensor) -> Tensor:
    """log σ(z) = min(z, 0) − log(1 + exp(−|z|)), elementwise, any shape."""
    return torch.nn.functional.logsigmoid(z)


def candidate_scores(logits: Tensor, decode: Tensor, rule: DecisionRule = DecisionRule.PATH_PRODUCT) -> Tensor:
    """(B, C, H, W) logits, (N, 2C) decode matrix -> (B, N, H, W) candidate scores: path
    log-probabilities (path-product) or path sums of logits (path-sum)."""
    if DecisionRule(rule) is DecisionRule.PATH_SUM:
        return torch.einsum("nc,bchw->bnhw", decode[:, : logits.shape[1]].to(logits.dtype), logits)
    positive = stable_logsigmoid(logits)
    both = torch.cat([positive, positive - logits], dim=1)
    return torch.einsum("nc,bchw->bnhw", decode.to(logits.dtype), both)


def score_log_probability(scores: Tensor, rule: DecisionRule) -> Tensor:
    """Candidate scores -> log-probabilities: unchanged for path-product, log σ for path-sum."""
    return stable_logsigmoid(scores) if DecisionRule(rule) is DecisionRule.PATH_SUM else scores


def decide(logits: Tensor, decode: Tensor, candidates: Tensor,
           rule: DecisionRule = DecisionRule.PATH_PRODUCT) -> tuple[Tensor, Tensor]:
    """(predicted channel (B, H, W) long, its log-probability (B, H, W))."""
    best, arg = candidate_scores(logits, decode, rule).max(dim=1)
    return candidates[arg], score_log_probability(best, rule)


def upsampled_scores(logits: Tensor, decode: Tensor, size: tuple[int, int], rule: DecisionRule = DecisionRule.PATH_PRODUCT) -> Tensor:
    """(B, C, h, w) logits at the output stride -> (B, N, H, W) candidate scores at ``size``:
    scored at the output stride, then upsampled bilinearly (half-pixel centres, as ONNX Resize)."""
    scores = candidate_scores(logits, decode, rule)
    return torch.nn.functional.interpolate(scores, size=size, mode="bilinear", align_corners=False)


def decide_at(logits: Tensor, size: tuple[int, int], decode: Tensor, candidates: Tensor,
              rule: DecisionRule = DecisionRule.PATH_PRODUCT) -> tuple[Tensor, Tensor]:
    """The shipped decision: (predicted channel (B, H, W) long, its log-probability (B, H, W)) at
    ``size`` from logits at the output stride (``upsampled_scores``)."""
    best, arg = upsampled_scores(logits, decode, size, rule).max(dim=1)
    return candidates[arg], score_log_probability(best, rule)


def pseudo_labels(labels: Tensor, old_logits: Tensor, decode: Tensor, candidates: Tensor, threshold: float = 0.5,
                  rule: DecisionRule = DecisionRule.PATH_PRODUCT) -> Tensor:
    """Background pixels (label 0) take the old model's best class under ``rule`` when its
    probability exceeds ``threshold``, else 255 (ignored); other pixels keep their labels.

    path-product: Π σ(z_a) > τ; path-sum: σ(Σ z_a) > τ (the reference: τ = 0.5, a positive sum)."""
    predicted, log_prob = decide(old_logits, decode, candidates, rule)
    confident = log_prob > math.log(threshold)
    filled = torch.where(confident, predicted, torch.full_like(predicted, IGNORE_INDEX))
    return torch.where(labels == 0, filled, labels)
