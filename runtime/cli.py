"""``topics-infer`` and ``topics-bench``: torch-free inference and latency measurement."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Optional

import typer

from topics.cli import make_app, parse_size, run_app, version_option

infer_app = make_app("Segment images with an exported model (onnxruntime, CPU).")
bench_app = make_app("Measure the latency of an exported model (onnxruntime, CPU).")

MAX_BENCH_SIDE = 8192


@infer_app.command()
def infer(
    inputs: list[str] = typer.Argument(..., help="Images, folders, glob patterns, video files or camera indices (e.g. 0)."),
    model: Path = typer.Option(..., help="An ONNX model written by topics-export."),
    out: Path = typer.Option(..., help="Output folder: NAME_labels/_color/_overlay/_hierarchy/_confidence images, summary.json."),
    threads: int = typer.Option(2, help="onnxruntime intra-op threads (0: all physical cores)."),
    batch: int = typer.Option(1, help="Images per run (images of one size)."),
    max_side: int = typer.Option(2048, help="Dynamic models: longer image sides above this are scaled down first."),
    recursive: bool = typer.Option(False, help="Also take the images in subfolders; OUT mirrors the folder tree."),
    every: int = typer.Option(1, help="Videos and cameras: segment every N-th frame."),
    frames: Optional[int] = typer.Option(None, help="Videos and cameras: stop after this many segmented frames."),
    legend: bool = typer.Option(False, help="Add a legend of the classes present to the colour, overlay and hierarchy images."),
    version: bool = version_option(),
) -> None:
    """Segment images and videos; write label, colour and overlay images and summary.json.

    Exit code 0: everything segmented; 4: done, but some inputs were skipped (listed); 2: nothing
    could be segmented, or a bad option."""
    from tqdm import tqdm

    from topics.errors import ConfigError, DataError, ExitCode
    from topics.runtime.infer import infer_sources
    from topics.runtime.segmenter import Segmenter
    from topics.runtime.sources import collect_sources
    from topics.threads import resolve_threads

    if batch < 1 or max_side < 32 or every < 1 or (frames is not None and frames < 1):
        raise ConfigError("--batch, --every and --frames must be >= 1 and --max-side >= 32")
    sources = collect_sources(inputs, recursive)
    loaded = Segmenter(model, threads=resolve_threads(threads), max_side=max_side)
    total = None if sources.videos else len(sources.images)  # video frames are counted as they come
    with tqdm(total=total, desc="segmenting", unit="img", leave=False, disable=None) as bar:
        summary = infer_sources(sources, loaded, out, batch, on_progress=bar.update, every=every, max_frames=frames, legend=legend)
    lat = summary["latency_ms"]
    done = len(summary["images"]) + sum(len(v["frames"]) for v in summary["videos"])
    what = f"{len(summary['images'])} images" + (f" and {done - len(summary['images'])} video frames" if summary["videos"] else "")
    typer.echo(f"{what} segmented into {out}"
               + (f" (latency p50 {lat['p50']:.1f} ms, p90 {lat['p90']:.1f} ms, p99 {lat['p99']:.1f} ms)" if lat["count"] else "")
               + (f"; {len(summary['ignored'])} files without an image or video extension ignored" if summary["ignored"] else ""))
    if summary["skipped"]:
        for entry in summary["skipped"]:
            typer.echo(f"skipped: {entry['reason']}", err=True)
        if not done:
            raise DataError(f"none of the {len(summary['skipped'])} inputs could be read (listed in summary.json)")
        typer.echo(f"warning: {len(summary['skipped'])} of {len(summary['skipped']) + len(summary['images']) + len(summary['videos'])} "
                   "inputs could not be read (listed in summary.json)", err=True)
        raise typer.Exit(int(ExitCode.PARTIAL))


@bench_app.command()
def bench(
    models: list[Path] = typer.Argument(..., help="One or more ONNX models written by topics-export (e.g. FP32 and INT8)."),
    threads: int = typer.Option(2, help="onnxruntime intra-op threads (0: all physical cores)."),
    runs: int = typer.Option(20, help="Timed runs after the warm-up."),
    warmup: int = typer.Option(3, help="Untimed runs before timing."),
    size: Optional[str] = typer.Option(None, help="Input HxW (dynamic models; default 256x512)."),
    batch: int = typer.Option(1, help="Images per run."),
    profile_runs: int = typer.Option(5, help="Runs under the profiler for the breakdown (0: none)."),
    data: Optional[Path] = typer.Option(None, help="Also score every model's mIoU on this labelled dataset (its --split)."),
    split: str = typer.Option("val", help="Split of --data to score."),
    json_path: Optional[Path] = typer.Option(None, "--json", help="Write the report as JSON."),
    version: bool = version_option(),
) -> None:
    """Session creation, first run, steady-state percentiles, throughput and a profile breakdown
    per model; with several models or --data, one comparison table (latency and mIoU)."""
    from topics.errors import ConfigError
    from topics.files import atomic_write_text
    from topics.runtime.bench import benchmark_model, environment
    from topics.runtime.evaluate import evaluate_model
    from topics.runtime.model import MIN_SIDE
    from topics.runtime.report import format_bench, format_comparison
    from topics.threads import resolve_threads

    if runs < 1 or warmup < 0 or batch < 1 or profile_runs < 0:
        raise ConfigError("--runs and --batch must be >= 1; --warmup and --profile-runs >= 0")
    shape = parse_size(size, "--size") if size else None
    if shape is not None and not (MIN_SIDE <= min(shape) and max(shape) <= MAX_BENCH_SIDE):
        raise ConfigError(f"--size {size}: both sides must be in {MIN_SIDE}..{MAX_BENCH_SIDE} (the runtime scales smaller images up to {MIN_SIDE})")
    if json_path is not None and json_path.is_dir():
        raise ConfigError(f"--json {json_path} is a folder; give a file name")
    threads = resolve_threads(threads)
    reports = []
    for model in models:
        report = benchmark_model(model, threads, runs, warmup, shape, batch, profile_runs)
        if data is not None:
            report["metrics"] = evaluate_model(model, data, split, threads)
        typer.echo(format_bench(report))
        reports.append(report)
    if len(reports) > 1 or data is not None:
        typer.echo("")
        typer.echo(format_comparison(reports))
    if json_path:
        atomic_write_text(json_path, json.dumps({"environment": environment(), "models": reports}, indent=1))


def infer_main() -> None:
    raise SystemExit(run_app(infer_app, prog_name="topics-infer"))


def bench_main() -> None:
    raise SystemExit(run_app(bench_app, prog_name="topics-bench"))
