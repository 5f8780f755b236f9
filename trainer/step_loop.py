"""A training run: the steps of its plan in order, each resumable, one checkpoint per step.

Finished steps are skipped; an interrupted step resumes from its last epoch checkpoint (see
``topics.trainer.run_folder``). Each step seeds its own random streams from the run's seed and
the step, so a resumed or partial run trains exactly what a straight one does.
"""

from __future__ import annotations

import copy
import logging
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import torch

from topics.data.augment import AugmentConfig
from topics.errors import CheckpointError, ConfigError
from topics.metrics import relative_degradation, step_metrics
from topics.trainer import distributed
from topics.trainer.checkpoint import Checkpoint
from topics.trainer.dataset import SegmentationSamples, focus_channels
from topics.trainer.engine import TrainSettings, TrainState, to_training_layout, train_step
from topics.trainer.evaluate import evaluate_confusion
from topics.trainer.methods import StepContext
from topics.trainer.model import SegmentationNet
from topics.trainer.plan import Progress, RunPlan, check_continues, no_progress, resolve_plan
from topics.trainer.run_config import RunConfig, with_resolved_precision
from topics.trainer.run_folder import check_run_dir, load_metrics, step_path, write_metrics

log = logging.getLogger(__name__)


def train_run(config: RunConfig, data: Path, out: Path, first: int = 0, last: int | None = None,
              progress: Progress = no_progress) -> dict:
    """Train the steps numbered ``first``..``last`` (inclusive, default: all) and return the metrics record."""
    distributed.init_distributed()
    config = with_resolved_precision(config)
    check_run_dir(out, config)
    plan = resolve_plan(config, data, out / "cache", progress)
    metrics = load_metrics(out)
    for index in _selected_steps(plan, first, last, out):
        space = plan.steps[index].space
        finished = step_path(out, space.step)
        if finished.is_file():
            checkpoint = Checkpoint.load(finished)
            check_continues(checkpoint, plan, finished)
            metrics["steps"][str(space.step)] = checkpoint.metrics
            log.info("step %d: already trained, skipped (%s)", space.step, finished)
            continue
        with _seeded(_step_seed(config, space.step)):
            metrics["steps"][str(space.step)] = _train_and_evaluate(plan, index, out, progress)
        write_metrics(out, metrics)
        distributed.barrier()
    _add_degradation(metrics)
    write_metrics(out, metrics)
    return metrics


def _selected_steps(plan: RunPlan, first: int, last: int | None, out: Path) -> list[int]:
    """Positions in ``plan.steps`` of the trained steps that stand for protocol steps ``first``..``last``
    (a trained step numbered t stands for the protocol steps after the previous trained one up to t:
    joint training's one step stands for them all)."""
    numbers = [s.space.step for s in plan.steps]
    last = numbers[-1] if last is None else last
    if not 0 <= first <= last <= numbers[-1]:
        raise ConfigError(f"--steps {first}:{last} is outside this protocol's steps 0:{numbers[-1]}")
    starts = [0] + [number + 1 for number in numbers[:-1]]
    selected = [i for i, (start, number) in enumerate(zip(starts, numbers)) if start <= last and first <= number]
    if selected[0] > 0:
        previous = step_path(out, numbers[selected[0] - 1])
        if not previous.is_file():
            raise CheckpointError(f"{previous}: step {numbers[selected[0]]} starts from the previous step's checkpoint, which is missing")
    return selected


def _step_seed(config: RunConfig, step: int) -> int:
    return config.seed * 1000 + step


@contextmanager
def _seeded(seed: int) -> Iterator[None]:
    """Torch's global random stream seeded with ``seed`` inside, and as it was outside: module
    constructors draw their initial weights from it; the caller's stream is left alone."""
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        yield


def _build_step_model(plan: RunPlan, index: int, out: Path, generator: torch.Generator) -> tuple[SegmentationNet, StepContext]:
    """The model of step ``index`` (grown from the previous step's checkpoint) and its context."""
    space = plan.steps[index].space
    if index == 0:
        return SegmentationNet(plan.config.model, space.num_classes), StepContext(space, None, None, generator)
    previous = plan.steps[index - 1].space
    path = step_path(out, previous.step)
    checkpoint = Checkpoint.load(path)
    check_continues(checkpoint, plan, path)
    old_model = checkpoint.build_model()
    old_model.eval().requires_grad_(False)
    model = copy.deepcopy(old_model).requires_grad_(True)
    ctx = StepContext(space, previous, old_model, generator)
    plan.method.init_new_classes(model, ctx)
    return model, ctx


def _checkpoint(plan: RunPlan, index: int, model: SegmentationNet, **state) -> Checkpoint:
    space = plan.steps[index].space
    return Checkpoint(step=space.step, config=plan.config, taxonomy=plan.taxonomy, protocol=plan.protocol,
                      classes=space.names, flat=space.flat, weights=model.state_dict(), **state)


def _train_and_evaluate(plan: RunPlan, index: int, out: Path, progress: Progress) -> dict:
    step = plan.steps[index]
    space, config = step.space, plan.config
    generator = torch.Generator().manual_seed(_step_seed(config, space.step))
    model, ctx = _build_step_model(plan, index, out, generator)
    data = step_dataset(plan, index)
    plan.method.prepare(model, ctx, data)
    resume = _resume_state(out, index, plan, model)  # after prepare: a resumed step keeps its trained weights
    settings = TrainSettings(step.epochs, config.schedule.batch_size, step.lr, config.optim.momentum,
                             config.optim.weight_decay, config.optim.poly_power, config.optim.grad_clip, config.seed,
                             config.schedule.loss_stride, config.schedule.precision)
    to_training_layout(model, ctx.old_model)
    wrapped = _wrap(model)
    started = time.perf_counter()

    def save_epoch(epoch: int, optimizer: dict, scheduler: dict) -> None:
        if distributed.is_main():
            _checkpoint(plan, index, model, complete=False, epoch=epoch, optimizer=optimizer,
                        scheduler=scheduler).save(step_path(out, space.step, partial=True))
        distributed.barrier()

    iterations = settings.epochs * max(1, len(data.samples) // settings.batch_size)
    with progress(f"step {space.step} ({len(data.samples)} images)", iterations) as bar:
        last = [0]

        def tick(done: int, total: int) -> None:
            bar.update(done - last[0])
            last[0] = done

        losses = train_step(model, wrapped, plan.method, ctx, data, settings, resume=resume, on_epoch_end=save_epoch, progress=tick)
    seconds = time.perf_counter() - started
    record = _evaluate_step(plan, model, ctx, progress)
    record.update({"train_images": len(data.samples), "train_seconds": seconds, "final_losses": losses,
                   "new_classes": [space.names[c] for c in space.new_classes]})
    if distributed.is_main():
        _checkpoint(plan, index, model, complete=True, epoch=settings.epochs, metrics=record).save(step_path(out, space.step))
        step_path(out, space.step, partial=True).unlink(missing_ok=True)
    distributed.barrier()
    return record


def step_dataset(plan: RunPlan, index: int) -> SegmentationSamples:
    """The augmented training samples of step ``index`` under that step's training mapping."""
    step, schedule = plan.steps[index], plan.config.schedule
    samples = [plan.train_samples[i] for i in step.images]
    return SegmentationSamples(samples, step.space.train_lut, augmentation=AugmentConfig(crop=schedule.crop, scale=schedule.scale),
                               focus=focus_channels(step.space.labelled), seed=plan.config.seed, step=step.space.step)


def _wrap(model: SegmentationNet) -> torch.nn.Module:
    if distributed.world_size() > 1:
        return torch.nn.parallel.DistributedDataParallel(model, find_unused_parameters=True)
    return model


def _resume_state(out: Path, index: int, plan: RunPlan, model: SegmentationNet) -> TrainState | None:
    space = plan.steps[index].space
    path = step_path(out, space.step, partial=True)
    if not path.is_file():
        return None
    try:
        checkpoint = Checkpoint.load(path)
        check_continues(checkpoint, plan, path)
        model.load_state_dict(checkpoint.weights)
    except CheckpointError as exc:
        log.warning("ignoring unusable epoch checkpoint (%s); the step restarts", exc)
        return None
    log.info("step %d: resuming after epoch %d from %s", space.step, checkpoint.epoch, path)
    return TrainState(checkpoint.epoch, checkpoint.optimizer, checkpoint.scheduler)


def _evaluate_step(plan: RunPlan, model: SegmentationNet, ctx: StepContext, progress: Progress) -> dict:
    record = {}
    for name, samples in (("val", plan.eval_samples), ("holdout", plan.holdout)):
        if not samples:
            continue
        with progress(f"evaluating {name}", len(samples)) as bar:
            confusion = evaluate_confusion(model, plan.method, ctx, samples, plan.config.schedule.eval_batch_size, bar.update)
        record[name] = step_metrics(confusion, ctx.step)
        record[name]["images"] = len(samples)
    return record


def _add_degradation(metrics: dict) -> None:
    """Relative base degradation of every step against the first step's base mIoU."""
    steps = sorted(metrics["steps"], key=int)
    if not steps:
        return
    for split in ("val", "holdout"):
        first = metrics["steps"][steps[0]].get(split, {}).get("miou_base")
        for key in steps:
            entry = metrics["steps"][key].get(split)
            if entry is not None:
                entry["relative_degradation"] = relative_degradation(first, entry["miou_base"])
