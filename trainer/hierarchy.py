"""The class hierarchy of one step as index tensors, and the extremes the hierarchical loss needs.

The loss works on ``(C, N)`` matrices — one row per node, one column per pixel — with the rows in
*level order* (the nodes of level 1 = children of the root first, then level 2, …), so that every
level is a contiguous block of rows and every gather copies whole rows.

- The maximum over inclusive descendants, M_v = max(z_v, max over children M_c), is one pass up
  the levels: per level, one ``scatter_reduce`` of the children's maxima into their parents' rows;
  its gradient is one pass down (``_DescendantMax``).
- The minimum over inclusive ancestors is only ever needed on the label's own path (the nodes a
  pixel is positive for), so it is a running minimum (``cummin``) along each pixel's path, which
  is one gather of depth ≤ L rows per pixel.

Both extremes pass their gradient to the single node that attains them; for the maximum, ties go
to the node itself, then to its first child in level order.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from torch import Tensor

from topics.protocol import ProtocolStep


@dataclass(frozen=True)
class Hierarchy:
    """Index tensors of a step's tree. Row r is the r-th node in level order; channel c is row
    ``row_of[c]``.

    ``order``: (C,) channel of each row; ``row_of``: (C,) row of each channel; ``level_starts``:
    the first row of each level and the row count, (L + 1) ints; ``paths``: (C, L) long, for each
    channel the rows of its inclusive ancestors from level 1 down, padded with its own row;
    ``depth``: (C,) long, the number of real entries of each path; ``parent_pos[d]``: for level
    d ≥ 1, (n_d,) long, each node's parent as a position in level d − 1; ``level_sizes``: (C,) float, per row the number of nodes on its level; ``is_internal``: (C,)
    bool, per row, the node has children at this step.
    """

    num_classes: int
    order: Tensor
    row_of: Tensor
    level_starts: tuple[int, ...]
    paths: Tensor
    depth: Tensor
    parent_pos: tuple[Tensor, ...]
    level_sizes: Tensor
    is_internal: Tensor

    @classmethod
    def from_parents(cls, parent: np.ndarray) -> Hierarchy:
        """Build from the parent channel of every channel (−1 under the root; parents come first)."""
        parent = np.asarray(parent, dtype=np.int64)
        num = len(parent)
        depth = np.zeros(num, dtype=np.int64)
        for c in range(num):
            if parent[c] >= 0:
                depth[c] = depth[parent[c]] + 1
        levels = [np.flatnonzero(depth == d) for d in range(depth.max() + 1)]
        order = np.concatenate(levels)
        row_of = np.empty(num, dtype=np.int64)
        row_of[order] = np.arange(num)
        starts = np.cumsum([0] + [len(level) for level in levels])
        num_levels = len(levels)
        paths = np.zeros((num, num_levels), dtype=np.int64)
        for c in range(num):
            chain = [c]
            while parent[chain[-1]] >= 0:
                chain.append(parent[chain[-1]])
            rows = [row_of[a] for a in reversed(chain)]
            paths[c] = rows + [row_of[c]] * (num_levels - len(rows))
        position = row_of - starts[depth]  # position of each channel inside its level
        parent_pos = tuple(torch.from_numpy(position[parent[level]]) for level in levels[1:])
        sizes = np.concatenate([np.full(len(level), float(len(level)), dtype=np.float32) for level in levels])
        internal = np.isin(order, parent)
        return cls(num, torch.from_numpy(order), torch.from_numpy(row_of), tuple(int(s) for s in starts),
                   torch.from_numpy(paths), torch.from_numpy(depth + 1), parent_pos, torch.from_numpy(sizes),
                   torch.from_numpy(internal))

    @classmethod
    def from_step(cls, step: ProtocolStep) -> Hierarchy:
        return cls.from_parents(step.parent)

    @property
    def num_levels(self) -> int:
        return len(self.level_starts) - 1

    def level(self, x: Tensor, d: int) -> Tensor:
        """The rows of level d (0 = level 1) of a level-order matrix, a view."""
        return x[self.level_starts[d] : self.level_starts[d + 1]]


def level_rows(z: Tensor, h: Hierarchy) -> Tensor:
    """(B, C, H, W) logits -> (C, B·H·W), one row per node in level order."""
    return z.transpose(0, 1).reshape(z.shape[1], -1).index_select(0, h.order)


def descendant_max(z: Tensor, h: Hierarchy) -> Tensor:
    """z: (C, N) in level order. (C, N) M_v = max over the inclusive descendants D(v) of z."""
    return _DescendantMax.apply(z, h)


def _parent_index(h: Hierarchy, d: int, width: int) -> Tensor:
    """(n_d, width) index of each level-d node's parent row in level d − 1 (for scatter/gather)."""
    return h.parent_pos[d - 1][:, None].expand(-1, width)


class _DescendantMax(torch.autograd.Function):
    """M_v = max(z_v, max_children M_c), bottom-up. Backward, top-down: the gradient reaching v
    goes to z_v if z_v = M_v, else to the first child c with M_c = M_v, and so on down."""

    @staticmethod
    def forward(ctx, z: Tensor, h: Hierarchy) -> Tensor:
        maxima = [h.level(z, h.num_levels - 1)]
        for d in range(h.num_levels - 2, -1, -1):
            below = maxima[0]
            maxima.insert(0, h.level(z, d).scatter_reduce(0, _parent_index(h, d + 1, z.shape[1]), below, "amax", include_self=True))
        high = torch.cat(maxima)
        ctx.h = h
        ctx.save_for_backward(z, high)
        return high

    @staticmethod
    def backward(ctx, grad: Tensor) -> tuple[Tensor, None]:
        h = ctx.h
        z, high = ctx.saved_tensors
        top = h.level_starts[1]
        parents = _parent_rows(h)  # (C − n_1,) the parent row of every row below level 1
        own = z == high
        # a child takes its parent's gradient when it holds the parent's maximum and the parent does not
        passes = (high[top:] == high.index_select(0, parents)) & ~own.index_select(0, parents)
        passes = _first_per_parent(passes, parents, high.shape[0])
        reaching = [h.level(grad, 0)]
        for d in range(1, h.num_levels):
            start, stop = h.level_starts[d] - top, h.level_starts[d + 1] - top
            inherited = reaching[-1].index_select(0, h.parent_pos[d - 1])
            reaching.append(h.level(grad, d) + torch.where(passes[start:stop], inherited, 0.0))
        return torch.where(own, torch.cat(reaching), 0.0), None


def _parent_rows(h: Hierarchy) -> Tensor:
    """(C − n_1,) long: for every row below level 1, in order, the row of its parent."""
    return torch.cat([pos + h.level_starts[d] for d, pos in enumerate(h.parent_pos)])


def _first_per_parent(passes: Tensor, parents: Tensor, rows: int) -> Tensor:
    """``passes`` (C − n_1, N) bool restricted to the first child in level order of each parent
    that holds its maximum; tied siblings are rare, so the exact tie-break runs only when one occurs."""
    counts = torch.zeros(rows, passes.shape[1], dtype=torch.int32).index_add_(0, parents, passes.to(torch.int32))
    if not bool((counts > 1).any()):
        return passes
    position = torch.arange(passes.shape[0])[:, None].expand_as(passes)
    index = parents[:, None].expand_as(passes)
    first = torch.full((rows, passes.shape[1]), passes.shape[0]).scatter_reduce(
        0, index, torch.where(passes, position, passes.shape[0]), "amin", include_self=True)
    return passes & (first.index_select(0, parents) == position)


def label_paths(labels: Tensor, h: Hierarchy) -> tuple[Tensor, Tensor]:
    """labels: (N,) channels. (L, N) rows of each pixel's label path (level 1 first, padded with
    the label's row) and the (L, N) bool mask of the real entries (the nodes of A(label))."""
    rows = h.paths.index_select(0, labels).T
    real = torch.arange(h.num_levels)[:, None] < h.depth.index_select(0, labels)[None]
    return rows, real


def path_minimum(on_path: Tensor) -> Tensor:
    """(L, N) z along each pixel's label path -> (L, N) min over the inclusive ancestors A(v) of
    each path node v: a running minimum from level 1 down."""
    return torch.cummin(on_path, dim=0).values


def path_top_minimum(on_path: Tensor) -> Tensor:
    """(L, N) z along each pixel's label path -> (L, N) min(z_v, z_top(v)) over each path node and
    its level-1 ancestor only (the reference code's ancestor set; intermediate ones skipped)."""
    return torch.minimum(on_path, on_path[:1])
