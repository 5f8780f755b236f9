"""``topics-train`` and ``topics-eval``.

Configuration precedence: defaults < ``--config PRESET.toml`` < explicit options. A preset has
the sections of ``RunConfig`` (``[model]``, ``[optim]``, ``[schedule]``, ``[method_options]``) and
top-level keys; unknown keys are errors. ``--dry-run`` prints the resolved configuration as JSON.
"""

from __future__ import annotations

import json
from contextlib import contextmanager
from enum import Enum
from pathlib import Path
from typing import Optional

import typer

from topics.cli import make_app, parse_size, run_app, version_option
from topics.trainer.choices import DatasetName, HeadKind, MethodName, ModelSize, Precision

train_app = make_app("Train the steps of a class-incremental protocol; one checkpoint per step.")
eval_app = make_app("Evaluate a checkpoint on a split of a dataset.")


def _parse_steps(text: str | None) -> tuple[int, int | None]:
    from topics.errors import ConfigError

    if text is None:
        return 0, None
    try:
        first, _, last = text.partition(":")
        return int(first), (int(last) if last else int(first))
    except ValueError:
        raise ConfigError(f"--steps must look like A:B (e.g. 0:1), got {text!r}") from None


def _preset(path: Path | None) -> dict:
    import tomllib

    from topics.errors import ConfigError

    if path is None:
        return {}
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path}: cannot read preset ({exc})") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML ({exc})") from None


def _cli_overrides(**options) -> dict:
    """Nested overrides from the options the user actually passed (None = not given; Enums by value)."""
    out: dict = {}
    for dotted, value in options.items():
        if value is None:
            continue
        value = value.value if isinstance(value, Enum) else value
        *sections, key = dotted.split("__")
        target = out
        for section in sections:
            target = target.setdefault(section, {})
        target[key] = value
    return out


@contextmanager
def _bar(description: str, total: int):
    from tqdm import tqdm

    from topics.trainer import distributed

    with tqdm(total=total or None, desc=description, unit="it", leave=False, disable=None if distributed.is_main() else True) as bar:
        yield bar


@train_app.command()
def train(
    data: Path = typer.Option(..., help="Dataset folder (Cityscapes or Mapillary v2.0 layout)."),
    out: Path = typer.Option(..., help="Run folder: step{t}.pt, metrics.json; an existing run resumes."),
    dataset: Optional[DatasetName] = typer.Option(None, help="Dataset layout and label table (default: cityscapes)."),
    protocol: Optional[str] = typer.Option(None, help="Built-in protocol (14-1, 10-1, 7-18h, 7-5-4h, ...) or a file."),
    taxonomy: Optional[str] = typer.Option(None, help="Built-in tree (h6, h4, h2, h3a, h4a, h5a) or a .tree file."),
    method: Optional[MethodName] = typer.Option(None, help="CISS method (default: topics)."),
    steps: Optional[str] = typer.Option(None, help="Steps to train, A:B inclusive (0 = base); default all."),
    epochs: Optional[int] = typer.Option(None, help="Epochs of every step (sets base and incremental)."),
    epochs_base: Optional[int] = typer.Option(None, help="Epochs of the base step."),
    epochs_incremental: Optional[int] = typer.Option(None, help="Epochs of each incremental step."),
    batch_size: Optional[int] = typer.Option(None, help="Global batch size."),
    crop: Optional[str] = typer.Option(None, help="Training crop HxW."),
    lr_base: Optional[float] = typer.Option(None, help="Learning rate of the base step."),
    lr_incremental: Optional[float] = typer.Option(None, help="Learning rate of incremental steps."),
    model_size: Optional[ModelSize] = typer.Option(
        None, help="Architecture preset (default: base); the README's table lists each one's cost and accuracy."),
    head: Optional[HeadKind] = typer.Option(None, help="Classifier head (default: the method's)."),
    curvature: Optional[float] = typer.Option(None, help="Ball curvature c."),
    threads: Optional[int] = typer.Option(None, help="CPU threads (shared by torchrun processes)."),
    precision: Optional[Precision] = typer.Option(
        None, help="Backbone training precision (default: auto, bf16 where the CPU has AMX-BF16 or AVX512-BF16)."),
    seed: Optional[int] = typer.Option(None, help="Seed of model initialisation and augmentation."),
    config: Optional[Path] = typer.Option(None, help="Preset TOML file (explicit options override it)."),
    dry_run: bool = typer.Option(False, help="Print the resolved configuration and exit."),
    json_path: Optional[Path] = typer.Option(None, "--json", help="Also write the metrics here."),
    version: bool = version_option(),
) -> None:
    """Train TOPICS (or a baseline) on the steps of a protocol and print the per-step table."""
    import torch

    from topics.files import atomic_write_text
    from topics.trainer import distributed
    from topics.trainer.report import format_step_table
    from topics.trainer.run_config import build_run_config, with_resolved_precision
    from topics.trainer.step_loop import train_run

    first, last = _parse_steps(steps)
    cli = _cli_overrides(
        dataset=dataset, protocol=protocol, taxonomy=taxonomy, method=method, seed=seed,
        schedule__epochs_base=epochs_base if epochs_base is not None else epochs,
        schedule__epochs_incremental=epochs_incremental if epochs_incremental is not None else epochs,
        schedule__batch_size=batch_size, schedule__crop=list(parse_size(crop, "--crop")) if crop else None,
        schedule__threads=threads, schedule__precision=precision, optim__lr_base=lr_base, optim__lr_incremental=lr_incremental,
        model__size=model_size, model__head=head, model__curvature=curvature,
    )
    run_config = build_run_config(_preset(config), cli)
    if dry_run:
        typer.echo(json.dumps(with_resolved_precision(run_config).to_dict(), indent=1))
        return
    torch.set_num_threads(distributed.threads_per_process(run_config.schedule.threads))
    metrics = train_run(run_config, data, out, first, last, progress=_bar)
    if distributed.is_main():
        typer.echo(format_step_table(metrics))
        if json_path:
            atomic_write_text(json_path, json.dumps(metrics, indent=1))
    distributed.shutdown()


@eval_app.command()
def evaluate(
    checkpoint: Path = typer.Argument(..., help="A step checkpoint (RUN/step{t}.pt) or an exported model (.onnx, FP32 or INT8)."),
    data: Path = typer.Option(..., help="Dataset folder."),
    split: str = typer.Option("val", help="Split to evaluate: val (default), train or test."),
    threads: int = typer.Option(2, help="CPU threads (0: all physical cores)."),
    json_path: Optional[Path] = typer.Option(None, "--json", help="Also write the metrics here."),
    version: bool = version_option(),
) -> None:
    """Per-class IoU and the base / novel / all mIoU of a checkpoint, or of an exported model
    through the runtime (no torch needed for .onnx)."""
    from topics.files import atomic_write_text
    from topics.threads import resolve_threads
    from topics.trainer.report import format_class_table

    if checkpoint.suffix.lower() == ".onnx":
        from tqdm import tqdm

        from topics.runtime.evaluate import evaluate_model

        with tqdm(desc=f"evaluating {split}", unit="img", leave=False, disable=None) as bar:  # no torch on this path
            metrics = evaluate_model(checkpoint, data, split, resolve_threads(threads), bar.update)
        typer.echo(f"{checkpoint} (step {metrics['step']}, onnxruntime) on {metrics['split']}, {metrics['images']} images")
    else:
        import torch

        from topics.trainer.evaluate import evaluate_checkpoint

        torch.set_num_threads(resolve_threads(threads))
        metrics = evaluate_checkpoint(checkpoint, data, split, progress=_bar)
        typer.echo(f"{checkpoint} (step {metrics['step']}) on {metrics['split']}, {metrics['images']} images")
    typer.echo(format_class_table(metrics))
    if json_path:
        atomic_write_text(json_path, json.dumps(metrics, indent=1))


def train_main() -> None:
    raise SystemExit(run_app(train_app, prog_name="topics-train"))


def eval_main() -> None:
    raise SystemExit(run_app(eval_app, prog_name="topics-eval"))
