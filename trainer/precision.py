"""Training precision: bf16 autocast for the backbone and decoder on CPUs with bf16 matrix units.

Under ``Precision.BF16`` the convolutions of the backbone, ASPP and embedding run in bfloat16
(``torch.autocast``); the classifier head, the losses, the decision and the optimiser run in
float32 (``SegmentationNet`` leaves autocast before the head), and weights, gradients and
checkpoints stay float32. Evaluation and export are always float32, so the reported model is the
shipped one. ``AUTO`` resolves once, before a run starts: bf16 where the CPU reports AMX-BF16 or
AVX512-BF16 (where bf16 matmuls run at about twice the float32 rate), float32 elsewhere (bf16 is
emulated there and slower).
"""

from __future__ import annotations

import contextlib

import torch

from topics.trainer.choices import Precision


def cpu_bf16_units() -> list[str]:
    """The bf16 matrix units this CPU reports (empty when it has none)."""
    checks = {"AMX-BF16": getattr(torch.cpu, "_is_amx_tile_supported", None),
              "AVX512-BF16": getattr(torch.cpu, "_is_avx512_bf16_supported", None)}
    return [name for name, check in checks.items() if check is not None and check()]


def resolve_precision(precision: Precision) -> tuple[Precision, str]:
    """(BF16 or FP32, why): AUTO becomes bf16 exactly when the CPU has bf16 units."""
    precision = Precision(precision)
    if precision is not Precision.AUTO:
        return precision, "as configured"
    units = cpu_bf16_units()
    if units:
        return Precision.BF16, f"auto: this CPU has {' and '.join(units)}"
    return Precision.FP32, "auto: this CPU has no AMX-BF16 or AVX512-BF16"


def autocast(precision: Precision) -> contextlib.AbstractContextManager:
    """The context the network's forward runs in during training."""
    if Precision(precision) is Precision.AUTO:
        raise ValueError("resolve Precision.AUTO with resolve_precision before training")
    return torch.autocast("cpu", dtype=torch.bfloat16, enabled=Precision(precision) is Precision.BF16)
