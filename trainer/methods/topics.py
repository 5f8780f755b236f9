"""TOPICS (Hindel, Cattaneo, Valada, RA-L 2025): hyperbolic hierarchical segmentation with
pseudo-labels, hyperplane-relation distillation (L_rel) and radius preservation (L_dist).

Step t loss: L_hier(new GT ∪ pseudo-labels) + w_rel·L_rel + w_dist·L_dist, with L_hier =
5·tree-min + 1·per-level CE. Pseudo-labels replace background pixels by the old model's best class
when its probability exceeds 0.5 (else the pixel is ignored); ``pseudo_threshold_rule =
"class-median"`` lowers a class's threshold to the median confidence of the pixels the old model
gives it (PLOP's per-class median, ``topics.trainer.pseudo_thresholds``; not in the paper).

``distillation_weight`` > 0 adds a term the paper does not have: on the pixels the step labels as
background, every old node's sigmoid is distilled from the old model, w · Σ_{c old} mean_bg
BCE(σ(z_c), σ(z_c^old)), so that the old nodes are constrained where no pseudo-label is confident
(0, the default, is the method as published; benchmarks/results/topics_options_demo.md measures it).

Where the paper's text and the reference code differ, both are options (``TopicsOptions``): the
decision and the pseudo-label rule (path product of sigmoids or path sum of logits, see
``topics.trainer.decision``), the tree-min ancestor set and the per-level CE normalisation (see
``topics.trainer.hierarchical_loss``); shared with ``joint`` through ``HierarchyRules``. The
defaults were measured on held-out training images (README, "The rules where the paper and its
code differ"): internal nodes have no tree-min terms of their own (``internal_node_weight = 0``;
1 is the paper's formula), the per-level CE reads the sigmoids of the descendant-max logits (the
reference code; the logits themselves, HSSN's CE, are an option), and the decision sums the logits
along the path (the reference code; the paper's text multiplies their sigmoids).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum
from typing import Any

import torch
import torch.nn.functional as F
from torch import Tensor

from topics.errors import ConfigError
from topics.protocol import ProtocolStep
from topics.trainer.ablation_losses import flat_bce, margin_loss, path_bce, path_cross_entropy
from topics.trainer.decision import DecisionRule, pseudo_labels
from topics.trainer.heads import HyperbolicHead, NewClassInit
from topics.trainer.hierarchy_rules import HierarchyRules
from topics.trainer.imprint import imprint_new_classes
from topics.trainer.methods.base import Method, StepContext
from topics.trainer.methods.flat_losses import channel_bce
from topics.trainer.model import NetOutput, SegmentationNet
from topics.trainer.pseudo_thresholds import PseudoThreshold, class_median_log_thresholds
from topics.trainer.radius_loss import radius_loss
from topics.trainer.relation_loss import offset_plane_distances, relation_loss, relation_positives


class HierarchicalLoss(str, Enum):
    TREE_MIN = "tree-min"  # TOPICS: 5·tree-min + 1·per-level CE
    TREE_MIN_MARGIN = "tree-min+margin"  # + HSSN's tree-triplet margin on the embedding
    PATH_BCE = "hierarchical-bce"  # BCE on path probabilities of the classes
    PATH_CE = "hierarchical-ce"  # softmax CE on path log-probabilities
    FLAT_BCE = "flat-bce"  # independent sigmoids over a flat class space (no taxonomy)


@dataclass(frozen=True, kw_only=True)
class TopicsOptions(HierarchyRules):
    relation_weight: float = 10.0
    relation_top_k: int = 3
    relation_tau: float = 0.07
    radius_weight: float = 0.01
    distillation_weight: float = 0.0  # not in the paper: old nodes' sigmoids kept on background pixels (0: as published)
    pseudo_labels: bool = True
    pseudo_threshold: float = 0.5
    pseudo_label_rule: DecisionRule = DecisionRule.PATH_PRODUCT
    pseudo_threshold_rule: PseudoThreshold = PseudoThreshold.FIXED  # class-median: PLOP's per-class median, capped at τ
    median_images: int = 128  # images of the step sampled for the class medians (PLOP's count)
    new_class_init: NewClassInit = NewClassInit.ORIGIN
    imprint_images: int = 64  # images sampled for new_class_init = "imprint"
    imprint_rest_quantile: float = 0.0  # the imprinted node starts negative on this share of other cells (0: the midpoint)
    hierarchical_loss: HierarchicalLoss = HierarchicalLoss.TREE_MIN
    margin_weight: float = 0.5

    def __post_init__(self) -> None:
        super().__post_init__()
        for name in ("relation_weight", "radius_weight", "distillation_weight"):
            if getattr(self, name) < 0:
                raise ConfigError(f"method_options.{name} must be >= 0, got {getattr(self, name)}")
        if not 0 < self.relation_tau <= 10:
            raise ConfigError(f"method_options.relation_tau must be in (0, 10], got {self.relation_tau}")
        if not 0 < self.pseudo_threshold < 1:
            raise ConfigError(f"method_options.pseudo_threshold must be in (0, 1), got {self.pseudo_threshold}")
        if not 0 <= self.imprint_rest_quantile < 1:
            raise ConfigError(f"method_options.imprint_rest_quantile must be in [0, 1), got {self.imprint_rest_quantile}")
        for name in ("imprint_images", "median_images"):
            if getattr(self, name) < 1:
                raise ConfigError(f"method_options.{name} must be >= 1, got {getattr(self, name)}")
        if self.relation_top_k < 1:
            raise ConfigError(f"method_options.relation_top_k must be >= 1, got {self.relation_top_k}")
        object.__setattr__(self, "new_class_init", NewClassInit(self.new_class_init))
        object.__setattr__(self, "hierarchical_loss", HierarchicalLoss(self.hierarchical_loss))
        object.__setattr__(self, "pseudo_label_rule", DecisionRule(self.pseudo_label_rule))
        object.__setattr__(self, "pseudo_threshold_rule", PseudoThreshold(self.pseudo_threshold_rule))


class Topics(Method):
    name = "topics"
    Options = TopicsOptions

    def class_spaces(self, steps: tuple[ProtocolStep, ...]) -> tuple[ProtocolStep, ...]:
        """The taxonomy's nodes, or for the flat-BCE ablation the labelled classes only (no taxonomy)."""
        if self.options.hierarchical_loss is HierarchicalLoss.FLAT_BCE:
            return tuple(step.flattened() for step in steps)
        return steps

    @property
    def decision_rule(self) -> DecisionRule:
        return self.options.decision

    def init_new_classes(self, model: SegmentationNet, ctx: StepContext) -> None:
        parents = [int(ctx.step.parent[c]) for c in ctx.step.new_classes]
        model.grow(parents, self.options.new_class_init, ctx.generator)

    def prepare(self, model: SegmentationNet, ctx: StepContext, data: Any) -> None:
        self.positives, self.log_thresholds = None, None
        if self.options.new_class_init is NewClassInit.IMPRINT and ctx.old_model is not None:
            imprint_new_classes(model, data, ctx.step.new_classes, self.options.imprint_images, self.options.imprint_rest_quantile)
        head = ctx.old_model.head if ctx.old_model is not None else None
        if isinstance(head, HyperbolicHead) and self.options.relation_weight > 0:
            with torch.no_grad():
                old = offset_plane_distances(head.offsets, head.normals, c=head.curvature)
            self.positives = relation_positives(old, self.options.relation_top_k)
        opts = self.options
        if ctx.old_model is not None and opts.pseudo_labels and opts.pseudo_threshold_rule is PseudoThreshold.CLASS_MEDIAN:
            self.log_thresholds = class_median_log_thresholds(ctx.old_model, data, ctx.old_decode, ctx.old_candidates,
                                                              opts.pseudo_label_rule, opts.pseudo_threshold,
                                                              ctx.previous.num_classes, opts.median_images)

    def loss(self, model: SegmentationNet, out: NetOutput, old_out: NetOutput | None, labels: Tensor,
             ctx: StepContext) -> dict[str, Tensor]:
        opts = self.options
        step_labels = labels  # before pseudo-labelling: its background (0) is what the distillation covers
        if old_out is not None and (opts.pseudo_labels or opts.distillation_weight > 0):
            with torch.no_grad():
                old_logits = old_out.full_logits(labels.shape[-2:])
                if opts.pseudo_labels:
                    labels = pseudo_labels(labels, old_logits, ctx.old_decode, ctx.old_candidates, opts.pseudo_threshold,
                                           opts.pseudo_label_rule, self.log_thresholds)
        logits = out.full_logits(labels.shape[-2:])
        terms = self._hierarchy_terms(out, logits, labels, ctx)
        if old_out is None:
            return terms
        num_old = ctx.step.num_old
        if opts.distillation_weight > 0:
            terms["distillation"] = opts.distillation_weight * channel_bce(logits[:, :num_old], torch.sigmoid(old_logits), step_labels == 0)
        if self.positives is not None:
            head = model.head
            current = offset_plane_distances(head.offsets[:num_old], head.normals[:num_old], c=head.curvature)
            terms["relation"] = opts.relation_weight * relation_loss(current, self.positives, opts.relation_tau)
        if opts.radius_weight > 0:
            new_r = model.head.radius(out.embedding)
            old_r = ctx.old_model.head.radius(old_out.embedding)
            terms["radius"] = opts.radius_weight * radius_loss(new_r, old_r, labels, num_old)
        return terms

    def _hierarchy_terms(self, out: NetOutput, logits: Tensor, labels: Tensor, ctx: StepContext) -> dict[str, Tensor]:
        opts, kind = self.options, self.options.hierarchical_loss
        if kind is HierarchicalLoss.PATH_BCE:
            return {"path_bce": path_bce(logits, labels, ctx.decode, ctx.candidates)}
        if kind is HierarchicalLoss.PATH_CE:
            return {"path_ce": path_cross_entropy(logits, labels, ctx.decode, ctx.candidates)}
        if kind is HierarchicalLoss.FLAT_BCE:
            return {"flat_bce": flat_bce(logits, labels)}
        terms = opts.loss_terms(logits, labels, ctx.hierarchy, base_step=ctx.old_model is None)
        if kind is HierarchicalLoss.TREE_MIN_MARGIN:
            small = F.interpolate(labels[:, None].float(), size=out.embedding.shape[-2:], mode="nearest")[:, 0].long()
            terms["margin"] = opts.margin_weight * margin_loss(out.embedding, small, torch.from_numpy(ctx.step.parent))
        return terms
