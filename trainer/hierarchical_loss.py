"""The TOPICS hierarchical loss: L_hier = α·L_TM + β·L_CE (α = 5, β = 1).

Tree-min (HSSN, extended to any depth). For a pixel with label y, node v is positive (l_v = 1)
when v ∈ A(y), the inclusive ancestors of the label. With sigmoid scores s = σ(z):

    L_TM = Σ_levels mean_{pixels, v ∈ level} [ −l_v log min_{u ∈ A(v)} s_u − (1 − l_v) log(1 − max_{u ∈ D(v)} s_u) ].

Because σ is monotone, min_A σ(z) = σ(min_A z) and 1 − max_D σ(z) = σ(−max_D z), so both terms are
exact, stable log-sigmoids of the min/max logits. ``AncestorSet`` picks the minimum's set: *all*
inclusive ancestors (the paper's formula) or {v, its top-level ancestor} (the reference code).
Level 1 (children of the root, the background among them) is a loss level too (the reference
skips it). ``internal_weight`` scales the terms of nodes that have children (1: the formula above;
at 0 only the leaves' terms remain, and internal nodes learn through the leaves' ancestor minima
and the per-level CE).

Per-level cross-entropy (TOPICS §III-C). For every level, s'_v = max_{u ∈ D(v)} s_u of the level's
nodes enter a softmax cross-entropy against the label's ancestor at that level. As in the
reference, the scores s' (in [0, 1]) are the softmax inputs by default; ``LevelInput.LOGITS`` feeds
the descendant-max logits M_v instead (HSSN's per-level CE), a softmax that can saturate, so that
siblings compete directly as in a flat softmax. ``LevelNormalisation`` picks the
mean's denominator: the pixels that reach the level (pixels without an ancestor there and ignored
pixels are left out), or all pixels, ignored ones included (the reference code).

Shapes: logits (B, C, H, W) at label resolution; labels (B, H, W) long channel ids, 255 = ignore.
Internally everything runs on (C, N) row matrices (``topics.trainer.hierarchy``).
"""

from __future__ import annotations

from enum import Enum

import torch
import torch.nn.functional as F
from torch import Tensor

from topics.datasets import IGNORE_INDEX
from topics.trainer.hierarchy import Hierarchy, ancestor_min, descendant_max, rows, top_ancestor_min
from topics.trainer.reduction import global_mean, masked_mean


class AncestorSet(str, Enum):
    ALL = "all"  # min over every inclusive ancestor (the paper's formula)
    TOP_LEVEL = "top-level"  # min(self, top-level ancestor) (the reference code)


class LevelNormalisation(str, Enum):
    REACHED = "reached"  # mean over the pixels whose label has an ancestor on the level
    ALL_PIXELS = "all-pixels"  # mean over all pixels, ignored ones included (the reference code)


class LevelInput(str, Enum):
    SIGMOID = "sigmoid"  # softmax over σ(M_v) ∈ [0, 1] (the reference code; nearly flat)
    LOGITS = "logits"  # softmax over M_v (HSSN)


def _ancestor_min(z: Tensor, h: Hierarchy, ancestors: AncestorSet) -> Tensor:
    return top_ancestor_min(z, h) if AncestorSet(ancestors) is AncestorSet.TOP_LEVEL else ancestor_min(z, h)


def _flat_labels(labels: Tensor) -> tuple[Tensor, Tensor]:
    """(N,) labels with ignored pixels mapped to channel 0, and the (N,) validity mask."""
    flat = labels.reshape(-1)
    valid = flat != IGNORE_INDEX
    return torch.where(valid, flat, torch.zeros_like(flat)), valid


def _tree_min_sum(low: Tensor, high: Tensor, labels: Tensor, valid: Tensor, h: Hierarchy, internal_weight: float = 1.0) -> Tensor:
    """(N,) per-pixel tree-min loss: Σ_v w_v·term_v with w_v = 1 / (nodes on v's level), times
    ``internal_weight`` for nodes that have children at this step (1: the paper's formula).

    term_v = −log σ(min_A z) = softplus(−min_A z) for positives and −log σ(−max_D z) =
    softplus(max_D z) for negatives: one softplus of a selected argument.
    """
    positive = h.is_label_ancestor.index_select(1, labels) & valid  # (C, N): v ∈ A(label)
    # softplus returns x above the threshold; at 30 that is exact to 1e-13 and exp(30) is finite
    term = F.softplus(torch.where(positive, -low, high), threshold=30.0)
    weights = 1.0 / h.level_sizes.to(term.dtype)
    if internal_weight != 1.0:
        weights = torch.where(h.is_internal, weights * internal_weight, weights)
    return weights @ term


def tree_min_loss(logits: Tensor, labels: Tensor, h: Hierarchy, ancestors: AncestorSet = AncestorSet.ALL,
                  internal_weight: float = 1.0) -> Tensor:
    """Σ over levels of the mean tree-min term over valid pixels and the level's nodes."""
    z = rows(logits)
    flat, valid = _flat_labels(labels)
    low, high = _ancestor_min(z, h, ancestors), descendant_max(z, h)
    return masked_mean(_tree_min_sum(low, high, flat, valid, h, internal_weight), valid)


def _level_cross_entropy(high: Tensor, labels: Tensor, valid: Tensor, h: Hierarchy,
                         normalisation: LevelNormalisation = LevelNormalisation.REACHED,
                         level_input: LevelInput = LevelInput.SIGMOID) -> Tensor:
    """Σ over levels of the softmax cross-entropy on s' = σ(max over descendants), or on the
    maxima themselves (``LevelInput.LOGITS``)."""
    total = high.new_zeros(())
    scores = high if LevelInput(level_input) is LevelInput.LOGITS else torch.sigmoid(high)
    every_pixel = LevelNormalisation(normalisation) is LevelNormalisation.ALL_PIXELS
    for d, level in enumerate(h.levels):
        if len(level) < 2:
            continue  # a level with one node has nothing to discriminate
        target = torch.where(valid, h.level_targets[d].index_select(0, labels), torch.full_like(labels, -1))
        log_p = torch.log_softmax(scores.index_select(0, level), dim=0)  # (n_d, N)
        keep = target >= 0
        picked = log_p.gather(0, target.clamp_min(0)[None])[0]
        count = torch.tensor(labels.numel(), device=labels.device) if every_pixel else keep.sum()
        total = total + global_mean(-(picked * keep).sum(), count)
    return total


def level_cross_entropy(logits: Tensor, labels: Tensor, h: Hierarchy,
                        normalisation: LevelNormalisation = LevelNormalisation.REACHED,
                        level_input: LevelInput = LevelInput.SIGMOID) -> Tensor:
    z = rows(logits)
    flat, valid = _flat_labels(labels)
    return _level_cross_entropy(descendant_max(z, h), flat, valid, h, normalisation, level_input)


def hierarchical_loss(logits: Tensor, labels: Tensor, h: Hierarchy, tree_min_weight: float = 5.0, ce_weight: float = 1.0,
                      ancestors: AncestorSet = AncestorSet.ALL,
                      normalisation: LevelNormalisation = LevelNormalisation.REACHED,
                      level_input: LevelInput = LevelInput.SIGMOID, internal_weight: float = 1.0) -> dict[str, Tensor]:
    """The two weighted terms of L_hier, by name (the descendant maxima are shared)."""
    z = rows(logits)
    flat, valid = _flat_labels(labels)
    high = descendant_max(z, h)
    low = _ancestor_min(z, h, ancestors)
    return {
        "tree_min": tree_min_weight * masked_mean(_tree_min_sum(low, high, flat, valid, h, internal_weight), valid),
        "level_ce": ce_weight * _level_cross_entropy(high, flat, valid, h, normalisation, level_input),
    }
