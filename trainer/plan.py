"""A run's plan: what it derives before training — taxonomy, protocol, method, the steps the method
trains (class space, images, epochs, learning rate) and the images it evaluates on."""

from __future__ import annotations

import logging
from collections.abc import Callable
from contextlib import AbstractContextManager, nullcontext
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from topics.data.label_index import LabelIndex, build_label_index
from topics.data.layout import find_samples
from topics.data.samples import Sample
from topics.errors import CheckpointError, DataError
from topics.image_split import check_step_coverage, split_holdout, step_images
from topics.protocol import Protocol, ProtocolStep, load_protocol, plan_protocol
from topics.taxonomy import Taxonomy, load_taxonomy
from topics.trainer.checkpoint import Checkpoint
from topics.trainer.methods import Method, TrainingStep, make_method
from topics.trainer.run_config import RunConfig
from topics.trainer.run_folder import first_difference

log = logging.getLogger(__name__)

Progress = Callable[[str, int], AbstractContextManager]
"""progress(description, total) -> a context manager with ``update(n)``."""


class _Silent:
    def update(self, n: int = 1) -> None:
        pass


def no_progress(description: str, total: int) -> AbstractContextManager:
    return nullcontext(_Silent())


@dataclass
class RunPlan:
    """Everything a run derives before training."""

    config: RunConfig
    taxonomy: Taxonomy
    protocol: Protocol
    method: Method
    steps: tuple[TrainingStep, ...]  # what the method trains, in order (joint: one step)
    train_samples: list[Sample]
    holdout: list[Sample]
    eval_samples: list[Sample]

    @property
    def spaces(self) -> tuple[ProtocolStep, ...]:
        """The class space of every trained step."""
        return tuple(step.space for step in self.steps)


def resolve_plan(config: RunConfig, data: Path, cache_dir: Path | None, progress: Progress = no_progress) -> RunPlan:
    """Load taxonomy and protocol, index the data and cut the image subsets (DataError if unusable)."""
    taxonomy = load_taxonomy(config.taxonomy, config.dataset)
    protocol = load_protocol(config.protocol, config.dataset)
    method = make_method(config.method, config.options)
    protocol_steps = plan_protocol(protocol, taxonomy)
    with progress("indexing train", 0) as bar:
        index = build_label_index(data, config.dataset, "train", cache_dir=cache_dir, on_progress=bar.update)
    pool, holdout = split_holdout(len(index), config.split_seed)
    subsets = step_images(protocol, protocol_steps, index.presence, pool, config.split_seed)
    steps = method.training_steps(protocol_steps, subsets, pool, config.schedule, config.optim)
    check_step_coverage(tuple(s.space for s in steps), [s.images for s in steps], index.presence, str(data))
    eval_samples = _eval_samples(data, config.dataset, index, holdout)
    return RunPlan(config, taxonomy, protocol, method, steps, list(index.samples), [index.samples[i] for i in holdout], eval_samples)


def _eval_samples(data: Path, dataset: str, index: LabelIndex, holdout: np.ndarray) -> list[Sample]:
    """The dataset's val split (the paper's test set); the holdout when there is no val split."""
    try:
        return find_samples(data, dataset, "val")
    except DataError:
        log.warning("no val split in %s: evaluating on the held-out training images", data)
        return [index.samples[i] for i in holdout]


def check_continues(checkpoint: Checkpoint, plan: RunPlan, path: Path) -> None:
    """A checkpoint from another taxonomy, protocol, architecture or method cannot continue this run."""
    if checkpoint.taxonomy.fingerprint() != plan.taxonomy.fingerprint():
        raise CheckpointError(f"{path}: trained with taxonomy {checkpoint.taxonomy.name!r}, but this run uses {plan.taxonomy.name!r}")
    if checkpoint.protocol.to_dict() != plan.protocol.to_dict():
        raise CheckpointError(f"{path}: trained with protocol {checkpoint.protocol.name!r}, but this run uses {plan.protocol.name!r}")
    if checkpoint.config.model != plan.config.model:
        diff = first_difference(checkpoint.config.to_dict()["model"], plan.config.to_dict()["model"], "model")
        raise CheckpointError(f"{path}: architecture differs from this run ({diff})")
    if checkpoint.config.method != plan.config.method:
        raise CheckpointError(f"{path}: trained with method {checkpoint.config.method!r}, this run uses {plan.config.method!r}")
