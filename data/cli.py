"""``topics-data``: generate the synthetic dataset and report dataset statistics."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Optional

import typer

from topics.cli import make_app, run_app, version_option

app = make_app("Datasets: generate the synthetic street scenes, report class statistics and difficulty.")


@app.callback()
def _options(version: bool = version_option()) -> None:
    """Datasets: generate the synthetic street scenes, report class statistics and difficulty."""


@app.command()
def synthetic(
    out: Path = typer.Option(..., "--out", help="Folder to create (must not exist unless --overwrite)."),
    train: int = typer.Option(300, help="Number of training images."),
    val: int = typer.Option(100, help="Number of validation images."),
    height: int = typer.Option(256, help="Image height in pixels."),
    width: int = typer.Option(512, help="Image width in pixels."),
    seed: int = typer.Option(0, help="Seed; the same seed gives the same dataset."),
    format: str = typer.Option("cityscapes", help="On-disk format: cityscapes or mapillary."),
    workers: int = typer.Option(min(2, os.cpu_count() or 1), help="Worker processes."),
    overwrite: bool = typer.Option(False, help="Replace an existing folder (swapped in only when complete)."),
) -> None:
    """Render procedural street scenes in the exact Cityscapes (or Mapillary v2.0) layout."""
    import time

    from tqdm import tqdm

    from topics.data.synthetic import DataFormat, SyntheticConfig, generate_synthetic
    from topics.errors import ConfigError

    if format not in {f.value for f in DataFormat}:
        raise ConfigError(f"--format must be cityscapes or mapillary, got {format!r}")
    config = SyntheticConfig(train=train, val=val, height=height, width=width, seed=seed, format=DataFormat(format))
    start = time.perf_counter()
    with tqdm(total=train + val, desc="rendering", unit="img", leave=False, disable=None) as bar:
        generate_synthetic(out, config, overwrite=overwrite, workers=workers, on_progress=bar.update)
    elapsed = time.perf_counter() - start
    typer.echo(f"wrote {train} train + {val} val images ({height}x{width}, {format}) to {out} in {elapsed:.1f} s")


@app.command()
def stats(
    data: Path = typer.Argument(..., help="Dataset folder."),
    dataset: Optional[str] = typer.Option(None, help="cityscapes or mapillary (default: detected from the folder)."),
    json_path: Optional[Path] = typer.Option(None, "--json", help="Also write the report as JSON."),
    workers: int = typer.Option(min(2, os.cpu_count() or 1), help="Worker processes."),
) -> None:
    """Pixel count, pixel share and image count per class and split, and the colour-only probe."""
    from tqdm import tqdm

    from topics.data.label_index import build_label_index
    from topics.data.layout import detect_dataset
    from topics.data.report import format_stats
    from topics.data.stats import class_frequencies, colour_probe
    from topics.files import atomic_write_text
    from topics.label_specs import get_dataset

    name = dataset or detect_dataset(data) or "cityscapes"
    spec = get_dataset(name)
    indexes = {}
    for split in ("train", "val"):
        with tqdm(desc=f"indexing {split}", unit="img", leave=False, disable=None) as bar:
            indexes[split] = build_label_index(data, name, split, workers=workers, on_progress=bar.update)
    with tqdm(desc="colour probe", unit="img", leave=False, disable=None) as bar:
        probe = colour_probe(indexes["train"], indexes["val"], spec, on_progress=bar.update)
    report = {
        "dataset": name,
        "root": str(data),
        "splits": {split: {"images": len(idx), "classes": class_frequencies(idx, spec)} for split, idx in indexes.items()},
        "colour_probe": probe,
    }
    typer.echo(format_stats(report))
    if json_path:
        atomic_write_text(json_path, json.dumps(report, indent=1))


def main() -> None:
    raise SystemExit(run_app(app, prog_name="topics-data"))
