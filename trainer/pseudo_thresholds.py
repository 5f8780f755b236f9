"""Per-class pseudo-label thresholds: PLOP's per-class median (Douillard et al., CVPR 2021) applied
to TOPICS's hierarchical confidence, as an option beside the reference's fixed threshold.

The fixed rule keeps a background pixel's pseudo-label ĉ when p_ĉ > τ (τ = 0.5). A class the old
model predicts but is rarely sure of (on 10-1, car a few steps after it was learned) then loses
most of its pixels to "ignored" while the classes around it keep theirs. The class-median rule
lowers the threshold of such a class to the median confidence of the pixels the old model gives it:

    τ_c = min(τ, median{ p_c(x) : x background on the step's training images, ĉ(x) = c })

so every class keeps about the surer half of its predicted pixels or more, and a class the old
model is sure of (median ≥ τ) keeps exactly the fixed rule. A class never predicted keeps τ. p and ĉ come
from the same rule as the pseudo-labels (``decision.decide``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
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
def background_values_by_class(old_model: Any, data: Any, images: int, num_channels: int,
                               assign: Callable[[Tensor], tuple[Tensor, Tensor]]) -> list[Tensor]:
    """Per old channel c, the values v(x) of the background pixels x (label 0) that the old model
    assigns to c, over ``images`` evenly spaced items of ``data`` ((image (3, H, W), label (H, W))
    pairs): ``assign`` maps the old logits (1, C, H, W) to (channel (1, H, W) long, v (1, H, W)).
    An empty tensor for a channel never assigned; channels ≥ ``num_channels`` are left out. (What
    PLOP's and the class-median thresholds take the median of.)"""
    values: list[list[Tensor]] = [[] for _ in range(num_channels)]
    for index in evenly_spaced_indices(len(data), images):
        image, label = data[index]
        predicted, value = assign(old_model(image[None]).full_logits(label.shape))
        background = label == 0
        chosen, kept = predicted[0][background], value[0][background]
        for channel in (c for c in chosen.unique().tolist() if c < num_channels):
            values[channel].append(kept[chosen == channel])
    return [torch.cat(v) if v else torch.zeros(0) for v in values]


def class_median_log_thresholds(old_model: Any, data: Any, decode: Tensor, candidates: Tensor, rule: DecisionRule,
                                threshold: float, num_channels: int, images: int) -> Tensor:
    """(num_channels,) log τ_c over ``images`` evenly spaced items of ``data``, τ_c as in the module
    docstring (torch's median: the lower middle value)."""
    confidences = background_values_by_class(old_model, data, images, num_channels,
                                             lambda logits: decide(logits, decode, candidates, rule))
    cap = math.log(threshold)
    return torch.tensor([min(cap, float(v.median())) if len(v) else cap for v in confidences])
