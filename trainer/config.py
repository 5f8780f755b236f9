"""Sections of the training configuration: frozen, keyword-only dataclasses, validated on construction.

``ModelConfig``, ``OptimConfig`` and ``ScheduleConfig`` are the sections of ``RunConfig``
(``topics.trainer.run_config``), which is stored in every checkpoint and in the ONNX metadata.
CPU-sized defaults: a width-16 ResNet-18-style backbone at output stride 8, crops of 128×256, batch 8.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from topics.errors import ConfigError
from topics.trainer.choices import HeadKind, ModelSize, Precision


def check_range(name: str, ok: bool, value: Any, allowed: str) -> None:
    """``ConfigError`` naming the setting, its value and the allowed range unless ``ok``."""
    if not ok:
        raise ConfigError(f"{name} = {value!r} is out of range; allowed: {allowed}")


MODEL_SIZES: dict[ModelSize, dict[str, Any]] = {
    ModelSize.SMALL: {"width": 8, "output_stride": 16, "aspp_channels": 64, "aspp_rates": [2, 4, 6], "embed_dim": 32},
    ModelSize.BASE: {"width": 16, "output_stride": 8, "aspp_channels": 96, "aspp_rates": [3, 6, 9], "embed_dim": 64},
    ModelSize.LARGE: {"width": 24, "output_stride": 8, "aspp_channels": 128, "aspp_rates": [3, 6, 9], "embed_dim": 96},
}
"""The architecture of each ``--model-size`` (the README's table has their cost and accuracy).
``small`` runs the decoder at output stride 16 (ASPP rates halved, as DeepLabV3 does)."""


@dataclass(frozen=True, kw_only=True)
class ModelConfig:
    """Network architecture (stored in the checkpoint; a disagreeing command-line value is an error).

    ``size`` names the preset (``MODEL_SIZES``) the architecture was built from; settings given
    explicitly beside it override the preset's (``build_run_config`` applies it)."""

    size: ModelSize = ModelSize.BASE
    width: int = 16
    output_stride: int = 8
    aspp_channels: int = 96
    aspp_rates: tuple[int, ...] = (3, 6, 9)
    embed_dim: int = 64
    head: HeadKind = HeadKind.HYPERBOLIC
    curvature: float = 2.0
    clip_radius: float | None = None  # Guo et al. feature clipping (an ablation); None: off, as the reference
    learnable_scales: bool = True  # the reference's learnable feature scale and logit scale

    def __post_init__(self) -> None:
        check_range("model.width", 4 <= self.width <= 256, self.width, "4..256")
        check_range("model.output_stride", self.output_stride in (8, 16), self.output_stride, "8 or 16")
        check_range("model.aspp_channels", 8 <= self.aspp_channels <= 1024, self.aspp_channels, "8..1024")
        check_range("model.aspp_rates", all(1 <= r <= 64 for r in self.aspp_rates), self.aspp_rates, "rates in 1..64")
        check_range("model.embed_dim", 2 <= self.embed_dim <= 1024, self.embed_dim, "2..1024")
        check_range("model.curvature", 1e-3 <= self.curvature <= 100, self.curvature, "0.001..100")
        if self.clip_radius is not None:
            check_range("model.clip_radius", 0.01 <= self.clip_radius <= 10, self.clip_radius, "0.01..10, or none")
        object.__setattr__(self, "head", HeadKind(self.head))
        object.__setattr__(self, "size", ModelSize(self.size))


@dataclass(frozen=True, kw_only=True)
class OptimConfig:
    """SGD (Nesterov) for Euclidean parameters, Riemannian SGD for the offsets; poly schedule."""

    lr_base: float = 0.05
    lr_incremental: float = 0.01
    momentum: float = 0.9
    weight_decay: float = 1e-4
    poly_power: float = 0.9
    grad_clip: float = 1.0

    def __post_init__(self) -> None:
        for name in ("lr_base", "lr_incremental"):
            value = getattr(self, name)
            check_range(f"optim.{name}", 0 < value <= 10, value, "0 < lr <= 10")
        check_range("optim.momentum", 0 <= self.momentum < 1, self.momentum, "0 <= momentum < 1")
        check_range("optim.weight_decay", 0 <= self.weight_decay < 1, self.weight_decay, "0 <= wd < 1")
        check_range("optim.poly_power", 0 <= self.poly_power <= 10, self.poly_power, "0..10")
        check_range("optim.grad_clip", self.grad_clip > 0, self.grad_clip, "> 0")

    def lr(self, step: int) -> float:
        return self.lr_base if step == 0 else self.lr_incremental


@dataclass(frozen=True, kw_only=True)
class ScheduleConfig:
    """How long and on what: epochs per step, batch, crop (height, width), augmentation scale.

    ``loss_stride`` computes the losses on labels subsampled by that factor (nearest) against the
    logits upsampled to the same size. The reference works at full resolution (1); on a CPU the
    loss then costs more than the network, and 2 gives nearly the same gradients for a quarter.
    ``precision`` is the backbone's training precision (``topics.trainer.precision``); ``auto`` is
    resolved to bf16 or fp32 when a run starts, and the run stores the resolved value.
    """

    epochs_base: int = 30
    epochs_incremental: int = 20
    batch_size: int = 8
    crop: tuple[int, int] = (128, 256)
    scale: tuple[float, float] = (0.5, 1.5)
    eval_batch_size: int = 4
    threads: int = 2
    loss_stride: int = 4
    precision: Precision = Precision.AUTO

    def __post_init__(self) -> None:
        check_range("schedule.epochs_base", 1 <= self.epochs_base <= 10_000, self.epochs_base, "1..10000")
        check_range("schedule.epochs_incremental", 1 <= self.epochs_incremental <= 10_000, self.epochs_incremental, "1..10000")
        check_range("schedule.batch_size", 1 <= self.batch_size <= 1024, self.batch_size, "1..1024")
        check_range("schedule.crop", len(self.crop) == 2 and min(self.crop) >= 16, self.crop, "(height, width), both >= 16")
        check_range("schedule.scale", 0.1 <= self.scale[0] <= self.scale[1] <= 10, self.scale, "0.1 <= low <= high <= 10")
        check_range("schedule.eval_batch_size", 1 <= self.eval_batch_size <= 256, self.eval_batch_size, "1..256")
        check_range("schedule.threads", 1 <= self.threads <= 256, self.threads, "1..256")
        check_range("schedule.loss_stride", self.loss_stride in (1, 2, 4), self.loss_stride, "1, 2 or 4")
        check_range("schedule.precision", self.precision in {p.value for p in Precision}, self.precision, "auto, bf16 or fp32")
        object.__setattr__(self, "precision", Precision(self.precision))

    def epochs(self, step: int) -> int:
        return self.epochs_base if step == 0 else self.epochs_incremental
