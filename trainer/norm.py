"""Batch normalisation that also synchronises across processes on the CPU.

``torch.nn.SyncBatchNorm`` only runs on accelerators. Under DistributedDataParallel with gloo,
per-process statistics would make a 2-process run differ from a single-process run of the same
global batch, so training uses this layer: it behaves exactly like ``BatchNorm2d`` in a single
process and all-reduces the batch moments (differentiably) when a process group is active.
"""

from __future__ import annotations

import torch
import torch.distributed as dist
from torch import Tensor, nn

_GROUPS: dict[int, dist.ProcessGroup] = {}


def _norm_group() -> dist.ProcessGroup:
    """A process group of its own for the statistics: DDP's gradient all-reduces run concurrently
    with backward on the default group, and collectives on one group must come in the same order
    on every process."""
    key = id(dist.group.WORLD)
    if key not in _GROUPS:
        _GROUPS[key] = dist.new_group(backend="gloo")
    return _GROUPS[key]


class _AllReduceSum(torch.autograd.Function):
    """Sum over processes; the gradient of a sum is the sum of the gradients."""

    @staticmethod
    def forward(ctx, tensor: Tensor) -> Tensor:
        out = tensor.clone()
        dist.all_reduce(out, group=_norm_group())
        return out

    @staticmethod
    def backward(ctx, grad: Tensor) -> Tensor:
        out = grad.clone()
        dist.all_reduce(out, group=_norm_group())
        return out


class SyncBatchNorm2d(nn.BatchNorm2d):
    """BatchNorm2d whose training-time moments are taken over the global batch."""

    def forward(self, x: Tensor) -> Tensor:
        if not (self.training and dist.is_available() and dist.is_initialized() and dist.get_world_size() > 1):
            return super().forward(x)
        # two passes (mean, then squared deviations) keep float32 variances accurate; bf16
        # activations (bf16 training) are normalised in float32 and returned in bf16
        dtype, x = x.dtype, x.float()
        count = torch.tensor([x.shape[0] * x.shape[2] * x.shape[3]], dtype=x.dtype)
        sums = _AllReduceSum.apply(torch.cat([x.sum(dim=(0, 2, 3)), count]))
        total = sums[-1]
        mean = sums[:-1] / total
        centred = x - mean[None, :, None, None]
        var = _AllReduceSum.apply((centred * centred).sum(dim=(0, 2, 3))) / total
        with torch.no_grad():
            self.num_batches_tracked += 1
            unbiased = var * total / (total - 1).clamp_min(1.0)
            self.running_mean.mul_(1 - self.momentum).add_(self.momentum * mean.detach())
            self.running_var.mul_(1 - self.momentum).add_(self.momentum * unbiased.detach())
        inv = torch.rsqrt(var + self.eps)
        return (centred * (inv * self.weight)[None, :, None, None] + self.bias[None, :, None, None]).to(dtype)
