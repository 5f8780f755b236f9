"""Per-class pseudo-label thresholds: PLOP's per-class median (Douillard et al., CVPR 2021) applied
to TOPICS's hierarchical confidence, as an option beside the reference's fixed threshold.

The fixed rule keeps a background pixel's pseudo-label ĉ when p_ĉ > τ (τ = 0.5). A class the old
model knows but is rarely sure of (a rare class beside a frequent sibling) then loses most of its
pixels to "ignored" while its sibling keeps its own, and each step shifts it further towards the
sibling. The class-median rule lowers the threshold of such a class to the median confidence of
the pixels the old model gives it:

    τ_c = min(τ, median{ p_c(x) : x background on the step's training images, ĉ(x) = c })

so every class keeps about the surer half of its predicted pixels or more, and a class the old model is
sure of (median ≥ τ) keeps exactly the fixed rule. A class never predicted keeps τ. p and ĉ come
from the same rule as the pseudo-labels (``decision.decide``).
"""

from __future__ import annotations

import math
from enum import Enum
from typing import Any

import torch
from torch import Tensor

from topics.evenly_spaced import evenly_spaced_indices
from topics.trainer.decision import DecisionRule, decide


class PseudoThreshold(str, Enum):
    FIXED = "fixed"  # p > τ for every class (the reference)
    CLASS_MEDIAN = "class-median"  # p > min(τ, the class's median confidence) (PLOP's per-class median)


@torch.no_grad()
def class_median_log_thresholds(old_model: Any, data: Any, decode: Tensor, candidates: Tensor, rule: DecisionRule,
                                threshold: float, num_channels: int, images: int) -> Tensor:
    """(num_channels,) log τ_c over ``images`` evenly spaced items of ``data`` ((image (3, H, W),
    label (H, W)) pairs; background is label 0), τ_c as in the module docstring."""
    confidences: list[list[Tensor]] = [[] for _ in range(num_channels)]
    for index in evenly_spaced_indices(len(data), images):
        image, label = data[index]
        predicted, log_prob = decide(old_model(image[None]).full_logits(label.shape), decode, candidates, rule)
        background = label == 0
        chosen, values = predicted[0][background], log_prob[0][background]
        for channel in chosen.unique().tolist():
            confidences[channel].append(values[chosen == channel])
    cap = math.log(threshold)
    medians = [float(torch.cat(v).median()) if v else cap for v in confidences]
    return torch.tensor([min(cap, m) for m in medians])
