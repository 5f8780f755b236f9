"""The class hierarchy of one step as index tensors, and the min/max recursions over it.

Channels are grouped by depth (level 1 = children of the root). For every level below the first,
``parent_pos[d]`` holds the position of each node's parent inside level d−1, which turns

- the minimum over inclusive ancestors, m_v = min(z_v, m_parent(v)), into one pass down, and
- the maximum over inclusive descendants, M_v = max(z_v, max over children M_c), into one pass up,

a few row gathers per level instead of a (C × C) mask over every pixel. The recursions run without
autograd and return, per channel and pixel, *which* channel attains the extreme; the values are
then one differentiable gather, whose backward is a single scatter (the gradient of a min or max
goes to its arg, as for torch.amin). They work on ``(C, N)`` matrices — one row per channel, one
column per pixel — so that every gather copies contiguous rows.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from torch import Tensor

from topics.protocol import ProtocolStep


@dataclass(frozen=True)
class Hierarchy:
    """Index tensors of a step's tree, in channel numbering.

    ``levels[d]``: channels at depth d+1; ``parent_pos[d]``: each level-d node's parent as a position
    in level d−1 (None for level 1); ``children_pad[d]``: (n_d, k) positions of each node's children
    in level d+1, padded with n_{d+1}; ``inverse``: channel -> row in the level-by-level order;
    ``is_label_ancestor``: (C, C) bool, [v, c] when v ∈ A(c); ``level_targets[d]``: (C,) long, for a
    label channel the position of its level-d ancestor in ``levels[d]``, or −1;
    ``level_sizes``: (C,) float, the number of nodes on each channel's level; ``top_ancestor``:
    (C,) long, each channel's level-1 ancestor (itself on level 1); ``is_internal``: (C,) bool,
    the channel has children at this step.
    """

    num_classes: int
    levels: tuple[Tensor, ...]
    parent_pos: tuple[Tensor | None, ...]
    children_pad: tuple[Tensor | None, ...]
    inverse: Tensor
    is_label_ancestor: Tensor
    level_targets: tuple[Tensor, ...]
    level_sizes: Tensor
    top_ancestor: Tensor
    is_internal: Tensor

    @classmethod
    def from_parents(cls, parent: np.ndarray) -> Hierarchy:
        """Build from the parent channel of every channel (−1 under the root; parents come first)."""
        parent = np.asarray(parent, dtype=np.int64)
        num = len(parent)
        depth = np.zeros(num, dtype=np.int64)
        ancestors = np.eye(num, dtype=bool)  # [c, a]: a ∈ A(c)
        for c in range(num):
            if parent[c] >= 0:
                depth[c] = depth[parent[c]] + 1
                ancestors[c] |= ancestors[parent[c]]
        levels = [np.flatnonzero(depth == d) for d in range(depth.max() + 1)]
        position = np.zeros(num, dtype=np.int64)
        sizes = np.zeros(num, dtype=np.float32)
        for level in levels:
            position[level] = np.arange(len(level))
            sizes[level] = len(level)
        parent_pos = [None] + [torch.from_numpy(position[parent[level]]) for level in levels[1:]]
        children_pad: list[Tensor | None] = [None] * len(levels)
        for d in range(len(levels) - 1):
            kids = [np.flatnonzero(position[parent[levels[d + 1]]] == i) for i in range(len(levels[d]))]
            width = max(len(k) for k in kids)
            # pad with the position one past the level's end: a row of -inf is appended at use
            children_pad[d] = torch.tensor([list(k) + [len(levels[d + 1])] * (width - len(k)) for k in kids], dtype=torch.long)
        level_targets = []
        for level in levels:
            on_level = ancestors[:, level]
            target = np.where(on_level.any(axis=1), position[level][on_level.argmax(axis=1)], -1)
            level_targets.append(torch.from_numpy(target.astype(np.int64)))
        inverse = np.empty(num, dtype=np.int64)
        inverse[np.concatenate(levels)] = np.arange(num)
        top = np.array([np.flatnonzero(ancestors[c] & (depth == 0))[0] for c in range(num)], dtype=np.int64)
        return cls(num, tuple(torch.from_numpy(level) for level in levels), tuple(parent_pos), tuple(children_pad),
                   torch.from_numpy(inverse), torch.from_numpy(ancestors.T.copy()), tuple(level_targets), torch.from_numpy(sizes),
                   torch.from_numpy(top), torch.from_numpy(np.isin(np.arange(num), parent)))

    @classmethod
    def from_step(cls, step: ProtocolStep) -> Hierarchy:
        return cls.from_parents(step.parent)


def rows(z: Tensor) -> Tensor:
    """(B, C, H, W) -> (C, B·H·W): one row per channel."""
    return z.transpose(0, 1).reshape(z.shape[1], -1)


@torch.no_grad()
def ancestor_argmin(z: Tensor, h: Hierarchy) -> Tensor:
    """z: (C, N). (C, N) long: for every channel v, the channel u ∈ A(v) with the smallest z_u."""
    values, index = [], []
    for d, level in enumerate(h.levels):
        own = z.index_select(0, level)
        own_index = level[:, None].expand_as(own)
        if d == 0:
            values.append(own)
            index.append(own_index)
            continue
        up_value = values[d - 1].index_select(0, h.parent_pos[d])
        up_index = index[d - 1].index_select(0, h.parent_pos[d])
        keep = own <= up_value
        values.append(torch.where(keep, own, up_value))
        index.append(torch.where(keep, own_index, up_index))
    return torch.cat(index).index_select(0, h.inverse)


@torch.no_grad()
def descendant_argmax(z: Tensor, h: Hierarchy) -> Tensor:
    """z: (C, N). (C, N) long: for every channel v, the channel u ∈ D(v) with the largest z_u."""
    last = h.levels[-1]
    values = [z.index_select(0, last)]
    index = [last[:, None].expand_as(values[0])]
    for d in range(len(h.levels) - 2, -1, -1):
        level = h.levels[d]
        value = z.index_select(0, level)
        best = level[:, None].expand_as(value).clone()
        below_value = torch.cat([values[0], values[0].new_full((1, value.shape[1]), float("-inf"))])
        below_index = torch.cat([index[0], index[0].new_zeros((1, value.shape[1]))])
        for column in h.children_pad[d].T:
            candidate = below_value.index_select(0, column)
            better = candidate > value
            value = torch.where(better, candidate, value)
            best = torch.where(better, below_index.index_select(0, column), best)
        values.insert(0, value)
        index.insert(0, best)
    return torch.cat(index).index_select(0, h.inverse)


def ancestor_min(z: Tensor, h: Hierarchy) -> Tensor:
    """z: (C, N). (C, N) m_v = min over A(v) of z; the gradient goes to the minimising ancestor."""
    return z.gather(0, ancestor_argmin(z, h))


def top_ancestor_min(z: Tensor, h: Hierarchy) -> Tensor:
    """z: (C, N). (C, N) min(z_v, z_top(v)) over v and its level-1 ancestor only: the reference
    code's ancestor set (intermediate ancestors are skipped); the gradient goes to the smaller."""
    own = torch.arange(h.num_classes)[:, None]
    top = h.top_ancestor[:, None]
    with torch.no_grad():
        index = torch.where(z <= z.index_select(0, h.top_ancestor), own, top)
    return z.gather(0, index)


def descendant_max(z: Tensor, h: Hierarchy) -> Tensor:
    """z: (C, N). (C, N) M_v = max over D(v) of z; the gradient goes to the maximising descendant."""
    return z.gather(0, descendant_argmax(z, h))
