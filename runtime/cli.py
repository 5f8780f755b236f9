"""``topics-infer`` and ``topics-bench``: torch-free inference and latency measurement."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Optional

import typer

from topics.cli import make_app, parse_size, run_app

infer_app = make_app("Segment images with an exported model (onnxruntime, CPU).")
bench_app = make_app("Measure the latency of an exported model (onnxruntime, CPU).")


@infer_app.command()
def infer(
    images: Path = typer.Argument(..., help="An image or a folder of images."),
    model: Path = typer.Option(..., help="An ONNX model written by topics-export."),
    out: Path = typer.Option(..., help="Output folder: NAME_labels.png, NAME_color.png, NAME_overlay.jpg, summary.json."),
    threads: int = typer.Option(2, help="onnxruntime intra-op threads."),
    batch: int = typer.Option(1, help="Images per run (images of one size)."),
    max_side: int = typer.Option(2048, help="Dynamic models: longer image sides above this are scaled down first."),
    recursive: bool = typer.Option(False, help="Also take the images in subfolders."),
) -> None:
    """Write label, colour and overlay images and summary.json; exit code 2 when files were skipped."""
    from tqdm import tqdm

    from topics.errors import ConfigError, ExitCode
    from topics.runtime.infer import infer_folder, list_inputs
    from topics.runtime.segmenter import Segmenter

    if batch < 1 or threads < 1 or max_side < 32:
        raise ConfigError("--batch and --threads must be >= 1 and --max-side >= 32")
    loaded = Segmenter(model, threads=threads, max_side=max_side)
    total = len(list_inputs(images, recursive))
    with tqdm(total=total, desc="segmenting", unit="img", leave=False, disable=None) as bar:
        summary = infer_folder(images, loaded, out, batch, on_progress=bar.update, recursive=recursive)
    lat = summary["latency_ms"]
    typer.echo(f"{len(summary['images'])} images segmented into {out}"
               + (f" (latency p50 {lat['p50']:.1f} ms, p90 {lat['p90']:.1f} ms, p99 {lat['p99']:.1f} ms)" if lat["count"] else ""))
    if summary["skipped"]:
        for entry in summary["skipped"]:
            typer.echo(f"skipped: {entry['reason']}", err=True)
        typer.echo(f"error: {len(summary['skipped'])} of {total} files could not be read (listed in summary.json)", err=True)
        raise typer.Exit(int(ExitCode.USAGE))


@bench_app.command()
def bench(
    model: Path = typer.Argument(..., help="An ONNX model written by topics-export."),
    threads: int = typer.Option(2, help="onnxruntime intra-op threads."),
    runs: int = typer.Option(20, help="Timed runs after the warm-up."),
    warmup: int = typer.Option(3, help="Untimed runs before timing."),
    size: Optional[str] = typer.Option(None, help="Input HxW (dynamic models; default 256x512)."),
    batch: int = typer.Option(1, help="Images per run."),
    profile_runs: int = typer.Option(5, help="Runs under the profiler for the breakdown (0: none)."),
    json_path: Optional[Path] = typer.Option(None, "--json", help="Write the report as JSON."),
) -> None:
    """Session creation, first run, steady-state percentiles, throughput and a profile breakdown."""
    from topics.errors import ConfigError
    from topics.files import atomic_write_text
    from topics.runtime.bench import benchmark_model
    from topics.runtime.report import format_bench

    if runs < 1 or warmup < 0 or batch < 1 or threads < 1 or profile_runs < 0:
        raise ConfigError("--runs, --batch and --threads must be >= 1; --warmup and --profile-runs >= 0")
    report = benchmark_model(model, threads, runs, warmup, parse_size(size, "--size") if size else None, batch, profile_runs)
    typer.echo(format_bench(report))
    if json_path:
        atomic_write_text(json_path, json.dumps(report, indent=1))


def infer_main() -> None:
    raise SystemExit(run_app(infer_app, prog_name="topics-infer"))


def bench_main() -> None:
    raise SystemExit(run_app(bench_app, prog_name="topics-bench"))
