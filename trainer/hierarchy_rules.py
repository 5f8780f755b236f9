"""The hierarchical loss and decision settings that TOPICS and its joint upper bound share: the
loss weights and the rules where the paper's text and the reference code differ (see
``topics.trainer.hierarchical_loss`` and ``topics.trainer.decision``)."""

from __future__ import annotations

from dataclasses import dataclass

from torch import Tensor

from topics.errors import ConfigError
from topics.trainer.decision import DecisionRule
from topics.trainer.hierarchical_loss import AncestorSet, LevelInput, LevelNormalisation, hierarchical_loss
from topics.trainer.hierarchy import Hierarchy


@dataclass(frozen=True, kw_only=True)
class HierarchyRules:
    tree_min_weight: float = 5.0
    level_ce_weight: float = 1.0
    internal_node_weight: float = 0.0  # tree-min weight of nodes with children, relative to leaves (1: the paper)
    tree_min_ancestors: AncestorSet = AncestorSet.ALL
    level_ce_normalisation: LevelNormalisation = LevelNormalisation.REACHED
    level_ce_input: LevelInput = LevelInput.SIGMOID  # the reference; LOGITS is HSSN's per-level CE
    # the base step's (and joint's) per-level CE input, where every label is ground truth; None: level_ce_input
    level_ce_input_base: LevelInput | None = None
    decision: DecisionRule = DecisionRule.PATH_SUM  # the reference code's rule; path-product is the paper's text

    def __post_init__(self) -> None:
        for name in ("tree_min_weight", "level_ce_weight", "internal_node_weight"):
            if getattr(self, name) < 0:
                raise ConfigError(f"method_options.{name} must be >= 0, got {getattr(self, name)}")
        for name, kind in (("tree_min_ancestors", AncestorSet), ("level_ce_normalisation", LevelNormalisation),
                           ("level_ce_input", LevelInput), ("decision", DecisionRule)):
            object.__setattr__(self, name, kind(getattr(self, name)))
        if self.level_ce_input_base is not None:
            object.__setattr__(self, "level_ce_input_base", LevelInput(self.level_ce_input_base))

    def level_input(self, base_step: bool) -> LevelInput:
        """The per-level CE input of a step: ``level_ce_input_base`` (when set) on a step trained on
        ground truth only (no old model), else ``level_ce_input``."""
        return self.level_ce_input_base if base_step and self.level_ce_input_base is not None else self.level_ce_input

    def loss_terms(self, logits: Tensor, labels: Tensor, h: Hierarchy, base_step: bool) -> dict[str, Tensor]:
        """L_hier's weighted terms under these rules (``hierarchical_loss``); ``base_step``: a step
        without an old model, whose labels are all ground truth."""
        return hierarchical_loss(logits, labels, h, self.tree_min_weight, self.level_ce_weight, self.tree_min_ancestors,
                                 self.level_ce_normalisation, self.level_input(base_step), self.internal_node_weight)
