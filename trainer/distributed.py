"""Process-group set-up for ``torchrun --nproc_per_node=N`` on CPUs (gloo backend).

Only rank 0 writes files and logs; the other ranks compute. Without torchrun's environment
variables everything runs in one process and these helpers are no-ops.
"""

from __future__ import annotations

import os

import torch.distributed as dist


def init_distributed() -> None:
    """Join the process group torchrun describes (WORLD_SIZE > 1), with the gloo backend."""
    if int(os.environ.get("WORLD_SIZE", "1")) > 1 and not dist.is_initialized():
        dist.init_process_group(backend="gloo")


def rank() -> int:
    return dist.get_rank() if dist.is_initialized() else 0


def world_size() -> int:
    """Processes in the group (1 without torchrun)."""
    return dist.get_world_size() if dist.is_available() and dist.is_initialized() else 1


def threads_per_process(threads: int) -> int:
    """CPU threads of each process when ``threads`` are shared by torchrun's processes (known from
    its WORLD_SIZE before the group is joined)."""
    return max(1, threads // max(1, int(os.environ.get("WORLD_SIZE", "1"))))


def is_main() -> bool:
    return rank() == 0


def barrier() -> None:
    if dist.is_initialized():
        dist.barrier()


def shutdown() -> None:
    if dist.is_initialized():
        dist.destroy_process_group()
