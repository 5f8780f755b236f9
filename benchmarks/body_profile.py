"""Benchmark: where the body's time goes against the roofline, convolution by convolution.

For an exported FP32 model: every Conv's FLOPs (2 per multiply-accumulate, from the output shapes
of one run), its kernel time under onnxruntime's profiler (the NCHWc convolutions onnxruntime
fuses keep the original node names), and the FLOP/s of each kind of convolution (kernel size,
dilation, stride) against an in-run 3x3 convolution microbenchmark (``runtimes.py``'s: 256->256
on 64x64, the same MLAS kernels and threads; its median is timed in rounds interleaved with the
profiled runs). The rest of the kernel time is listed by stage and op type (layout reorders,
Resize, the decision stage's elementwise ops).

    .venv/bin/python benchmarks/body_profile.py runs/demo/topics-14-1.onnx --report benchmarks/results/body_profile.md
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

import numpy as np
import onnx
import onnxruntime as ort

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from int8_variants import cpu_flags  # noqa: E402
from report_files import write_report  # noqa: E402
from runtimes import conv_microbenchmark  # noqa: E402

from topics.onnx_session import cpu_session  # noqa: E402
from topics.runtime.bench import environment  # noqa: E402
from topics.runtime.profile import node_kernel_ms, stage_of  # noqa: E402


def conv_flops(model: onnx.ModelProto, feed: dict) -> dict[str, dict]:
    """name -> {flops, kind} of every Conv, from its output shape in one run of ``model``."""
    convs = [node for node in model.graph.node if node.op_type == "Conv"]
    weights = {t.name: tuple(t.dims) for t in model.graph.initializer}
    probe = onnx.ModelProto()
    probe.CopyFrom(model)
    known = {o.name for o in probe.graph.output}
    probe.graph.output.extend(onnx.ValueInfoProto(name=node.output[0]) for node in convs if node.output[0] not in known)
    session = cpu_session(probe.SerializeToString(), 1)
    names = [o.name for o in session.get_outputs()]
    shapes = dict(zip(names, (value.shape for value in session.run(names, feed))))
    out = {}
    for node in convs:
        attributes = {a.name: onnx.helper.get_attribute_value(a) for a in node.attribute}
        c_out, c_in_per_group, *kernel = weights[node.input[1]]
        _, _, height, width = shapes[node.output[0]]
        dilation = max(attributes.get("dilations", [1]))
        stride = max(attributes.get("strides", [1]))
        kind = f"{'x'.join(map(str, kernel))} conv" + (f", dilation {dilation}" if dilation > 1 else "") + \
            (f", stride {stride}" if stride > 1 else "") + (", depthwise" if attributes.get("group", 1) > 1 else "")
        out[node.name] = {"flops": 2.0 * c_out * c_in_per_group * int(np.prod(kernel)) * height * width, "kind": kind}
    return out


FUSABLE = {"Relu", "Add", "Sum", "Clip", "LeakyRelu", "Sigmoid", "HardSigmoid"}


def profile_aliases(model: onnx.ModelProto) -> dict[str, str]:
    """Profile node name -> Conv node name. onnxruntime names a fused NCHWc convolution after the
    tensor it writes plus ``_nchwc``: the Conv's own output, or that of the activation or sum it
    absorbed (a consumer output shared by two convolutions, a residual Add, stays unmatched)."""
    consumers: dict[str, list] = defaultdict(list)
    for node in model.graph.node:
        for name in node.input:
            consumers[name].append(node)
    claims: dict[str, set] = defaultdict(set)
    for node in model.graph.node:
        if node.op_type != "Conv":
            continue
        for alias in (node.name, node.output[0], f"{node.output[0]}_nchwc"):
            claims[alias].add(node.name)
        for consumer in consumers[node.output[0]]:
            if consumer.op_type in FUSABLE:
                claims[f"{consumer.output[0]}_nchwc"].add(node.name)
                claims[consumer.output[0]].add(node.name)
    return {alias: next(iter(names)) for alias, names in claims.items() if len(names) == 1}


def profiled_kernel_ms(model_bytes: bytes, feed: dict, threads: int, runs: int, folder: Path) -> dict[str, tuple[str, float]]:
    """node name -> (op type, mean kernel ms per run) under onnxruntime's profiler, after one warm-up run."""
    session = cpu_session(model_bytes, threads, str(folder / "profile"))  # the runtime's own session settings
    for _ in range(runs + 1):
        session.run(None, feed)
    return node_kernel_ms(session.end_profiling(), skip_runs=1)[0]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("model", type=Path, help="an FP32 model from topics-export")
    parser.add_argument("--size", default="256x512", help="input HxW (a static export must match it)")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--rounds", type=int, default=7, help="profiled rounds, each beside a timed microbenchmark")
    parser.add_argument("--runs", type=int, default=5, help="model runs per round")
    parser.add_argument("--report", type=Path, help="also write a Markdown summary here (and its .json)")
    args = parser.parse_args()
    try:
        model = onnx.load(str(args.model))
        height, width = (int(v) for v in args.size.lower().split("x"))
    except (OSError, ValueError, onnx.onnx_cpp2py_export.checker.ValidationError) as exc:
        raise SystemExit(f"error: cannot read {args.model} or --size {args.size}: {exc}") from None
    feed = {model.graph.input[0].name: np.random.default_rng(0).integers(0, 256, (1, height, width, 3), dtype=np.uint8)}
    flops = conv_flops(model, feed)
    conv, conv_feed, conv_flop_count = conv_microbenchmark(args.threads)
    per_node: dict[str, list[float]] = defaultdict(list)
    ops: dict[str, str] = {}
    micro_ms = []
    model_bytes = model.SerializeToString()
    with tempfile.TemporaryDirectory() as tmp:
        for round_index in range(args.rounds):
            start = time.perf_counter()
            for _ in range(args.runs):
                conv.run(None, conv_feed)
            micro_ms.append((time.perf_counter() - start) * 1000 / args.runs)
            folder = Path(tmp) / str(round_index)
            folder.mkdir()
            for name, (op, ms) in profiled_kernel_ms(model_bytes, feed, args.threads, args.runs, folder).items():
                per_node[name].append(ms)
                ops[name] = op
    peak = conv_flop_count / (statistics.median(micro_ms) / 1000)
    node_ms = {name: statistics.median(values) for name, values in per_node.items()}
    kinds: dict[str, dict] = defaultdict(lambda: {"count": 0, "flops": 0.0, "ms": 0.0})
    other: dict[str, float] = defaultdict(float)
    aliases = profile_aliases(model)
    matched = set()
    for name, ms in node_ms.items():
        conv_name = aliases.get(name) if ops[name] == "Conv" else None
        if conv_name is not None and conv_name not in matched:
            matched.add(conv_name)
            kind = kinds[flops[conv_name]["kind"]]
            kind["count"] += 1
            kind["flops"] += flops[conv_name]["flops"]
            kind["ms"] += ms
        else:
            other[f"{stage_of(name)}: {ops[name]}" + (" (unmatched)" if ops[name] == "Conv" else "")] += ms
    total_ms = sum(node_ms.values())
    conv_ms = sum(k["ms"] for k in kinds.values())
    total_flops = sum(k["flops"] for k in kinds.values())
    missing = sorted(set(flops) - matched)
    result = {
        "model": str(args.model), "size": [height, width], "threads": args.threads, "rounds": args.rounds, "runs_per_round": args.runs,
        "environment": environment(), "cpu_flags": cpu_flags(), "microbenchmark_gflops": peak / 1e9, "kernel_ms": total_ms, "conv_ms": conv_ms,
        "conv_gflop": total_flops / 1e9, "conv_efficiency": (total_flops / (conv_ms / 1000)) / peak if conv_ms else None,
        "model_efficiency": (total_flops / (total_ms / 1000)) / peak, "convs_not_profiled": missing,
        "kinds": {name: {**k, "gflops": k["flops"] / (k["ms"] / 1000) / 1e9 if k["ms"] else None,
                         "efficiency": k["flops"] / (k["ms"] / 1000) / peak if k["ms"] else None} for name, k in kinds.items()},
        "other_ms_by_stage_and_op_type": dict(sorted(other.items(), key=lambda kv: -kv[1])),
    }
    lines = [f"{result['environment'].get('cpu', '')} ({', '.join(result['cpu_flags'])}); onnxruntime {ort.__version__}, {args.threads} threads, input {height}×{width}; "
             f"kernel time under the profiler, median over {args.rounds} rounds of {args.runs} runs; microbenchmark (3×3 conv "
             f"256→256 on 64×64, timed beside each round): {peak / 1e9:.1f} GFLOP/s.", "",
             f"Kernel time {total_ms:.2f} ms, of which convolutions {conv_ms:.2f} ms ({100 * conv_ms / total_ms:.1f} %); "
             f"{total_flops / 1e9:.2f} GFLOP of convolutions. Convolution efficiency (their FLOP/s over the microbenchmark's) "
             f"{result['conv_efficiency']:.2f}; whole-kernel-time efficiency {result['model_efficiency']:.2f}.", "",
             "| convolution kind | count | GFLOP | ms | share of kernel time | GFLOP/s | × microbenchmark |", "|---|---|---|---|---|---|---|"]
    for name, k in sorted(result["kinds"].items(), key=lambda kv: -kv[1]["ms"]):
        lines.append(f"| {name} | {k['count']} | {k['flops'] / 1e9:.3f} | {k['ms']:.2f} | {100 * k['ms'] / total_ms:.1f} % | "
                     f"{k['gflops']:.1f} | {k['efficiency']:.2f} |")
    lines += ["", "| other ops: stage: op type | ms | share of kernel time |", "|---|---|---|"]
    lines += [f"| {op} | {ms:.2f} | {100 * ms / total_ms:.1f} % |" for op, ms in result["other_ms_by_stage_and_op_type"].items() if ms >= 0.01]
    if missing:
        lines += ["", f"Convolutions matched to no profile event (their FLOPs are left out of the table): {', '.join(missing)}."]
    text = "\n".join(lines)
    print(text)
    if args.report:
        write_report(args.report, f"Body profile: {args.model.name}", text, result)


if __name__ == "__main__":
    main()
