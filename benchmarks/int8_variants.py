"""Benchmark: which INT8 copy pays on this CPU, and where its time goes.

One trained checkpoint is exported (FP32, dynamic shapes) and quantised several ways
(``QuantConfig``: U8S8 or S8S8, per-channel or per-tensor weights, 7-bit weight range or not), all
calibrated on the same training images. For each copy: the op types onnxruntime actually runs after
its graph optimisations (QLinearConv, NCHWc Conv, the Q/DQ left over), kernel time per stage and op
type under the profiler, end-to-end latency (every model interleaved round by round with the
others, medians) and mIoU on the val split. The FP32 profile also gives the ceiling the FP32 stages
put on any INT8 copy: total / (head + hierarchy + output), the speedup if the quantised part cost
nothing.

    .venv/bin/python benchmarks/int8_variants.py --checkpoint runs/cs/topics_7-18h_s0/step1.pt --data runs/cs/data \\
        --out runs/int8 --report benchmarks/results/int8_variants.md
"""

from __future__ import annotations

import argparse
import collections
import dataclasses
import json
import math
import statistics
import tempfile
from pathlib import Path

import numpy as np
import onnx
import onnxruntime as ort

from topics.export.exporter import ExportConfig, export_checkpoint
from topics.export.quantize import QuantConfig, quantize_model
from topics.onnx_session import cpu_session, session_options
from topics.runtime.bench import benchmark_model, environment
from topics.timing import interleaved_times

VARIANTS = {
    "u8s8 per-channel (default)": QuantConfig(),
    "u8s8 per-channel 7-bit": QuantConfig(reduce_range=True),
    "u8s8 per-tensor": QuantConfig(per_channel=False),
    "s8s8 per-channel": QuantConfig(activations="s8"),
}
FP32_KEPT = ("head", "hierarchy", "output")


def executed_op_types(path: Path, threads: int) -> dict[str, int]:
    """Op types (with their domain) of the graph onnxruntime runs after its optimisations."""
    with tempfile.TemporaryDirectory() as tmp:
        options = session_options(threads)
        options.optimized_model_filepath = str(Path(tmp) / "optimized.onnx")
        ort.InferenceSession(str(path), options, providers=["CPUExecutionProvider"])
        graph = onnx.load(options.optimized_model_filepath).graph
    counts = collections.Counter(f"{n.domain}:{n.op_type}" if n.domain else n.op_type for n in graph.node)
    return dict(counts.most_common())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--checkpoint", type=Path, required=True)
    parser.add_argument("--data", type=Path, required=True, help="dataset: train images calibrate, val images score")
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--report", type=Path, help="also write a Markdown summary here (and its .json)")
    parser.add_argument("--size", default="256x512")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--rounds", type=int, default=7)
    parser.add_argument("--runs", type=int, default=5)
    args = parser.parse_args()
    height, width = (int(v) for v in args.size.split("x"))
    args.out.mkdir(parents=True, exist_ok=True)
    fp32 = args.out / "fp32.onnx"
    export_checkpoint(args.checkpoint, fp32, ExportConfig(parity_images=2), args.data)
    paths = {"fp32": fp32}
    rows: dict[str, dict] = {"fp32": {}}
    for index, (name, config) in enumerate(VARIANTS.items()):
        path = args.out / f"int8_{index}.onnx"
        report = quantize_model(fp32, path, args.data, dataclasses.replace(config, max_miou_drop=math.inf), args.data)
        paths[name] = path
        rows[name] = {"quantization": report["quantization"], "miou": report["miou"]["int8"], "miou_drop_pp": report["miou_drop_pp"]}
        rows["fp32"]["miou"] = report["miou"]["fp32"]
        print(f"{name}: mIoU {report['miou']['fp32']:.2f} -> {report['miou']['int8']:.2f} %")
    for name, path in paths.items():
        profile = benchmark_model(path, args.threads, runs=5, size=(height, width))["profile"]
        rows[name].update({"onnx": str(path), "executed_op_types": executed_op_types(path, args.threads),
                           "profile_per_stage_ms": profile["per_stage_ms"], "profile_per_op_type_ms": profile["per_op_type_ms"]})
    image = np.random.default_rng(0).integers(0, 256, (1, height, width, 3), dtype=np.uint8)
    sessions = {name: cpu_session(path, args.threads) for name, path in paths.items()}
    times = interleaved_times({name: (lambda s=s: s.run(["labels"], {"image": image})) for name, s in sessions.items()}, args.rounds, args.runs)
    for name, row in rows.items():
        row["end_to_end_ms"] = statistics.median(times[name])
        row["end_to_end_all_ms"] = times[name]
        row["speedup_vs_fp32"] = statistics.median(times["fp32"]) / row["end_to_end_ms"]
    stages = rows["fp32"]["profile_per_stage_ms"]
    kept = sum(stages.get(s, 0.0) for s in FP32_KEPT)
    result = {"checkpoint": str(args.checkpoint), "size": [height, width], "threads": args.threads, "rounds": args.rounds,
              "runs_per_round": args.runs, "environment": environment(), "cpu_flags": cpu_flags(),
              "fp32_kept_stage_share": kept / sum(stages.values()), "speedup_ceiling": sum(stages.values()) / kept, "models": rows}
    table = markdown(result)
    print(table)
    (args.out / "int8_variants.json").write_text(json.dumps(result, indent=1))
    if args.report:
        args.report.parent.mkdir(parents=True, exist_ok=True)
        args.report.write_text(table)
        args.report.with_suffix(".json").write_text(json.dumps(result, indent=1))


def cpu_flags() -> list[str]:
    """The SIMD features the integer kernels depend on, as /proc/cpuinfo lists them."""
    wanted = ("avx2", "fma", "avx512f", "avx512_vnni", "avx512bw", "avx_vnni", "amx_int8", "amx_bf16")
    try:
        flags = next(line for line in Path("/proc/cpuinfo").read_text().splitlines() if line.startswith("flags")).split()
    except (OSError, StopIteration):
        return []
    return [f for f in wanted if f in flags]


def markdown(result: dict) -> str:
    rows = result["models"]
    stage_names = [s for s in ("preprocess", "backbone", "decoder", "head", "hierarchy", "output", "other")
                   if any(s in r["profile_per_stage_ms"] for r in rows.values())]
    lines = ["| model | end to end ms | × FP32 | val mIoU | drop pp | " + " | ".join(f"{s} ms" for s in stage_names) + " | integer convs run as |",
             "|" + "---|" * (6 + len(stage_names))]
    for name, r in rows.items():
        ops = r["executed_op_types"]
        convs = ", ".join(f"{n} {op}" for op, n in ops.items() if "Conv" in op)
        drop = f"{r['miou_drop_pp']:+.2f}" if "miou_drop_pp" in r else "–"
        lines.append(f"| {name} | {r['end_to_end_ms']:.2f} | {r['speedup_vs_fp32']:.2f} | {r['miou']:.2f} | {drop} | "
                     + " | ".join(f"{r['profile_per_stage_ms'].get(s, 0.0):.2f}" for s in stage_names) + f" | {convs} |")
    env = result["environment"]
    return (f"# INT8 variants\n\n{env['cpu']} ({', '.join(result['cpu_flags']) or 'no listed SIMD flags'}), onnxruntime {env['onnxruntime']}, "
            f"{result['threads']} threads, input {result['size'][0]}×{result['size'][1]}; end to end: median of {result['rounds']} "
            f"interleaved rounds of {result['runs_per_round']} runs; stage columns: kernel time under the profiler. mIoU on the val split. "
            f"The FP32 stages every INT8 copy keeps (head, hierarchy, output) are {100 * result['fp32_kept_stage_share']:.1f} % of the FP32 "
            f"kernel time: no INT8 copy can be more than {result['speedup_ceiling']:.2f}× faster.\n\n" + "\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
