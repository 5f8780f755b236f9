"""Benchmark: trained checkpoints through the deployment path, side by side.

Each checkpoint is exported (the parity gate against PyTorch on its own dataset's val images),
profiled by stage with ``benchmark_model`` (what ``topics-bench`` reports) and timed end to end at
the same input size, every model interleaved round by round with the others. The first model is
the reference of the ratios. Used for the trained 146-node Mapillary model beside the Cityscapes
H6 model (issue 14):

    .venv/bin/python benchmarks/trained_deployment.py \\
        --model cityscapes-h6=runs/cs/topics_7-18h_s0/step1.pt:runs/cs/data \\
        --model mapillary-h6=runs/paper-mapillary/runs/topics_39-21h_s0/step4.pt:runs/paper-mapillary/data \\
        --out runs/deploy --report benchmarks/results/trained_deployment.md
"""

from __future__ import annotations

import argparse
import json
import statistics
from pathlib import Path

import numpy as np

from topics.export.exporter import ExportConfig, export_checkpoint
from topics.onnx_session import cpu_session
from topics.runtime.bench import benchmark_model, environment
from topics.runtime.profile import STAGE_LABELS
from topics.timing import interleaved_times

DECISION_STAGES = ("hierarchy", "output")
"""The decision stage of issue 12: hierarchy + restricted upsampling + argmax + output maps."""


def parse_model(text: str) -> tuple[str, Path, Path]:
    """``NAME=CHECKPOINT:DATA`` -> (name, checkpoint, dataset folder)."""
    name, sep, rest = text.partition("=")
    checkpoint, sep2, data = rest.rpartition(":")
    if not (sep and sep2 and name and checkpoint and data):
        raise SystemExit(f"--model {text!r}: expected NAME=CHECKPOINT:DATA")
    return name, Path(checkpoint), Path(data)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", action="append", required=True, help="NAME=CHECKPOINT:DATA (repeat; the first is the reference)")
    parser.add_argument("--out", type=Path, required=True, help="folder for the exported models and the JSON")
    parser.add_argument("--report", type=Path, help="also write a Markdown table here")
    parser.add_argument("--size", default="256x512")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--rounds", type=int, default=7)
    parser.add_argument("--runs", type=int, default=5)
    args = parser.parse_args()
    height, width = (int(v) for v in args.size.split("x"))
    args.out.mkdir(parents=True, exist_ok=True)
    models = [parse_model(text) for text in args.model]
    rows: dict[str, dict] = {}
    for name, checkpoint, data in models:
        onnx_path = args.out / f"{name}.onnx"
        _, parity = export_checkpoint(checkpoint, onnx_path, ExportConfig(), data)
        print(f"{name}: {parity.summary()}")
        bench = benchmark_model(onnx_path, args.threads, size=(height, width))
        rows[name] = {"checkpoint": str(checkpoint), "data": str(data), "onnx": str(onnx_path), "parity": parity.to_dict(),
                      "classes": bench["classes"], "nodes": bench["nodes"], "size_mb": bench["size_mb"],
                      "profile_per_stage_ms": bench["profile"]["per_stage_ms"], "profile_per_op_type_ms": bench["profile"]["per_op_type_ms"]}
    image = np.random.default_rng(0).integers(0, 256, (1, height, width, 3), dtype=np.uint8)
    sessions = {name: cpu_session(Path(row["onnx"]), args.threads) for name, row in rows.items()}
    calls = {name: (lambda s=session: s.run(["labels"], {"image": image})) for name, session in sessions.items()}
    times = interleaved_times(calls, args.rounds, args.runs)
    reference = models[0][0]
    for name, row in rows.items():
        row["end_to_end_ms"] = statistics.median(times[name])
        row["end_to_end_all_ms"] = times[name]
        stages = row["profile_per_stage_ms"]
        row["decision_share"] = sum(stages.get(s, 0.0) for s in DECISION_STAGES) / sum(stages.values())
    for row in rows.values():
        row["end_to_end_vs_reference"] = row["end_to_end_ms"] / rows[reference]["end_to_end_ms"]
    result = {"size": [height, width], "threads": args.threads, "rounds": args.rounds, "runs_per_round": args.runs,
              "reference": reference, "environment": environment(), "models": rows}
    (args.out / "trained_deployment.json").write_text(json.dumps(result, indent=1))
    table = markdown(result)
    print(table)
    if args.report:
        args.report.parent.mkdir(parents=True, exist_ok=True)
        args.report.write_text(table)
        args.report.with_suffix(".json").write_text(json.dumps(result, indent=1))


def markdown(result: dict) -> str:
    rows = result["models"]
    stages = [s for s in STAGE_LABELS if any(s in r["profile_per_stage_ms"] for r in rows.values())]
    head = "| model | classes | nodes | parity (labels) | end to end ms | ÷ " + result["reference"] + " | " + " | ".join(STAGE_LABELS[s] + " ms" for s in stages) + " | decision share |"
    lines = [head, "|" + "---|" * (7 + len(stages))]
    for name, r in rows.items():
        per = r["profile_per_stage_ms"]
        lines.append(f"| {name} | {r['classes']} | {r['nodes']} | {100 * r['parity']['label_agreement']:.3f} % | {r['end_to_end_ms']:.2f} | "
                     f"{r['end_to_end_vs_reference']:.3f} | " + " | ".join(f"{per.get(s, 0.0):.2f}" for s in stages) + f" | {100 * r['decision_share']:.1f} % |")
    env = result["environment"]
    return (f"# Trained models through the deployment path\n\n"
            f"Input {result['size'][0]}×{result['size'][1]}, onnxruntime {env['onnxruntime']}, {result['threads']} threads, {env['cpu']}; "
            f"end to end: median of {result['rounds']} interleaved rounds of {result['runs_per_round']} runs; stage columns: "
            f"kernel time per run under onnxruntime's profiler (slower than the steady state). Decision share: hierarchy + "
            f"upsample/argmax over all kernel time.\n\n" + "\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
