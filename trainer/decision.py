"""Turning logits into predictions: the log-space hierarchical decision and pseudo-labels.

score_v = Σ_{a ∈ A(v)} log σ(z_a) + Σ_{c ∈ children(v)} log σ(−z_c) over the step's candidates
(see ``ProtocolStep.decode_matrix``): the log-probability of the root-to-v path, times, for a
partly refined parent, the probability of none of its known children. log σ(z) = min(z, 0) −
log1p(exp(−|z|)) is finite for any z (torch's fused ``logsigmoid`` evaluates exactly this), and
log σ(−z) = log σ(z) − z; the sum is one matrix product, the same 1×1 convolution the ONNX
export uses.
"""

from __future__ import annotations

import torch
from torch import Tensor

from topics.datasets import IGNORE_INDEX


def stable_logsigmoid(z: Tensor) -> Tensor:
    """log σ(z) = min(z, 0) − log(1 + exp(−|z|)), elementwise, any shape."""
    return torch.nn.functional.logsigmoid(z)


def candidate_scores(logits: Tensor, decode: Tensor) -> Tensor:
    """(B, C, H, W) logits, (N, 2C) decode matrix -> (B, N, H, W) log-probabilities."""
    positive = stable_logsigmoid(logits)
    both = torch.cat([positive, positive - logits], dim=1)
    return torch.einsum("nc,bchw->bnhw", decode.to(logits.dtype), both)


def decide(logits: Tensor, decode: Tensor, candidates: Tensor) -> tuple[Tensor, Tensor]:
    """(predicted channel (B, H, W) long, its log-probability (B, H, W))."""
    scores = candidate_scores(logits, decode)
    best, arg = scores.max(dim=1)
    return candidates[arg], best


def pseudo_labels(labels: Tensor, old_logits: Tensor, decode: Tensor, candidates: Tensor, threshold: float = 0.5) -> Tensor:
    """Background pixels (label 0) take the old model's best class when its path probability
    exceeds ``threshold``, else 255 (ignored); other pixels keep their labels."""
    predicted, log_prob = decide(old_logits, decode, candidates)
    confident = log_prob > torch.log(torch.tensor(threshold, dtype=log_prob.dtype))
    filled = torch.where(confident, predicted, torch.full_like(predicted, IGNORE_INDEX))
    return torch.where(labels == 0, filled, labels)
