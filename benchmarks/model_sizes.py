"""Model-size presets (``topics-train --model-size``): the accuracy-latency trade-off an edge user picks from.

For each preset: parameters, GFLOP at 256x512, FP32 and INT8 end-to-end latency (onnxruntime,
2 threads, the six models interleaved round by round, medians), and the all-class mIoU of the
FP32 and INT8 exports on val after TOPICS 14-1 on the demo data at 40 + 16 epochs (seed 0).
Each preset trains in its own run folder under ``--out`` (resumable; a finished run is reused).

    .venv/bin/python benchmarks/model_sizes.py --data runs/demo/data --out runs/model-sizes \\
        --report benchmarks/results/model_sizes.md
"""

from __future__ import annotations

import argparse
import math
import statistics
import subprocess
import sys
from pathlib import Path

import numpy as np
import torch

from topics.export.decode_plan import plan_decode
from topics.export.exporter import ExportConfig, export_checkpoint
from topics.export.quantize import QuantConfig, quantize_model
from topics.export.reference import ReferencePipeline
from topics.onnx_session import cpu_session
from topics.runtime.bench import environment
from topics.runtime.evaluate import evaluate_model
from topics.timing import interleaved_times
from topics.trainer.checkpoint import Checkpoint
from topics.trainer.choices import ModelSize

sys.path.insert(0, str(Path(__file__).resolve().parent))
from report_files import write_report  # noqa: E402  (shared by the benchmark scripts)

SIZE = (256, 512)


def train(size: ModelSize, args: argparse.Namespace) -> Path:
    """The preset's last-step checkpoint (topics-train resumes or skips finished steps)."""
    out = args.out / size.value
    cmd = [str(Path(sys.executable).parent / "topics-train"), "--data", str(args.data), "--out", str(out), "--protocol", "14-1",
           "--taxonomy", "h6", "--epochs-base", str(args.epochs_base), "--epochs-incremental", str(args.epochs_incremental),
           "--seed", str(args.seed), "--model-size", size.value, "--threads", str(args.threads)]
    subprocess.run(cmd, check=True)
    return max(out.glob("step[0-9].pt"), key=lambda p: int(p.stem[4:]))


def cost(checkpoint: Path) -> dict:
    """Parameters and FLOPs (x2 per multiply-add) of the deployed pipeline on one 256x512 image."""
    from torch.utils.flop_counter import FlopCounterMode

    trained = Checkpoint.load(checkpoint)
    model = trained.build_model().eval()
    pipeline = ReferencePipeline(model, plan_decode(trained.class_space(), 0.5, trained.method().decision_rule))
    with FlopCounterMode(display=False) as counter:
        pipeline(torch.zeros(1, *SIZE, 3, dtype=torch.uint8))
    return {"parameters": sum(p.numel() for p in model.parameters()), "gflop": counter.get_total_flops() / 1e9,
            "config": trained.config.to_dict()["model"]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, required=True, help="the make-demo dataset")
    parser.add_argument("--out", type=Path, required=True, help="run folders and exports, one per preset")
    parser.add_argument("--epochs-base", type=int, default=40)
    parser.add_argument("--epochs-incremental", type=int, default=16)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--rounds", type=int, default=7)
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--report", type=Path)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    rows: dict[str, dict] = {}
    sessions = {}
    for size in ModelSize:
        checkpoint = train(size, args)
        fp32, int8 = args.out / f"{size.value}.onnx", args.out / f"{size.value}.int8.onnx"
        export_checkpoint(checkpoint, fp32, ExportConfig(parity_images=2), args.data)
        quantize_model(fp32, int8, args.data, QuantConfig(max_miou_drop=math.inf))
        rows[size.value] = {**cost(checkpoint), "miou_all": {name: evaluate_model(path, args.data, "val", args.threads)["miou_all"]
                                                             for name, path in (("fp32", fp32), ("int8", int8))}}
        sessions[f"{size.value}/fp32"], sessions[f"{size.value}/int8"] = cpu_session(fp32, args.threads), cpu_session(int8, args.threads)
    image = np.random.default_rng(0).integers(0, 256, (1, *SIZE, 3), dtype=np.uint8)
    calls = {name: (lambda s=session: s.run(None, {"image": image})) for name, session in sessions.items()}
    times = interleaved_times(calls, args.rounds, args.runs)
    for size, row in rows.items():
        row["latency_ms"] = {kind: statistics.median(times[f"{size}/{kind}"]) for kind in ("fp32", "int8")}
    lines = ["| preset | parameters | GFLOP at 256×512 | FP32 ms | INT8 ms | mIoU all FP32 | mIoU all INT8 |", "|---|---|---|---|---|---|---|"]
    for size, row in rows.items():
        lines.append(f"| {size} | {row['parameters'] / 1e6:.2f} M | {row['gflop']:.2f} | {row['latency_ms']['fp32']:.1f} | "
                     f"{row['latency_ms']['int8']:.1f} | {row['miou_all']['fp32']:.2f} | {row['miou_all']['int8']:.2f} |")
    table = "\n".join(lines)
    print(table)
    if args.report:
        env = environment()
        text = (f"TOPICS 14-1 on the demo data, {args.epochs_base} + {args.epochs_incremental} epochs, seed {args.seed}; latency: "
                f"onnxruntime {env['onnxruntime']} on {env['cpu']}, {args.threads} threads, 256×512, median of {args.rounds} interleaved rounds of {args.runs} runs; "
                f"mIoU: all classes after the last step on val (100 images), FP32 and INT8 exports through the runtime.\n\n{table}\n")
        write_report(args.report, "Model-size presets", text, {"presets": rows, "rounds": times, "environment": env})


if __name__ == "__main__":
    main()
