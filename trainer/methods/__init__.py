"""CISS methods, one file each, against the contract in ``base``; looked up by name."""

from __future__ import annotations

from typing import Any

from topics.errors import ConfigError
from topics.trainer.choices import MethodName
from topics.trainer.methods.awt import MiBAWT
from topics.trainer.methods.base import FlatMethod, Method, StepContext, TrainingStep
from topics.trainer.methods.dkd import DKD
from topics.trainer.methods.finetune import FineTune
from topics.trainer.methods.joint import Joint
from topics.trainer.methods.mib import MiB
from topics.trainer.methods.microseg import MicroSeg
from topics.trainer.methods.plop import PLOP
from topics.trainer.methods.topics import Topics

METHODS: dict[str, type[Method]] = {m.name: m for m in (Topics, FineTune, Joint, MiB, PLOP, MiBAWT, DKD, MicroSeg)}
if set(METHODS) != {name.value for name in MethodName}:  # the command line offers MethodName
    raise ImportError(f"topics.trainer.choices.MethodName lists {[n.value for n in MethodName]}, the registry {list(METHODS)}")

__all__ = ["METHODS", "FlatMethod", "Method", "StepContext", "TrainingStep", "make_method", "method_class"]


def method_class(name: str) -> type[Method]:
    try:
        return METHODS[name]
    except (KeyError, TypeError):  # TypeError: not a name at all (e.g. a list in a preset)
        raise ConfigError(f"unknown method {name!r}; choose one of: {', '.join(METHODS)}") from None


def make_method(name: str, options: Any) -> Method:
    return method_class(name)(options)
