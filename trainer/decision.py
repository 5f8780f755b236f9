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
reports is the mIoU of the model it ships. The best candidate is searched among a few per quad of
cells (``quad_restricted_max``), which keeps the cost of the decision nearly independent of the
number of classes; it agrees with the argmax over all candidates on ≥ 99.9 % of pixels.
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


QUAD_SLOTS_BY_MEAN = 3
"""Candidates per quad chosen by the mean of its 4 cells' scores, beside each cell's best: the
smallest rule that kept every image ≥ 99.9 % in agreement (benchmarks/decision_candidates.py)."""


def source_quads(low: int, high: int) -> tuple[Tensor, Tensor]:
    """Per output index i < ``high``, the quad q (a row or column of the edge-padded grid) and the
    blend weight f of the half-pixel source coordinate s = (i + 0.5)·(low/high) + 0.5 (the one-cell
    pad shifts it by 1), q = ⌊s⌋, f = s − q: (high,) int64 and (high,) float32, computed in float32
    in the order the ONNX graph computes them."""
    ratio = torch.tensor(float(low), dtype=torch.float32) / torch.tensor(float(high), dtype=torch.float32)
    position = (torch.arange(high, dtype=torch.float32) + 0.5) * ratio + 0.5
    quad = position.floor()
    return quad.long(), position - quad


def blend(a: Tensor, b: Tensor, weight: Tensor) -> Tensor:
    """a + (b − a)·weight: the linear blend in the ONNX graph's operation order."""
    return a + (b - a) * weight


def quad_restricted_max(scores: Tensor, size: tuple[int, int]) -> tuple[Tensor, Tensor]:
    """(B, N, h, w) candidate scores at the output stride -> (best (B, H, W) float, index (B, H, W)
    long into the N candidates) at ``size``: the bilinear (half-pixel) upsampling followed by argmax,
    restricted per quad.

    A pixel's bilinear score mixes the 4 cells of one quad of the edge-padded (h + 2, w + 2) grid.
    Per quad the slots are K = (argmax of each of the 4 cells) ∪ (top-3 by the cells' sum), 7
    candidates; the pixel's label is argmax_{k ∈ K} of their blended scores
    s_k = blend(blend(tl_k, tr_k, f_x), blend(bl_k, br_k, f_x), f_y), and ``best`` is that score,
    the exact bilinear score of the chosen candidate. Ties go to the first slot."""
    (h, w), (height, width) = scores.shape[-2:], size
    padded = torch.nn.functional.pad(scores, (1, 1, 1, 1), mode="replicate")
    corners = [padded[:, :, a:a + h + 1, b:b + w + 1] for a in (0, 1) for b in (0, 1)]  # tl, tr, bl, br
    total = (corners[0] + corners[1]) + (corners[2] + corners[3])
    by_mean = total.topk(min(QUAD_SLOTS_BY_MEAN, scores.shape[1]), dim=1).indices
    slots = torch.cat([*(c.argmax(dim=1, keepdim=True) for c in corners), by_mean], dim=1)  # (B, K, h + 1, w + 1)
    values = [c.gather(1, slots) for c in corners]
    qy, fy = source_quads(h, height)
    qx, fx = source_quads(w, width)
    top = blend(values[0][..., qx], values[1][..., qx], fx)  # (B, K, h + 1, W)
    bottom = blend(values[2][..., qx], values[3][..., qx], fx)
    blended = blend(top[:, :, qy], bottom[:, :, qy], fy[:, None])  # (B, K, H, W)
    best, slot = blended.max(dim=1, keepdim=True)
    index = slots[:, :, qy][:, :, :, qx].gather(1, slot)
    return best[:, 0], index[:, 0]


def decide_at(logits: Tensor, size: tuple[int, int], decode: Tensor, candidates: Tensor,
              rule: DecisionRule = DecisionRule.PATH_PRODUCT) -> tuple[Tensor, Tensor]:
    """The shipped decision: (predicted channel (B, H, W) long, its log-probability (B, H, W)) at
    ``size`` from logits at the output stride (``quad_restricted_max`` of the candidate scores)."""
    best, arg = quad_restricted_max(candidate_scores(logits, decode, rule), size)
    return candidates[arg], score_log_probability(best, rule)


def pseudo_labels(labels: Tensor, old_logits: Tensor, decode: Tensor, candidates: Tensor, threshold: float = 0.5,
                  rule: DecisionRule = DecisionRule.PATH_PRODUCT, log_thresholds: Tensor | None = None) -> Tensor:
    """Background pixels (label 0) take the old model's best class under ``rule`` when its
    probability exceeds ``threshold``, else 255 (ignored); other pixels keep their labels.

    path-product: Π σ(z_a) > τ; path-sum: σ(Σ z_a) > τ (the reference: τ = 0.5, a positive sum).
    ``log_thresholds`` ((C,) log τ_c per old channel, ``pseudo_thresholds``) replaces τ by the
    threshold of the predicted class."""
    predicted, log_prob = decide(old_logits, decode, candidates, rule)
    bound = math.log(threshold) if log_thresholds is None else log_thresholds.to(log_prob.dtype)[predicted]
    confident = log_prob > bound
    filled = torch.where(confident, predicted, torch.full_like(predicted, IGNORE_INDEX))
    return torch.where(labels == 0, filled, labels)
