"""``RunConfig``, everything that defines a training run, and ``build_run_config``, the one way
the command line, presets, benchmarks and tests turn layers of settings into one.

Precedence: ``RunConfig`` defaults < the chosen method's defaults (its options, its head) < the
architecture of the chosen ``model.size`` < each layer in order (a preset file, then explicit
options). Unknown keys are errors naming the key.
"""

from __future__ import annotations

import dataclasses
import logging
from dataclasses import dataclass, field
from typing import Any

from topics.config import config_from_dict, config_to_dict, merge_config
from topics.errors import ConfigError
from topics.label_specs import get_dataset
from topics.trainer import distributed
from topics.trainer.choices import ModelSize
from topics.trainer.config import MODEL_SIZES, ModelConfig, OptimConfig, ScheduleConfig, check_range
from topics.trainer.methods import method_class
from topics.trainer.precision import resolve_precision

log = logging.getLogger(__name__)


@dataclass(frozen=True, kw_only=True)
class RunConfig:
    """Everything that defines a training run. ``method_options`` holds the method's own options,
    complete and validated by that method's options dataclass (see ``topics.trainer.methods``)."""

    dataset: str = "cityscapes"
    protocol: str = "14-1"
    taxonomy: str = "h6"
    method: str = "topics"
    seed: int = 0
    split_seed: int = 0
    model: ModelConfig = field(default_factory=ModelConfig)
    optim: OptimConfig = field(default_factory=OptimConfig)
    schedule: ScheduleConfig = field(default_factory=ScheduleConfig)
    method_options: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        get_dataset(self.dataset)
        check_range("seed", 0 <= self.seed < 2**31, self.seed, "0..2^31-1")
        options = config_from_dict(method_class(self.method).Options, self.method_options, where=f"method_options ({self.method})")
        object.__setattr__(self, "method_options", config_to_dict(options))

    @property
    def options(self) -> Any:
        """The method's options as its dataclass."""
        return config_from_dict(method_class(self.method).Options, self.method_options)

    def to_dict(self) -> dict:
        return config_to_dict(self)

    @classmethod
    def from_dict(cls, data: dict, where: str = "config") -> RunConfig:
        return config_from_dict(cls, data, where)


def build_run_config(*layers: dict[str, Any], where: str = "configuration") -> RunConfig:
    """The run configuration of ``layers`` (nested dicts, later ones win) over the defaults of the
    method they name; the method's own head unless a layer sets ``model.head``."""
    merged: dict[str, Any] = {}
    for layer in layers:
        merged = _union(merged, layer)
    method = merged.get("method", RunConfig.method)
    model = merged.get("model")
    if not isinstance(model, dict) or "head" not in model:  # a non-table model section is reported by the merge
        merged = _union({"model": {"head": method_class(method).default_head.value}}, merged)
    if isinstance(model, dict) and "size" in model:
        merged = _union({"model": _size_preset(model["size"], where)}, merged)
    return merge_config(RunConfig(method=method), merged, where)


def _size_preset(size: Any, where: str) -> dict[str, Any]:
    try:
        return dict(MODEL_SIZES[ModelSize(size)])
    except ValueError:
        raise ConfigError(f"{where}.model.size: {size!r} is not one of: {', '.join(s.value for s in ModelSize)}") from None


def _union(base: dict, extra: dict) -> dict:
    """``base`` with ``extra`` merged in, recursively for tables present in both."""
    merged = dict(base)
    for key, value in extra.items():
        merged[key] = _union(merged[key], value) if isinstance(value, dict) and isinstance(merged.get(key), dict) else value
    return merged


def with_resolved_precision(config: RunConfig) -> RunConfig:
    """``config`` with ``schedule.precision`` auto replaced by what this CPU runs best (logged)."""
    precision, why = resolve_precision(config.schedule.precision)
    if distributed.is_main():
        log.info("training precision: %s (%s)", precision.value, why)
    return dataclasses.replace(config, schedule=dataclasses.replace(config.schedule, precision=precision))
