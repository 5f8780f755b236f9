"""Benchmark: training throughput and peak memory, fp32 and bf16 side by side, TOPICS versus the
same network with a flat CE head, and what the data loader adds.

Every variant trains the base step of Cityscapes 14-1 on the synthetic data (128x256 crops,
batch 8, 2 threads): TOPICS = hyperbolic head + hierarchical loss; flat CE = Euclidean 1x1 head +
softmax cross-entropy on the leaves; each in fp32 and in bf16 (``--precision``). Each variant is
timed twice: with the real loader (augmentation + batching of decoded, cached images, as from the
second epoch on) and on pre-made batch tensors, so the difference is what the loader adds. Timing
interleaves all variants in one process (rounds of K iterations each, after warm-up) and reports
medians; peak memory (max RSS) is measured for each variant in a fresh subprocess. The one-off
cost of decoding the images (the first epoch) is reported separately.

``--compare-layout`` also times TOPICS in the default NCHW layout (pre-made batches), against the
trainer's channels-last weights and batches.

Targets (issue 16): TOPICS >= 60 img/s and flat CE >= 70 img/s in bf16; TOPICS step / flat CE
step <= 1.15; peak RSS <= 2 GB; loader overhead <= 5 %.

    .venv/bin/python benchmarks/training_throughput.py --data runs/demo/data --compare-layout --json runs/bench/throughput.json
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import torch

from topics.runtime.bench import resident_mb
from topics.trainer import engine
from topics.trainer.methods import make_method
from topics.trainer.methods.base import StepContext
from topics.trainer.model import SegmentationNet
from topics.trainer.optim import build_optimizer
from topics.trainer.plan import resolve_plan
from topics.trainer.precision import Precision, cpu_bf16_units
from topics.trainer.run_config import build_run_config
from topics.trainer.step_loop import step_dataset

HEADS = {"topics": ("topics", "hyperbolic"), "flat_ce": ("finetune", "euclidean")}
PRECISIONS = ("fp32", "bf16")
PREMADE_BATCHES = 4


def make_iteration(head: str, precision: str, data_root: Path, threads: int, batch: int, loader: bool, channels_last: bool = True):
    """A closure running one training iteration of ``head`` in ``precision``, on batches from the
    real loader or on ``PREMADE_BATCHES`` batches made beforehand; ``channels_last=False`` trains
    in the default (NCHW) layout instead of the trainer's channels-last one (pre-made batches only)."""
    torch.set_num_threads(threads)
    method, head_kind = HEADS[head]
    config = build_run_config({"method": method, "model": {"head": head_kind}, "schedule": {"batch_size": batch, "threads": threads}})
    plan = resolve_plan(config, data_root, None)
    space = plan.steps[0].space
    torch.manual_seed(0)
    model = SegmentationNet(config.model, space.num_classes)
    method = make_method(config.method, config.options)
    ctx = StepContext(space, None, None, torch.Generator().manual_seed(0))
    data = step_dataset(plan, 0)
    for index in range(len(data)):  # decode once: the steady state from the second epoch on
        data.raw(index)
    settings = engine.TrainSettings(1, batch, 0.01, 0.9, 1e-4, 0.9, 1.0, 0, config.schedule.loss_stride, Precision(precision))
    if channels_last:
        engine.to_training_layout(model)
    optimizer = build_optimizer(model, model.ball_parameters(), config.model.curvature, 0.01, 0.9, 1e-4)
    model.train()
    rng = np.random.default_rng(0)
    source = data
    if not loader:
        premade = [data.batch(rng.choice(len(data), size=batch, replace=False)) for _ in range(PREMADE_BATCHES)]
        if not channels_last:
            premade = [(images.contiguous(), labels) for images, labels in premade]
        source = _Premade(premade)

    def iterate() -> None:
        indices = rng.choice(len(data), size=batch, replace=False)
        engine._iteration(model, model, method, ctx, source, indices, optimizer, settings)

    return iterate


class _Premade:
    """Stands in for the dataset: hands out ready batches in turn."""

    def __init__(self, batches: list) -> None:
        self.batches = itertools.cycle(batches)

    def batch(self, indices) -> tuple[torch.Tensor, torch.Tensor]:
        return next(self.batches)


def decode_seconds_per_image(data_root: Path) -> float:
    data = step_dataset(resolve_plan(build_run_config(), data_root, None), 0)
    start = time.perf_counter()
    for index in range(len(data)):
        data.raw(index)
    return (time.perf_counter() - start) / len(data)


def measure_memory(head: str, precision: str, args) -> float:
    """Peak RSS in MB of a fresh process that warms up and runs ``args.iterations`` iterations."""
    cmd = [sys.executable, __file__, "--data", str(args.data), "--threads", str(args.threads), "--batch", str(args.batch),
           "--iterations", str(args.iterations), "--memory-of", f"{head}:{precision}"]
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    return float(out.strip().splitlines()[-1])


def parse_args() -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, required=True, help="a synthetic (or Cityscapes) dataset folder")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--batch", type=int, default=8)
    parser.add_argument("--iterations", type=int, default=5, help="iterations per variant per round")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--warmup", type=int, default=3)
    parser.add_argument("--precisions", default=",".join(PRECISIONS), help="comma-separated subset of fp32,bf16")
    parser.add_argument("--compare-layout", action="store_true", help="also time TOPICS in the NCHW layout (pre-made batches)")
    parser.add_argument("--json", type=Path)
    parser.add_argument("--memory-of", help=argparse.SUPPRESS)
    return parser.parse_args()


def report_memory(args: argparse.Namespace) -> None:
    """The child process of ``measure_memory``: train one variant, print its peak RSS."""
    head, precision = args.memory_of.split(":")
    step = make_iteration(head, precision, args.data, args.threads, args.batch, loader=True)
    for _ in range(args.warmup + args.iterations):
        step()
    print(resident_mb("VmHWM"))  # not ru_maxrss: it carries the parent's peak over the fork


def time_variants(args: argparse.Namespace, variants: list[tuple]) -> dict:
    """Per variant, seconds per iteration in each round; the variants interleave round by round."""
    steps = {v: make_iteration(*v[:2], args.data, args.threads, args.batch, v[2], v[3]) for v in variants}
    for step in steps.values():
        for _ in range(args.warmup):
            step()
    times: dict = {v: [] for v in variants}
    for _ in range(args.rounds):
        for variant, step in steps.items():
            start = time.perf_counter()
            for _ in range(args.iterations):
                step()
            times[variant].append((time.perf_counter() - start) / args.iterations)
    return times


def summarise(args: argparse.Namespace, precisions: list[str], times: dict) -> dict:
    median = {v: statistics.median(t) for v, t in times.items()}
    memory = {f"{h}/{p}": measure_memory(h, p, args) for p in precisions for h in HEADS}
    rows = {}
    for precision in precisions:
        for head in HEADS:
            real, premade = median[(head, precision, True, True)], median[(head, precision, False, True)]
            rows[f"{head}/{precision}"] = {
                "images_per_second": args.batch / real, "seconds_per_iteration": real,
                "premade_seconds_per_iteration": premade, "loader_overhead": real / premade - 1,
                "peak_rss_mb": memory[f"{head}/{precision}"],
                "rounds": times[(head, precision, True, True)], "premade_rounds": times[(head, precision, False, True)],
            }
    ratio = {p: median[("topics", p, True, True)] / median[("flat_ce", p, True, True)] for p in precisions}
    speedup = ({h: median[(h, "fp32", True, True)] / median[(h, "bf16", True, True)] for h in HEADS}
               if set(PRECISIONS) <= set(precisions) else {})
    layout = ({p: median[("topics", p, False, False)] / median[("topics", p, False, True)] for p in precisions}
              if args.compare_layout else {})
    return {
        "crop": [128, 256], "batch": args.batch, "threads": args.threads, "rounds": args.rounds, "iterations_per_round": args.iterations,
        "variants": rows, "topics_over_flat_ce": ratio, "bf16_speedup": speedup, "nchw_over_channels_last": layout,
        "decode_seconds_per_image": decode_seconds_per_image(args.data),
        "targets": {"topics_images_per_second": 60, "flat_ce_images_per_second": 70, "peak_rss_mb": 2048,
                    "topics_over_flat_ce": 1.15, "loader_overhead": 0.05},
        "cpu_bf16_units": cpu_bf16_units(), "load_average": os.getloadavg(), "torch": torch.__version__,
    }


def print_summary(result: dict, rounds: int) -> None:
    for name, row in result["variants"].items():
        print(f"{name:13s} {row['images_per_second']:6.1f} img/s  loader +{100 * row['loader_overhead']:4.1f} %"
              f"  peak RSS {row['peak_rss_mb']:5.0f} MB  (median of {rounds} rounds)")
    for precision, value in result["topics_over_flat_ce"].items():
        print(f"TOPICS step / flat CE step, {precision}: {value:.3f}  (target <= 1.15)")
    for head, value in result["bf16_speedup"].items():
        print(f"bf16 speed-up, {head}: {value:.2f}x")
    for precision, value in result["nchw_over_channels_last"].items():
        print(f"TOPICS step in NCHW / in channels-last, {precision}: {value:.2f}")
    print(f"decoding (first epoch only): {1000 * result['decode_seconds_per_image']:.1f} ms per image")


def main() -> None:
    args = parse_args()
    if args.memory_of:
        report_memory(args)
        return
    precisions = [p for p in args.precisions.split(",") if p]
    variants = [(head, precision, loader, True) for precision in precisions for head in HEADS for loader in (True, False)]
    if args.compare_layout:
        variants += [("topics", precision, False, False) for precision in precisions]
    result = summarise(args, precisions, time_variants(args, variants))
    print_summary(result, args.rounds)
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
