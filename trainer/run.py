"""A training run: the steps of a protocol in order, each resumable, one checkpoint per step.

``RUN/run.json`` records the configuration; a rerun with the same ``--out`` must use the same one.
Finished steps (``RUN/step{t}.pt``) are skipped; an interrupted step resumes from its last epoch
checkpoint (``RUN/step{t}.partial.pt``). ``RUN/metrics.json`` collects every step's metrics.
"""

from __future__ import annotations

import copy
import dataclasses
import json
import logging
import time
from collections.abc import Callable
from contextlib import AbstractContextManager, nullcontext
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from topics.config import config_from_dict, config_to_dict
from topics.data.augment import AugmentConfig
from topics.data.label_index import LabelIndex, build_label_index
from topics.data.layout import Sample, find_samples
from topics.errors import CheckpointError, ConfigError, DataError
from topics.files import atomic_write_text, remove_stale_temporaries
from topics.image_split import check_step_coverage, split_holdout, step_images
from topics.protocol import Protocol, ProtocolStep, load_protocol, plan_protocol
from topics.taxonomy import Taxonomy, load_taxonomy
from topics.trainer import distributed
from topics.trainer.checkpoint import load_checkpoint, save_checkpoint
from topics.trainer.config import ModelConfig, RunConfig
from topics.trainer.dataset import SegmentationSamples, focus_channels
from topics.trainer.engine import TrainSettings, TrainState, to_training_layout, train_step
from topics.trainer.evaluate import evaluate_confusion
from topics.trainer.methods import Method, StepContext, make_method
from topics.trainer.methods.joint import joint_epochs
from topics.metrics import relative_degradation, step_metrics
from topics.trainer.model import SegmentationNet
from topics.trainer.precision import Precision, resolve_precision

log = logging.getLogger(__name__)

Progress = Callable[[str, int], AbstractContextManager]
"""progress(description, total) -> a context manager with ``update(n)``."""


class _Silent:
    def update(self, n: int = 1) -> None:
        pass


def _no_progress(description: str, total: int) -> AbstractContextManager:
    return nullcontext(_Silent())


@dataclass
class RunPlan:
    """Everything a run derives before training: class spaces per step and image subsets."""

    config: RunConfig
    taxonomy: Taxonomy
    protocol: Protocol
    method: Method
    steps: tuple[ProtocolStep, ...]  # the method's class space per step (joint: one step)
    train_samples: list[Sample]
    subsets: list[np.ndarray]
    holdout: list[Sample]
    eval_samples: list[Sample]
    joint_epochs: int | None = None  # joint training: epochs that match the incremental run's iterations


def resolve_plan(config: RunConfig, data: Path, cache_dir: Path | None, progress: Progress = _no_progress) -> RunPlan:
    """Load taxonomy and protocol, index the data and cut the image subsets (DataError if unusable)."""
    taxonomy = load_taxonomy(config.taxonomy, config.dataset)
    protocol = load_protocol(config.protocol, config.dataset)
    method = make_method(config.method, config.options)
    steps = plan_protocol(protocol, taxonomy)
    if method.flat:
        steps = tuple(s.flattened() for s in steps)
    with progress("indexing train", 0) as bar:
        index = build_label_index(data, config.dataset, "train", cache_dir=cache_dir, on_progress=bar.update)
    pool, holdout = split_holdout(len(index), config.split_seed)
    subsets = step_images(protocol, steps, index.presence, pool, config.split_seed)
    joint = None
    if method.joint:
        schedule = config.schedule
        iterations = [schedule.epochs(s.step) * max(1, len(subset) // schedule.batch_size) for s, subset in zip(steps, subsets)]
        joint = joint_epochs(iterations, len(pool), schedule.batch_size)
        steps, subsets = (steps[-1].as_joint(),), [pool]
    check_step_coverage(steps, subsets, index.presence, str(data))
    eval_samples = _eval_samples(data, config.dataset, index, holdout)
    return RunPlan(config, taxonomy, protocol, method, steps, list(index.samples), subsets,
                   [index.samples[i] for i in holdout], eval_samples, joint)


def _eval_samples(data: Path, dataset: str, index: LabelIndex, holdout: np.ndarray) -> list[Sample]:
    """The dataset's val split (the paper's test set); the holdout when there is no val split."""
    try:
        return find_samples(data, dataset, "val")
    except DataError:
        log.warning("no val split in %s: evaluating on the held-out training images", data)
        return [index.samples[i] for i in holdout]


def with_resolved_precision(config: RunConfig) -> RunConfig:
    """``config`` with ``schedule.precision`` auto replaced by what this CPU runs best (logged)."""
    precision, why = resolve_precision(config.schedule.precision)
    if distributed.is_main():
        log.info("training precision: %s (%s)", precision.value, why)
    return dataclasses.replace(config, schedule=dataclasses.replace(config.schedule, precision=precision))


def check_run_dir(out: Path, config: RunConfig) -> None:
    """Create ``out`` with run.json, or verify that an existing run used the same configuration.

    The main process writes the record; every process passes one barrier and then checks it (a
    process returning early from a barrier the others wait at would hang a torchrun job)."""
    record = out / "run.json"
    mine = config.to_dict()
    if distributed.is_main():
        remove_stale_temporaries(out)  # left by a writer killed mid-write
        if not record.is_file():
            out.mkdir(parents=True, exist_ok=True)
            atomic_write_text(record, json.dumps(mine, indent=1))
    distributed.barrier()
    theirs = json.loads(record.read_text(encoding="utf-8"))
    theirs.get("schedule", {}).setdefault("precision", Precision.FP32.value)  # runs from before the setting
    diff = _first_difference(_result_settings(theirs), _result_settings(mine))
    if diff:
        raise ConfigError(f"{out} holds a run with another configuration ({diff}); resume with the same options or use a new --out")


RESULT_NEUTRAL = ("threads", "eval_batch_size")
"""Schedule settings that change how fast a run goes, not what it computes: a run resumes under others."""


def _result_settings(config: dict) -> dict:
    """``config`` without the ``RESULT_NEUTRAL`` schedule settings."""
    schedule = {k: v for k, v in config.get("schedule", {}).items() if k not in RESULT_NEUTRAL}
    return {**config, "schedule": schedule}


def _first_difference(a, b, path: str = "") -> str:
    if isinstance(a, dict) and isinstance(b, dict):
        for key in sorted(set(a) | set(b)):
            found = _first_difference(a.get(key), b.get(key), f"{path}.{key}" if path else key)
            if found:
                return found
        return ""
    return "" if a == b else f"{path}: {a!r} there, {b!r} here"


def step_path(out: Path, step: int, partial: bool = False) -> Path:
    return out / (f"step{step}.partial.pt" if partial else f"step{step}.pt")


def model_from_checkpoint(record: dict) -> SegmentationNet:
    """Rebuild the network a checkpoint describes and load its weights."""
    model_config = config_from_dict(ModelConfig, record["config"]["model"], "checkpoint config.model")
    model = SegmentationNet(model_config, len(record["classes"]))
    try:
        model.load_state_dict(record["model"])
    except RuntimeError as exc:
        raise CheckpointError(f"checkpoint weights do not fit its own architecture ({str(exc).splitlines()[0]})") from None
    return model


def check_fits(record: dict, plan: RunPlan, path: Path) -> None:
    """A checkpoint from another taxonomy, protocol, architecture or method cannot continue this run."""
    if Taxonomy.from_dict(record["taxonomy"]).fingerprint() != plan.taxonomy.fingerprint():
        raise CheckpointError(f"{path}: trained with taxonomy {record['taxonomy']['name']!r}, but this run uses {plan.taxonomy.name!r}")
    if record["protocol"] != plan.protocol.to_dict():
        raise CheckpointError(f"{path}: trained with protocol {record['protocol']['name']!r}, but this run uses {plan.protocol.name!r}")
    if record["config"]["model"] != config_to_dict(plan.config.model):
        diff = _first_difference(record["config"]["model"], config_to_dict(plan.config.model), "model")
        raise CheckpointError(f"{path}: architecture differs from this run ({diff})")
    if record["config"]["method"] != plan.config.method:
        raise CheckpointError(f"{path}: trained with method {record['config']['method']!r}, this run uses {plan.config.method!r}")


def _payload(plan: RunPlan, space: ProtocolStep, model: SegmentationNet, **extra) -> dict:
    return {
        "step": space.step,
        "config": plan.config.to_dict(),
        "taxonomy": plan.taxonomy.to_dict(),
        "protocol": plan.protocol.to_dict(),
        "classes": list(space.names),
        "flat": space.flat,
        "model": model.state_dict(),
        **extra,
    }


def _build_step_model(plan: RunPlan, index: int, out: Path, ctx_generator: torch.Generator) -> tuple[SegmentationNet, StepContext]:
    """The model of step ``index`` (grown from the previous checkpoint) and its context."""
    space = plan.steps[index]
    if index == 0 or plan.method.joint:
        model = SegmentationNet(plan.config.model, space.num_classes)
        return model, StepContext(space, None, None, ctx_generator)
    previous = plan.steps[index - 1]
    path = step_path(out, previous.step)
    record = load_checkpoint(path)
    check_fits(record, plan, path)
    old_model = model_from_checkpoint(record)
    old_model.eval().requires_grad_(False)
    model = copy.deepcopy(old_model).requires_grad_(True)
    ctx = StepContext(space, previous, old_model, ctx_generator)
    plan.method.init_new_classes(model, ctx)
    return model, ctx


def train_run(config: RunConfig, data: Path, out: Path, first: int = 0, last: int | None = None,
              progress: Progress = _no_progress) -> dict:
    """Train steps ``first``..``last`` (inclusive, default: all) and return the metrics record."""
    distributed.init_distributed()
    torch.set_num_threads(max(1, config.schedule.threads // max(1, distributed_world())))
    config = with_resolved_precision(config)
    check_run_dir(out, config)
    plan = resolve_plan(config, data, out / "cache", progress)
    indices = _step_range(plan, first, last, out)
    metrics = _load_metrics(out)
    for i in indices:
        space = plan.steps[i]
        if step_path(out, space.step).is_file():
            record = load_checkpoint(step_path(out, space.step))
            check_fits(record, plan, step_path(out, space.step))
            metrics["steps"][str(space.step)] = record["metrics"]
            log.info("step %d: already trained, skipped (%s)", space.step, step_path(out, space.step))
            continue
        metrics["steps"][str(space.step)] = _train_and_evaluate(plan, i, out, progress, metrics)
        if distributed.is_main():
            atomic_write_text(out / "metrics.json", json.dumps(metrics, indent=1))
        distributed.barrier()
    _add_degradation(metrics)
    if distributed.is_main():
        atomic_write_text(out / "metrics.json", json.dumps(metrics, indent=1))
    return metrics


def distributed_world() -> int:
    from topics.trainer.reduction import world_size

    return world_size()


def _step_range(plan: RunPlan, first: int, last: int | None, out: Path) -> list[int]:
    numbers = [s.step for s in plan.steps]
    last = numbers[-1] if last is None else last
    if plan.method.joint:
        return [0]
    if not 0 <= first <= last <= numbers[-1]:
        raise ConfigError(f"--steps {first}:{last} is outside this protocol's steps 0:{numbers[-1]}")
    if first > 0 and not step_path(out, first - 1).is_file():
        raise CheckpointError(f"{step_path(out, first - 1)}: step {first} starts from the previous step's checkpoint, which is missing")
    return list(range(first, last + 1))


def _load_metrics(out: Path) -> dict:
    path = out / "metrics.json"
    if path.is_file():
        return json.loads(path.read_text(encoding="utf-8"))
    return {"steps": {}}


def _train_and_evaluate(plan: RunPlan, index: int, out: Path, progress: Progress, metrics: dict) -> dict:
    space = plan.steps[index]
    config = plan.config
    generator = torch.Generator().manual_seed(config.seed * 1000 + space.step)
    torch.manual_seed(config.seed * 1000 + space.step)
    model, ctx = _build_step_model(plan, index, out, generator)
    resume = _resume_state(out, space, plan, model)
    data = step_dataset(plan, index)
    plan.method.prepare(model, ctx, data)
    samples = data.samples
    epochs = plan.joint_epochs if plan.joint_epochs is not None else config.schedule.epochs(space.step)
    settings = TrainSettings(epochs, config.schedule.batch_size,
                             config.optim.lr(space.step if not plan.method.joint else 0), config.optim.momentum,
                             config.optim.weight_decay, config.optim.poly_power, config.optim.grad_clip, config.seed,
                             config.schedule.loss_stride, config.schedule.precision)
    to_training_layout(model, ctx.old_model)
    wrapped = _wrap(model)
    started = time.perf_counter()

    def save_epoch(epoch: int, optimizer: dict, scheduler: dict) -> None:
        if distributed.is_main():
            save_checkpoint(step_path(out, space.step, partial=True),
                            _payload(plan, space, model, complete=False, epoch=epoch, optimizer=optimizer, scheduler=scheduler))
        distributed.barrier()

    with progress(f"step {space.step} ({len(samples)} images)", settings.epochs * max(1, len(samples) // settings.batch_size)) as bar:
        last = [0]

        def tick(done: int, total: int) -> None:
            bar.update(done - last[0])
            last[0] = done

        losses = train_step(model, wrapped, plan.method, ctx, data, settings, resume=resume, on_epoch_end=save_epoch, progress=tick)
    seconds = time.perf_counter() - started
    record = _evaluate_step(plan, model, ctx, progress)
    record.update({"train_images": len(samples), "train_seconds": seconds, "final_losses": losses,
                   "new_classes": [space.names[c] for c in space.new_classes]})
    if distributed.is_main():
        save_checkpoint(step_path(out, space.step), _payload(plan, space, model, complete=True, epoch=settings.epochs, metrics=record))
        step_path(out, space.step, partial=True).unlink(missing_ok=True)
    distributed.barrier()
    return record


def step_dataset(plan: RunPlan, index: int) -> SegmentationSamples:
    """The augmented training samples of step ``index`` under that step's training mapping."""
    space = plan.steps[index]
    schedule = plan.config.schedule
    samples = [plan.train_samples[i] for i in plan.subsets[index]]
    return SegmentationSamples(samples, space.train_lut, augmentation=AugmentConfig(crop=schedule.crop, scale=schedule.scale),
                               focus=focus_channels(space.labelled), seed=plan.config.seed, step=space.step)


def _wrap(model: SegmentationNet) -> torch.nn.Module:
    if distributed_world() > 1:
        return torch.nn.parallel.DistributedDataParallel(model, find_unused_parameters=True)
    return model


def _resume_state(out: Path, space: ProtocolStep, plan: RunPlan, model: SegmentationNet) -> TrainState | None:
    path = step_path(out, space.step, partial=True)
    if not path.is_file():
        return None
    try:
        record = load_checkpoint(path)
        check_fits(record, plan, path)
        model.load_state_dict(record["model"])
    except CheckpointError as exc:
        log.warning("ignoring unusable epoch checkpoint (%s); the step restarts", exc)
        return None
    log.info("step %d: resuming after epoch %d from %s", space.step, record["epoch"], path)
    return TrainState(record["epoch"], record["optimizer"], record["scheduler"])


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


def step_from_checkpoint(record: dict) -> tuple[ProtocolStep, Method, RunConfig]:
    """The class space, method and config a checkpoint was trained with."""
    config = RunConfig.from_dict(record["config"], "checkpoint config")
    taxonomy = Taxonomy.from_dict(record["taxonomy"], "checkpoint taxonomy")
    protocol = Protocol.from_dict(record["protocol"], "checkpoint protocol")
    method = make_method(config.method, config.options)
    step = plan_protocol(protocol, taxonomy)[record["step"]]
    space = step.flattened() if record["flat"] else step
    if method.joint:
        space = space.as_joint()
    if list(space.names) != list(record["classes"]):
        raise CheckpointError("checkpoint classes do not match its own taxonomy and protocol")
    return space, method, config


def evaluate_checkpoint(path: Path, data: Path, split: str = "val", progress: Progress = _no_progress) -> dict:
    """Metrics of a checkpoint on a split of ``data`` (the step's evaluation mapping)."""
    record = load_checkpoint(path)
    space, method, config = step_from_checkpoint(record)
    model = model_from_checkpoint(record)
    torch.set_num_threads(config.schedule.threads)
    samples = find_samples(data, config.dataset, split)
    ctx = StepContext(space, None, None, torch.Generator())
    with progress(f"evaluating {split}", len(samples)) as bar:
        confusion = evaluate_confusion(model, method, ctx, samples, config.schedule.eval_batch_size, bar.update)
    metrics = step_metrics(confusion, space)
    metrics["images"] = len(samples)
    return {"checkpoint": str(path), "step": space.step, "split": split, **metrics}
