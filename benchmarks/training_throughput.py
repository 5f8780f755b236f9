"""Benchmark: training throughput and peak memory, TOPICS versus the same network with a flat CE head.

Both variants train the base step of Cityscapes 14-1 on the synthetic data (real data loading and
augmentation, 128x256 crops, batch 8, 2 threads): TOPICS = hyperbolic head + hierarchical loss;
flat CE = Euclidean 1x1 head + softmax cross-entropy on the leaves. Timing interleaves the
variants in one process (rounds of K iterations each, after warm-up) and reports medians; peak
memory (max RSS) is measured for each variant in a fresh subprocess.

Targets: TOPICS >= 30 images/s and <= 2 GB peak; TOPICS step time / flat CE step time <= 1.25.

    .venv/bin/python benchmarks/training_throughput.py --data runs/bench/syn1000 --json runs/bench/throughput.json
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import torch

from topics.config import merge_config
from topics.trainer import engine
from topics.trainer.config import RunConfig
from topics.trainer.methods import make_method
from topics.trainer.methods.base import StepContext
from topics.trainer.model import SegmentationNet
from topics.trainer.optim import build_optimizer
from topics.trainer.run import resolve_plan, step_dataset

VARIANTS = {"topics": ("topics", "hyperbolic"), "flat_ce": ("finetune", "euclidean")}


def make_iteration(variant: str, data_root: Path, threads: int, batch: int):
    """A closure running one training iteration of ``variant`` on batch after batch of real data."""
    torch.set_num_threads(threads)
    method, head = VARIANTS[variant]
    config = merge_config(RunConfig(method=method), {"model": {"head": head}, "schedule": {"batch_size": batch, "threads": threads}})
    plan = resolve_plan(config, data_root, None)
    space = plan.steps[0]
    model = SegmentationNet(config.model, space.num_classes)
    method = make_method(config.method, config.options)
    ctx = StepContext(space, None, None, torch.Generator().manual_seed(0))
    data = step_dataset(plan, 0)
    settings = engine.TrainSettings(1, batch, 0.01, 0.9, 1e-4, 0.9, 1.0, 0, config.schedule.loss_stride)
    engine.to_training_layout(model)
    optimizer = build_optimizer(model, model.ball_parameters(), config.model.curvature, 0.01, 0.9, 1e-4)
    model.train()
    rng = np.random.default_rng(0)

    def iterate() -> None:
        indices = rng.choice(len(data), size=batch, replace=False)
        engine._iteration(model, model, method, ctx, data, indices, optimizer, settings)

    return iterate


def measure_memory(variant: str, args) -> float:
    """Peak RSS in MB of a fresh process that warms up and runs ``args.iterations`` iterations."""
    cmd = [sys.executable, __file__, "--data", str(args.data), "--threads", str(args.threads), "--batch", str(args.batch),
           "--iterations", str(args.iterations), "--memory-of", variant]
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    return float(out.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, required=True, help="a synthetic (or Cityscapes) dataset folder")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--batch", type=int, default=8)
    parser.add_argument("--iterations", type=int, default=5, help="iterations per variant per round")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--warmup", type=int, default=3)
    parser.add_argument("--json", type=Path)
    parser.add_argument("--memory-of", choices=list(VARIANTS), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.memory_of:
        step = make_iteration(args.memory_of, args.data, args.threads, args.batch)
        for _ in range(args.warmup + args.iterations):
            step()
        print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)
        return
    steps = {name: make_iteration(name, args.data, args.threads, args.batch) for name in VARIANTS}
    for step in steps.values():
        for _ in range(args.warmup):
            step()
    times: dict[str, list[float]] = {name: [] for name in VARIANTS}
    for _ in range(args.rounds):
        for name, step in steps.items():
            start = time.perf_counter()
            for _ in range(args.iterations):
                step()
            times[name].append((time.perf_counter() - start) / args.iterations)
    medians = {name: statistics.median(values) for name, values in times.items()}
    memory = {name: measure_memory(name, args) for name in VARIANTS}
    result = {
        "crop": [128, 256], "batch": args.batch, "threads": args.threads, "rounds": args.rounds, "iterations_per_round": args.iterations,
        "seconds_per_iteration": times, "median_seconds_per_iteration": medians,
        "images_per_second": {name: args.batch / t for name, t in medians.items()},
        "peak_rss_mb": memory, "topics_over_flat_ce": medians["topics"] / medians["flat_ce"],
        "targets": {"images_per_second": 30, "peak_rss_mb": 2048, "topics_over_flat_ce": 1.25},
        "load_average": os.getloadavg(), "torch": torch.__version__,
    }
    for name in VARIANTS:
        print(f"{name:8s} {result['images_per_second'][name]:6.1f} img/s  (median of {args.rounds} rounds)  peak RSS {memory[name]:7.0f} MB")
    print(f"TOPICS step time / flat CE step time: {result['topics_over_flat_ce']:.3f}  (target <= 1.25)")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
