"""Evaluation of a model on full images: predictions at label resolution, a confusion matrix over
the step's channels, and the step's metrics. Under DDP each process scores a shard and the
confusion matrices are summed."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
import torch
import torch.distributed as dist

from topics.data.layout import find_samples
from topics.data.samples import Sample
from topics.metrics import confusion_matrix, step_metrics
from topics.trainer.checkpoint import Checkpoint
from topics.trainer.dataset import SegmentationSamples
from topics.trainer.distributed import world_size
from topics.trainer.methods.base import Method, StepContext
from topics.trainer.model import SegmentationNet
from topics.trainer.plan import Progress, no_progress


@torch.no_grad()
def predict(model: SegmentationNet, method: Method, ctx: StepContext, images: torch.Tensor) -> torch.Tensor:
    """(B, 3, H, W) normalised images -> (B, H, W) predicted channels."""
    out = method.outputs(model, images, model(images))
    return method.decide(out.logits, images.shape[-2:], ctx)


@torch.no_grad()
def evaluate_confusion(model: SegmentationNet, method: Method, ctx: StepContext, samples: Sequence[Sample],
                       batch_size: int = 4, progress: Callable[[int], None] | None = None) -> np.ndarray:
    """(C, C) confusion matrix of ``model`` on ``samples`` under the step's evaluation mapping."""
    model.eval()
    world = world_size()
    rank = dist.get_rank() if world > 1 else 0
    shard = list(samples)[rank::world]
    data = SegmentationSamples(shard, ctx.step.eval_lut, cache=False)
    confusion = np.zeros((ctx.step.num_classes, ctx.step.num_classes), dtype=np.int64)
    for batch in _same_size_batches(data, batch_size):
        images = torch.stack([image for image, _ in batch])
        labels = torch.stack([label for _, label in batch])
        predictions = predict(model, method, ctx, images)
        confusion += confusion_matrix(labels.numpy(), predictions.numpy(), ctx.step.num_classes)
        if progress:
            progress(len(batch))
    if world > 1:
        total = torch.from_numpy(confusion)
        dist.all_reduce(total)
        confusion = total.numpy()
    return confusion


def _same_size_batches(data: SegmentationSamples, batch_size: int):
    """Consecutive samples of one image size, at most ``batch_size`` at a time."""
    batch: list = []
    for index in range(len(data)):
        item = data[index]
        if batch and (len(batch) == batch_size or batch[0][0].shape != item[0].shape):
            yield batch
            batch = []
        batch.append(item)
    if batch:
        yield batch


def evaluate_checkpoint(path: Path, data: Path, split: str = "val", progress: Progress = no_progress) -> dict:
    """Metrics of a checkpoint on a split of ``data`` (the step's evaluation mapping)."""
    checkpoint = Checkpoint.load(path)
    space, method = checkpoint.class_space(), checkpoint.method()
    model = checkpoint.build_model()
    samples = find_samples(data, checkpoint.config.dataset, split)
    ctx = StepContext(space, None, None, torch.Generator())
    batch = checkpoint.config.schedule.eval_batch_size
    with progress(f"evaluating {split}", len(samples)) as bar:
        confusion = evaluate_confusion(model, method, ctx, samples, batch, bar.update)
    metrics = step_metrics(confusion, space)
    metrics["images"] = len(samples)
    return {"checkpoint": str(path), "step": space.step, "split": split, **metrics}
