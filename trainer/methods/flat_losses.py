"""Losses of flat (one channel per class) CISS baselines, shared by MiB, PLOP, AWT, DKD and MicroSeg.

Shapes: logits (B, C, H, W) at label resolution; labels (B, H, W) long, 255 = ignore. Channel 0 is
the background; the first ``num_old`` channels existed at the previous step.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor

from topics.label_specs import IGNORE_INDEX
from topics.trainer.model import NetOutput
from topics.trainer.reduction import global_mean, masked_mean


def cross_entropy(logits: Tensor, labels: Tensor, pixel_weight: Tensor | None = None) -> Tensor:
    """Softmax cross-entropy, mean over non-ignored pixels (optionally weighted per pixel)."""
    losses = F.cross_entropy(logits, labels, ignore_index=IGNORE_INDEX, reduction="none")
    if pixel_weight is not None:
        losses = losses * pixel_weight
    return global_mean(losses.sum(), (labels != IGNORE_INDEX).sum())


def unbiased_cross_entropy(logits: Tensor, labels: Tensor, num_old: int) -> Tensor:
    """MiB's UNCE: a background pixel is scored as background *or any old class*:
    −log Σ_{k < num_old} softmax_k; new-class pixels get the plain −log softmax_y."""
    log_all = torch.logsumexp(logits, dim=1)
    log_old = torch.logsumexp(logits[:, :num_old], dim=1)
    valid = labels != IGNORE_INDEX
    safe = torch.where(valid, labels, torch.zeros_like(labels))
    picked = logits.gather(1, safe[:, None])[:, 0]
    log_p = torch.where(safe == 0, log_old, picked) - log_all
    return masked_mean(-log_p, valid)


def unbiased_distillation(logits: Tensor, old_logits: Tensor, valid: Tensor) -> Tensor:
    """MiB's UNKD: the old background's probability is matched by background *or any new class*.

    L = −(1/|C_old|) Σ_{c < C_old} q_old(c) log q̃(c), q̃(0) = Σ_{k ∈ {0} ∪ new} softmax_k,
    q̃(c) = softmax_c for old foreground c; mean over ``valid`` pixels.
    """
    num_old = old_logits.shape[1]
    log_all = torch.logsumexp(logits, dim=1, keepdim=True)
    background = torch.logsumexp(torch.cat([logits[:, :1], logits[:, num_old:]], dim=1), dim=1, keepdim=True)
    log_tilde = torch.cat([background, logits[:, 1:num_old]], dim=1) - log_all
    targets = torch.softmax(old_logits, dim=1)
    per_pixel = -(targets * log_tilde).sum(dim=1) / num_old
    return masked_mean(per_pixel, valid)


def channel_bce(logits: Tensor, targets: Tensor, valid: Tensor) -> Tensor:
    """Σ over channels of the mean over valid pixels of the binary cross-entropy.

    logits, targets: (B, C, H, W), targets in [0, 1]; valid: (B, H, W) bool."""
    per_pixel = F.binary_cross_entropy_with_logits(logits, targets, reduction="none").sum(dim=1)
    return masked_mean(per_pixel, valid)


def flat_cross_entropy(out: NetOutput, labels: Tensor) -> Tensor:
    """Softmax cross-entropy over all channels of ``out`` at label size, mean over non-ignored
    pixels of the global batch (fine-tuning and flat joint training). labels: (B, H, W)."""
    logits = out.full_logits(labels.shape[-2:])
    total = F.cross_entropy(logits, labels, ignore_index=IGNORE_INDEX, reduction="sum")
    return global_mean(total, (labels != IGNORE_INDEX).sum())
