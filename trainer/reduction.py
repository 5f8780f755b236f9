"""Means over valid pixels that stay exact under DistributedDataParallel.

DDP averages gradients over processes. A loss normalised by its *own* process's pixel count would
weight processes unequally when their counts differ; dividing the local sum by the global count
(times the world size, which DDP's averaging divides out) gives exactly the gradient of the
single-process mean over the global batch.
"""

from __future__ import annotations

import torch
import torch.distributed as dist
from torch import Tensor

from topics.trainer.distributed import world_size


def global_mean(total: Tensor, count: Tensor | float) -> Tensor:
    """``total / count`` with ``count`` summed over processes; a count of 0 gives 0."""
    count = torch.as_tensor(count, dtype=total.dtype).detach()
    world = world_size()
    if world > 1:
        count = count.clone()
        dist.all_reduce(count)
        return total * world / count.clamp_min(1.0)
    return total / count.clamp_min(1.0)


def masked_mean(values: Tensor, mask: Tensor) -> Tensor:
    """Mean of ``values`` where ``mask`` (same shape, bool) holds, over the global batch."""
    return global_mean((values * mask).sum(), mask.sum())
