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
nodes enter a softmax cross-entropy against the label's ancestor at that level. ``LevelInput``
picks what s is: the sigmoid scores σ(M_v) ∈ [0, 1] (the reference code; a nearly flat softmax
that cannot go below log(1 + (K − 1)/e)), or the descendant-max logits M_v themselves (HSSN's
per-level CE, which the paper extends and whose text calls s logits), a softmax that can saturate,
so that siblings compete directly as in a flat softmax. ``LevelNormalisation`` picks the
mean's denominator: the pixels that reach the level (pixels without an ancestor there and ignored
pixels are left out), or all pixels, ignored ones included (the reference code).

Shapes: logits (B, C, H, W) at label resolution; labels (B, H, W) long channel ids, 255 = ignore.
Internally everything runs on (C, N) level-order row matrices (``topics.trainer.hierarchy``). A
pixel is positive exactly for the nodes on its label's path, so the minima are taken along that
path only, and the tree-min sum is Σ_v w_v·softplus(M_v) (every node negative) corrected on the
path: + Σ_{v ∈ A(y)} w_v·(softplus(−m_v) − softplus(M_v)). The per-level CE reads the target's
score on the same path.
"""

from __future__ import annotations

from enum import Enum

import torch
import torch.nn.functional as F
from torch import Tensor

from topics.label_specs import IGNORE_INDEX
from topics.trainer.hierarchy import Hierarchy, descendant_max, label_paths, level_rows, path_minimum, path_top_minimum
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


def _flat_labels(labels: Tensor) -> tuple[Tensor, Tensor]:
    """(N,) labels with ignored pixels mapped to channel 0, and the (N,) validity mask."""
    flat = labels.reshape(-1)
    valid = flat != IGNORE_INDEX
    return torch.where(valid, flat, torch.zeros_like(flat)), valid


class _Paths:
    """What both terms read for a batch: level-order logits z, descendant maxima M, and each
    pixel's label path (rows, real entries restricted to valid pixels)."""

    def __init__(self, logits: Tensor, labels: Tensor, h: Hierarchy) -> None:
        self.h = h
        self.z = level_rows(logits, h)
        self.flat, self.valid = _flat_labels(labels)
        self.high = descendant_max(self.z, h)
        self.rows, real = label_paths(self.flat, h)
        self.real = real & self.valid[None]

    def along_path(self, x: Tensor) -> Tensor:
        """(C, N) level-order rows -> (L, N) their values on each pixel's label path."""
        return x.gather(0, self.rows)


def _node_weights(h: Hierarchy, internal_weight: float, dtype: torch.dtype) -> Tensor:
    """(C,) per row: 1 / (nodes on its level), times ``internal_weight`` for nodes with children."""
    weights = 1.0 / h.level_sizes.to(dtype)
    return torch.where(h.is_internal, weights * internal_weight, weights) if internal_weight != 1.0 else weights


def _tree_min_sum(paths: _Paths, ancestors: AncestorSet, internal_weight: float) -> Tensor:
    """(N,) per-pixel tree-min loss Σ_v w_v·term_v: term_v = softplus(−min_A z) = −log σ(min_A z)
    for v ∈ A(label) and softplus(max_D z) = −log σ(−max_D z) for the other nodes."""
    on_path = paths.along_path(paths.z)
    low = path_top_minimum(on_path) if AncestorSet(ancestors) is AncestorSet.TOP_LEVEL else path_minimum(on_path)
    weights = _node_weights(paths.h, internal_weight, paths.z.dtype)
    # softplus returns x above the threshold; at 30 that is exact to 1e-13 and exp(30) is finite
    every_negative = weights @ F.softplus(paths.high, threshold=30.0)
    positive = F.softplus(-low, threshold=30.0) - F.softplus(paths.along_path(paths.high), threshold=30.0)
    return every_negative + (weights[paths.rows] * positive * paths.real).sum(0)


def tree_min_loss(logits: Tensor, labels: Tensor, h: Hierarchy, ancestors: AncestorSet = AncestorSet.ALL,
                  internal_weight: float = 1.0) -> Tensor:
    """Σ over levels of the mean tree-min term over valid pixels and the level's nodes."""
    paths = _Paths(logits, labels, h)
    return masked_mean(_tree_min_sum(paths, ancestors, internal_weight), paths.valid)


def _level_cross_entropy(paths: _Paths, normalisation: LevelNormalisation = LevelNormalisation.REACHED,
                         level_input: LevelInput = LevelInput.SIGMOID) -> Tensor:
    """Σ over levels of the softmax cross-entropy on s' = σ(max over descendants), or on the
    maxima themselves (``LevelInput.LOGITS``), against the label's ancestor on that level."""
    h = paths.h
    scores = paths.high if LevelInput(level_input) is LevelInput.LOGITS else torch.sigmoid(paths.high)
    target = paths.along_path(scores)  # row d: the score of the label's level-d ancestor
    every_pixel = LevelNormalisation(normalisation) is LevelNormalisation.ALL_PIXELS
    total = scores.new_zeros(())
    for d in range(h.num_levels):
        if h.level_starts[d + 1] - h.level_starts[d] < 2:
            continue  # a level with one node has nothing to discriminate
        keep = paths.real[d]
        loss = (torch.logsumexp(h.level(scores, d), dim=0) - target[d]) * keep
        count = torch.tensor(keep.numel(), device=keep.device) if every_pixel else keep.sum()
        total = total + global_mean(loss.sum(), count)
    return total


def level_cross_entropy(logits: Tensor, labels: Tensor, h: Hierarchy,
                        normalisation: LevelNormalisation = LevelNormalisation.REACHED,
                        level_input: LevelInput = LevelInput.SIGMOID) -> Tensor:
    return _level_cross_entropy(_Paths(logits, labels, h), normalisation, level_input)


def hierarchical_loss(logits: Tensor, labels: Tensor, h: Hierarchy, tree_min_weight: float = 5.0, ce_weight: float = 1.0,
                      ancestors: AncestorSet = AncestorSet.ALL,
                      normalisation: LevelNormalisation = LevelNormalisation.REACHED,
                      level_input: LevelInput = LevelInput.SIGMOID, internal_weight: float = 1.0) -> dict[str, Tensor]:
    """The two weighted terms of L_hier, by name (the descendant maxima and paths are shared)."""
    paths = _Paths(logits, labels, h)
    return {
        "tree_min": tree_min_weight * masked_mean(_tree_min_sum(paths, ancestors, internal_weight), paths.valid),
        "level_ce": ce_weight * _level_cross_entropy(paths, normalisation, level_input),
    }
