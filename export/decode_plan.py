"""The deployed decision of one step as constant tables, shared by the ONNX graph and its PyTorch
reference (so both compute the same thing, one with standard ONNX ops, one with torch ops).

For logits z (C channels) at the output stride:

- candidate scores S = Decode · [log σ(z); log σ(−z)]   (N candidates; see ProtocolStep.decode_matrix)
  under the path-product rule, or S = Decode[:, :C] · z, the path sums of logits, under path-sum
  (``topics.trainer.decision``)
- node path log-probabilities L = Path · log σ(z)        (C nodes; Path[v, a] = 1 when a ∈ A(v))
- per candidate c, K_c = #{a ∈ A(c) : L_a ≥ log τ} = OnPath · [L ≥ log τ], the number of qualifying
  nodes on its path; path probabilities never grow with depth, so those are the first K_c ones.

Then S is upsampled bilinearly and K by nearest neighbour to the input size; per pixel the label is
c* = argmax S over the pixel's quad slots (``topics.trainer.decision.quad_restricted_max``), the
confidence exp(S_c*) (σ(max S) under path-sum), and the hierarchy node anc_{K_c*}(c*) (−1 when even the
top-level node of the path is below τ): an uncertain leaf falls back to its deepest sure ancestor.
The hierarchy always uses the path products, the probabilities that decrease along a path.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from topics.protocol import ProtocolStep
from topics.trainer.decision import DecisionRule


@dataclass(frozen=True)
class DecodePlan:
    """decode (N, 2C), path (C, C) and on_path (N, C) 0/1 float32 (on_path[c, a] = 1 when a ∈ A(c));
    node_of (N, Dmax + 1) int64 with node_of[c, k] = the depth-k node of c's path, node_of[c, 0] = −1."""

    decode: np.ndarray
    path: np.ndarray
    on_path: np.ndarray
    node_of: np.ndarray
    max_depth: int
    threshold: float
    rule: DecisionRule = DecisionRule.PATH_PRODUCT

    @property
    def num_candidates(self) -> int:
        return self.decode.shape[0]

    @property
    def num_channels(self) -> int:
        return self.path.shape[0]


    @cached_property
    def levels(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """Per depth d = 1 … Dmax: the depth-d nodes (n_d,) int64 and each one's parent as an index
        into the depth-(d − 1) nodes (−1 at depth 1): the order in which path sums and products are
        built one level at a time, v's from its parent's."""
        depth = self.path.sum(axis=1).astype(np.int64)
        by_depth = [np.flatnonzero(depth == d) for d in range(1, self.max_depth + 1)]
        levels = []
        for d, nodes in enumerate(by_depth):
            if d == 0:
                levels.append((nodes, np.full(len(nodes), -1, np.int64)))
                continue
            above = {int(n): i for i, n in enumerate(by_depth[d - 1])}
            parents = [next(above[int(a)] for a in np.flatnonzero(self.path[v]) if int(a) in above) for v in nodes]
            levels.append((nodes, np.array(parents, np.int64)))
        return levels

    @cached_property
    def candidate_positions(self) -> np.ndarray:
        """(N,) int64: each candidate's node in the level order of ``levels`` (the depth-1 nodes,
        then the depth-2 nodes, …)."""
        order = np.concatenate([nodes for nodes, _ in self.levels])
        position = np.empty(self.num_channels, np.int64)
        position[order] = np.arange(len(order))
        depth = self.on_path.sum(axis=1).astype(np.int64)
        return position[self.node_of[np.arange(self.num_candidates), depth]]

    @property
    def path_sum_decode(self) -> np.ndarray:
        """(N, C): the candidates' ancestor rows, the path-sum rule's weights."""
        return np.ascontiguousarray(self.decode[:, : self.num_channels])


def plan_decode(step: ProtocolStep, threshold: float, rule: DecisionRule = DecisionRule.PATH_PRODUCT) -> DecodePlan:
    """The tables of ``step``'s decision under ``rule`` with hierarchy threshold ``threshold`` (0 < τ < 1)."""
    ancestors = step.ancestor_matrix
    depth = ancestors.sum(axis=1)
    max_depth = int(depth.max())
    node_of = np.full((len(step.candidates), max_depth + 1), -1, dtype=np.int64)
    for row, candidate in enumerate(step.candidates):
        chain = sorted(np.flatnonzero(ancestors[candidate]), key=lambda a: depth[a])
        node_of[row, 1 : len(chain) + 1] = chain
    return DecodePlan(
        decode=step.decode_matrix.astype(np.float32),
        path=ancestors.astype(np.float32),
        on_path=ancestors[list(step.candidates)].astype(np.float32),
        node_of=node_of,
        max_depth=max_depth,
        threshold=float(threshold),
        rule=DecisionRule(rule),
    )
