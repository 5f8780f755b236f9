"""The named choices of a training run — methods, model sizes, heads, precisions, datasets — as Enums.

They import nothing heavy, so the command line offers them (``--method``, ``--head``, ...)
without importing torch; ``topics.trainer.methods`` checks its registry against ``MethodName``.
"""

from __future__ import annotations

from enum import Enum

from topics.label_specs import DATASETS


class MethodName(str, Enum):
    TOPICS = "topics"
    FINETUNE = "finetune"
    JOINT = "joint"
    MIB = "mib"
    PLOP = "plop"
    MIB_AWT = "mib-awt"
    DKD = "dkd"
    MICROSEG = "microseg"


class ModelSize(str, Enum):
    SMALL = "small"
    BASE = "base"
    LARGE = "large"


class HeadKind(str, Enum):
    HYPERBOLIC = "hyperbolic"
    EUCLIDEAN = "euclidean"


class Precision(str, Enum):
    AUTO = "auto"
    BF16 = "bf16"
    FP32 = "fp32"


DatasetName = Enum("DatasetName", {name.upper(): name for name in DATASETS}, type=str)
"""The datasets of ``topics.label_specs.DATASETS``."""
