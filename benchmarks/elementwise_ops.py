"""Benchmark: onnxruntime's Asinh and Softplus kernels against the vectorised forms the exporter writes.

The folded head takes asinh of every node's argument at every output-stride cell, and the decision
takes log σ of every logit, so these ops run on (1, nodes, H/8, W/8) maps whose size grows with
the taxonomy. Each variant is a one-input graph; all are timed interleaved on the same values
(normal, σ = 3), medians; the error column is the maximum |difference| from float64 NumPy.

    .venv/bin/python benchmarks/elementwise_ops.py --json benchmarks/results/elementwise_ops.json
"""

from __future__ import annotations

import argparse
import json
import statistics
from pathlib import Path

import numpy as np
from onnx import TensorProto, helper

from topics.export.fold import GraphBuilder, asinh, log_sigmoids
from topics.onnx_session import cpu_session
from topics.timing import interleaved_times

NODES = (36, 146)
"""Cityscapes H6 and Mapillary H6 node counts."""


def one_op_model(build, shape: tuple[int, ...]) -> bytes:
    g = GraphBuilder("op")
    out = build(g, "x")
    graph = helper.make_graph(g.nodes, "op", [helper.make_tensor_value_info("x", TensorProto.FLOAT, list(shape))],
                              [helper.make_tensor_value_info(out, TensorProto.FLOAT, None)], g.initializers)
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 18)])
    model.ir_version = 10
    return model.SerializeToString()


VARIANTS = {
    "Asinh (one op)": (lambda g, x: g.op("Asinh", [x]), np.arcsinh),
    "asinh (exported: Clip, Abs, Mul, Add, Sqrt, Log, Div)": (asinh, np.arcsinh),
    "log σ with Softplus": (lambda g, x: g.op("Sub", [g.op("Min", [x, g.const("zero", np.array(0.0, np.float32))]),
                                                      g.op("Softplus", [g.op("Neg", [g.op("Abs", [x])])])]), lambda v: -np.logaddexp(0, -v)),
    "log σ (exported: Exp, Add, Log)": (lambda g, x: log_sigmoids(g, x, with_negative=False)[0], lambda v: -np.logaddexp(0, -v)),
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--size", default="256x512", help="input size; the maps are at stride 8")
    parser.add_argument("--rounds", type=int, default=9)
    parser.add_argument("--runs", type=int, default=20)
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    height, width = ((int(v) - 1) // 8 + 1 for v in args.size.split("x"))
    result = {"threads": args.threads, "map": [height, width], "rounds": args.rounds, "runs": args.runs, "nodes": {}}
    for nodes in NODES:
        shape = (1, nodes, height, width)
        x = np.random.default_rng(0).normal(0, 3, shape).astype(np.float32)
        sessions = {name: cpu_session(one_op_model(build, shape), args.threads) for name, (build, _) in VARIANTS.items()}
        errors = {name: float(np.abs(sessions[name].run(None, {"x": x})[0] - oracle(x.astype(np.float64))).max())
                  for name, (_, oracle) in VARIANTS.items()}
        times = interleaved_times({name: (lambda s=s: s.run(None, {"x": x})) for name, s in sessions.items()}, args.rounds, args.runs)
        medians = {name: statistics.median(values) for name, values in times.items()}
        result["nodes"][nodes] = {"median_ms": medians, "max_abs_error": errors, "all_ms": times}
        for name in VARIANTS:
            print(f"{nodes:4d} nodes  {name:56s} {medians[name]:7.3f} ms   max error {errors[name]:.1e}")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
