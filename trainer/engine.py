"""Training one incremental step: the epoch loop, batches, clipping, the poly schedule, epoch
checkpoints, and stopping on a non-finite loss.

Batches are drawn from a permutation seeded by (seed, step, epoch). Under DDP every process takes
its stride of each global batch, so N processes see exactly the global batch one process would.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

from topics.errors import CheckFailedError, ConfigError
from topics.trainer.dataset import SegmentationSamples
from topics.trainer.distributed import world_size
from topics.trainer.methods.base import Method, StepContext
from topics.trainer.model import SegmentationNet
from topics.trainer.optim import build_optimizer, poly_lambda
from topics.trainer.precision import Precision, autocast

log = logging.getLogger(__name__)


@dataclass
class TrainSettings:
    epochs: int
    batch_size: int
    lr: float
    momentum: float
    weight_decay: float
    poly_power: float
    grad_clip: float
    seed: int
    loss_stride: int = 1
    precision: Precision = Precision.FP32


@dataclass
class TrainState:
    """What an epoch checkpoint restores."""

    epoch: int  # epochs finished
    optimizer: dict
    scheduler: dict


def batch_indices(num_samples: int, batch_size: int, seed: int, step: int, epoch: int, rank: int, world: int) -> list[np.ndarray]:
    """This process's share of every global batch of one epoch (the last partial batch is dropped)."""
    order = np.random.default_rng((seed, step, epoch, 0xBA7C)).permutation(num_samples)
    iterations = max(1, num_samples // batch_size)
    return [order[i * batch_size : (i + 1) * batch_size][rank::world] for i in range(iterations)]


def to_training_layout(*models: nn.Module | None) -> None:
    """Channels-last weights: NHWC convolutions are about 20 % faster on CPUs (oneDNN).

    Call before wrapping in DistributedDataParallel: its gradient buckets follow the parameter
    layout at construction time.
    """
    for model in models:
        if model is not None:
            model.to(memory_format=torch.channels_last)


def train_step(model: SegmentationNet, wrapped: nn.Module, method: Method, ctx: StepContext, data: SegmentationSamples,
               settings: TrainSettings, *, resume: TrainState | None = None,
               on_epoch_end: Callable[[int, dict, dict], None] | None = None,
               progress: Callable[[int, int], None] | None = None) -> dict[str, float]:
    """Train ``model`` (``wrapped`` is the DDP wrapper or the model itself) for one step.

    ``on_epoch_end(epoch, optimizer_state, scheduler_state)`` is called after every epoch (to write
    the epoch checkpoint); ``progress(done, total)`` after every iteration. Returns the mean loss
    terms of the last epoch.
    """
    import torch.distributed as dist

    world = world_size()
    rank = dist.get_rank() if world > 1 else 0
    if settings.batch_size % world:
        raise ConfigError(f"batch size {settings.batch_size} must be divisible by the number of processes ({world})")
    per_epoch = max(1, len(data) // settings.batch_size)
    optimizer = build_optimizer(model, model.ball_parameters(), model.config.curvature, settings.lr, settings.momentum, settings.weight_decay)
    scheduler = torch.optim.lr_scheduler.LambdaLR(optimizer, poly_lambda(settings.epochs * per_epoch, settings.poly_power))
    start = 0
    if resume is not None:
        optimizer.load_state_dict(resume.optimizer)
        scheduler.load_state_dict(resume.scheduler)
        start = resume.epoch
    last_terms: dict[str, float] = {}
    for epoch in range(start, settings.epochs):
        data.set_epoch(epoch)
        method.train_mode(model)
        sums: dict[str, float] = {}
        batches = batch_indices(len(data), settings.batch_size, settings.seed, ctx.step.step, epoch, rank, world)
        for it, indices in enumerate(batches):
            terms = _iteration(model, wrapped, method, ctx, data, indices, optimizer, settings)
            _check_finite(terms, ctx.step.step, epoch, it)
            scheduler.step()
            for name, value in terms.items():
                sums[name] = sums.get(name, 0.0) + value
            if progress:
                progress(epoch * per_epoch + it + 1, settings.epochs * per_epoch)
        last_terms = {name: total / len(batches) for name, total in sums.items()}
        if on_epoch_end:
            on_epoch_end(epoch + 1, optimizer.state_dict(), scheduler.state_dict())
    return last_terms


def _iteration(model, wrapped, method, ctx, data, indices, optimizer, settings) -> dict[str, float]:
    images, labels = data.batch(indices)
    labels = labels[:, :: settings.loss_stride, :: settings.loss_stride]
    with autocast(settings.precision):
        net_out = wrapped(images)
    out = method.outputs(model, images, net_out)
    old_out = None
    if ctx.old_model is not None:
        with torch.no_grad():
            with autocast(settings.precision):
                old_net_out = ctx.old_model(images)
            old_out = method.outputs(ctx.old_model, images, old_net_out)
    terms = method.loss(model, out, old_out, labels, ctx)
    loss = sum(terms.values())
    optimizer.zero_grad(set_to_none=True)
    loss.backward()
    grad_norm = torch.nn.utils.clip_grad_norm_(model.parameters(), settings.grad_clip)
    values = {name: float(value.detach()) for name, value in terms.items()}
    values["grad_norm"] = float(grad_norm)
    if math.isfinite(values["grad_norm"]):
        optimizer.step()
    return values


def _check_finite(terms: dict[str, float], step: int, epoch: int, iteration: int) -> None:
    bad = {name: value for name, value in terms.items() if not math.isfinite(value)}
    if bad:
        name, value = next(iter(bad.items()))
        raise CheckFailedError(
            f"training diverged at step {step}, epoch {epoch + 1}, iteration {iteration + 1}: {name} = {value}; "
            f"stopped without saving this epoch (the last good checkpoint is kept); try a lower learning rate"
        )
