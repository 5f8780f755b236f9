"""The run folder: what a training run keeps on disk, and the rule for resuming it.

``RUN/run.json`` records the configuration; a rerun with the same folder must use the same one
(up to ``RESULT_NEUTRAL`` settings). ``RUN/step{t}.pt`` is a finished step, ``RUN/step{t}.partial.pt``
the last epoch checkpoint of an interrupted one, ``RUN/metrics.json`` every step's metrics.
"""

from __future__ import annotations

import json
from pathlib import Path

from topics.errors import ConfigError
from topics.files import atomic_write_text, remove_stale_temporaries
from topics.trainer import distributed
from topics.trainer.choices import ModelSize, Precision
from topics.trainer.run_config import RunConfig

RESULT_NEUTRAL = ("threads", "eval_batch_size")
"""Schedule settings that change how fast a run goes, not what it computes: a run resumes under others."""


def step_path(out: Path, step: int, partial: bool = False) -> Path:
    return out / (f"step{step}.partial.pt" if partial else f"step{step}.pt")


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
    theirs.get("schedule", {}).setdefault("precision", Precision.FP32.value)  # runs from before these settings
    theirs.get("model", {}).setdefault("size", ModelSize.BASE.value)
    try:  # a record from before a newer setting takes that setting's default (the behaviour it had)
        theirs = RunConfig.from_dict(theirs, str(record)).to_dict()
    except ConfigError:
        pass  # compared as recorded: the difference is reported below
    diff = first_difference(_result_settings(theirs), _result_settings(mine))
    if diff:
        raise ConfigError(f"{out} holds a run with another configuration ({diff}); resume with the same options or use a new --out")


def _result_settings(config: dict) -> dict:
    """``config`` without the ``RESULT_NEUTRAL`` schedule settings."""
    schedule = {k: v for k, v in config.get("schedule", {}).items() if k not in RESULT_NEUTRAL}
    return {**config, "schedule": schedule}


def first_difference(a, b, path: str = "") -> str:
    """'key.path: A there, B here' for the first differing entry of two nested dicts, or ''."""
    if isinstance(a, dict) and isinstance(b, dict):
        for key in sorted(set(a) | set(b)):
            found = first_difference(a.get(key), b.get(key), f"{path}.{key}" if path else key)
            if found:
                return found
        return ""
    return "" if a == b else f"{path}: {a!r} there, {b!r} here"


def load_metrics(out: Path) -> dict:
    path = out / "metrics.json"
    if path.is_file():
        return json.loads(path.read_text(encoding="utf-8"))
    return {"steps": {}}


def write_metrics(out: Path, metrics: dict) -> None:
    if distributed.is_main():
        atomic_write_text(out / "metrics.json", json.dumps(metrics, indent=1))
