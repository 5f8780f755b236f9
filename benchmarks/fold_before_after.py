"""Benchmark: the exported graph with ``export/fold.py`` of a git revision against the working tree's, timed interleaved.

The folded head and the decision are all that ``fold.py`` writes, so the body (and its weights) is
the same in both exports. Models: random weights (latency does not depend on them) over the
Cityscapes H2 and H6 trees (20 classes; 26 and 36 nodes, depth 2 and 6) and ``latency_depth``'s
generated trees over 112 classes, a depth-4 one (151 nodes) and a depth-10 one (150 nodes); and,
with ``--checkpoint``, trained checkpoints exported through ``export_checkpoint`` (parity gate on
the val images of ``--data``) and, with ``--int8``, their INT8 copies (``quantize_model``, default
settings, calibrated and scored on ``--data``). All run on one random 256x512 image, round by
round; medians. Reported: end-to-end latency, the depth and class-count ratios (H6 and 112
classes ÷ H2), INT8 ÷ FP32, and how many pixels' labels and hierarchy nodes agree between the two
exports.

    .venv/bin/python benchmarks/fold_before_after.py --before b5c7bf3 --checkpoint runs/demo/topics-14-1/step5.pt \
        --data runs/demo/data --int8 --json benchmarks/results/fold_before_after.json
"""

from __future__ import annotations

import argparse
import contextlib
import importlib.util
import inspect
import json
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path
from unittest import mock

import numpy as np
import torch

from topics.export import exporter
from topics.export.decode_plan import plan_decode
from topics.export.quantize import quantize_model
from topics.onnx_session import cpu_session
from topics.runtime.bench import environment
from topics.taxonomy import load_taxonomy
from topics.timing import interleaved_times
from topics.trainer.config import ModelConfig
from topics.trainer.decision import DecisionRule
from topics.trainer.model import SegmentationNet

sys.path.insert(0, str(Path(__file__).parent))
from latency_depth import generated_tree, one_task_step  # noqa: E402

REPO = Path(__file__).resolve().parents[1]


def fold_at(revision: str, folder: Path):
    """``export/fold.py`` of ``revision`` as a module of its own."""
    source = subprocess.run(["git", "-C", str(REPO), "show", f"{revision}:export/fold.py"], check=True, capture_output=True, text=True).stdout
    path = folder / "fold_before.py"
    path.write_text(source, encoding="utf-8")
    spec = importlib.util.spec_from_file_location("fold_before", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def folded_by(fold):
    """A context in which ``exporter`` writes the head and decision of ``fold`` (None: the working tree's)."""
    if fold is None:
        return contextlib.nullcontext()
    replaced = {name: getattr(fold, name) for name in ("GraphBuilder", "decision", "euclidean_head", "hyperbolic_head")}
    if "periodic_stride" not in inspect.signature(fold.decision).parameters:  # revisions before the periodic blend
        replaced["decision"] = lambda *args, periodic_stride=None: fold.decision(*args)
    return mock.patch.multiple(exporter, **replaced)


def export_with(fold, model, step, plan) -> bytes:
    """``exporter.build_onnx`` with the head and decision of ``fold``."""
    with folded_by(fold):
        return exporter.build_onnx(model, step, plan, None).SerializeToString()


def random_models(names: tuple[str, ...] = ("h2", "h6", "depth4-112", "depth10-150")):
    """(name, model, step, plan) of the random-weight trees of ``names``."""
    trees = {"h2": lambda: load_taxonomy("h2", "cityscapes"), "h6": lambda: load_taxonomy("h6", "cityscapes"),
             "depth4-112": lambda: generated_tree(4, round(1.35 * 112), 3, 111), "depth10-150": lambda: generated_tree(10, 150, 2)}
    for name in names:
        tree = trees[name]()
        step = one_task_step(tree)
        torch.manual_seed(0)
        yield name, SegmentationNet(ModelConfig(), step.num_classes).eval(), step, plan_decode(step, 0.5, DecisionRule.PATH_SUM)


def export_checkpoint_with(fold, checkpoint: Path, out: Path, data: Path, int8: bool) -> list[tuple[str, Path]]:
    """The gated export of ``checkpoint`` (and its INT8 copy) with the head and decision of ``fold``."""
    with folded_by(fold):
        exporter.export_checkpoint(checkpoint, out, exporter.ExportConfig(), data)
    files = [("FP32", out)]
    if int8:
        quantize_model(out, out.with_suffix(".int8.onnx"), data, data=data)
        files.append(("INT8", out.with_suffix(".int8.onnx")))
    return files


def build_sessions(args, image: np.ndarray) -> tuple[dict, dict]:
    """Every model exported both ways, as sessions named "MODEL before|after", and the share of
    ``image``'s pixels whose labels and hierarchy nodes agree between the two."""
    sessions, agreement = {}, {}

    def add(name: str, pair: dict) -> None:
        (labels_a, _, hierarchy_a), (labels_b, _, hierarchy_b) = (s.run(None, {"image": image}) for s in pair.values())
        agreement[name] = {"labels": float((labels_a == labels_b).mean()), "hierarchy": float((hierarchy_a == hierarchy_b).mean())}
        sessions.update(pair)

    with tempfile.TemporaryDirectory() as folder:
        before = fold_at(args.before, Path(folder))
        for name, model, step, plan in random_models():
            add(name, {f"{name} {label}": cpu_session(export_with(fold, model, step, plan), args.threads)
                       for label, fold in (("before", before), ("after", None))})
        for index, path in enumerate(args.checkpoint):
            exports = {label: export_checkpoint_with(fold, path, Path(folder) / f"{label}{index}.onnx", args.data, args.int8)
                       for label, fold in (("before", before), ("after", None))}
            for kind in range(len(exports["after"])):
                name = f"{path} {exports['after'][kind][0]}"
                add(name, {f"{name} {label}": cpu_session(files[kind][1], args.threads) for label, files in exports.items()})
    return sessions, agreement


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--before", required=True, help="git revision whose export/fold.py is the 'before'")
    parser.add_argument("--checkpoint", type=Path, action="append", default=[])
    parser.add_argument("--data", type=Path, help="dataset of the checkpoints (parity gate, INT8 calibration and scoring)")
    parser.add_argument("--int8", action="store_true", help="also time the checkpoints' INT8 copies")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--rounds", type=int, default=15)
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    if args.checkpoint and args.data is None:
        parser.error("--checkpoint needs --data")
    image = np.random.default_rng(0).integers(0, 256, (1, 256, 512, 3), dtype=np.uint8)
    sessions, agreement = build_sessions(args, image)
    times = interleaved_times({name: (lambda s=s: s.run(None, {"image": image})) for name, s in sessions.items()}, args.rounds, args.runs)
    medians = {name: statistics.median(values) for name, values in times.items()}
    for name, value in medians.items():
        print(f"{name:56s} {value:8.2f} ms")
    ratios = {label: {tree: medians[f"{tree} {label}"] / medians[f"h2 {label}"] for tree in ("h6", "depth4-112", "depth10-150")}
              for label in ("before", "after")}
    for label, row in ratios.items():
        print(f"{label}: " + ", ".join(f"{tree} / h2 = {value:.3f}" for tree, value in row.items()))
    speedups = {f"{path} {label}": medians[f"{path} FP32 {label}"] / medians[f"{path} INT8 {label}"]
                for path in args.checkpoint for label in ("before", "after") if args.int8}
    for name, value in speedups.items():
        print(f"{name}: INT8 {value:.2f}x faster than FP32")
    for name, row in agreement.items():
        print(f"{name}: before and after agree on {100 * row['labels']:.3f} % of labels, {100 * row['hierarchy']:.3f} % of hierarchy nodes")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"before": args.before, "size": [256, 512], "threads": args.threads, "rounds": args.rounds,
                                         "runs": args.runs, "environment": environment(), "median_ms": medians, "vs_h2": ratios,
                                         "int8_speedup": speedups, "agreement": agreement, "all_ms": times}, indent=1))


if __name__ == "__main__":
    main()
