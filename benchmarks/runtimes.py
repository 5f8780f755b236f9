"""Benchmark: one checkpoint on four runtimes, and the efficiency of the onnxruntime model.

Contenders, same checkpoint, same input (256x512 uint8 image), same threads, interleaved rounds:
onnxruntime FP32 (dynamic export), PyTorch eager (the reference pipeline: the model with its own
unfolded hyperbolic head and the same decision, under torch.inference_mode), OpenCV DNN (static
export) and onnxruntime INT8 (static QDQ copy). Target: onnxruntime FP32 >= 3x PyTorch eager.

Efficiency: model FLOP/s (2 FLOPs per multiply-accumulate of every convolution, counted by
torch.utils.flop_counter on the same pipeline, divided by the onnxruntime FP32 median) over the
FLOP/s of an in-run onnxruntime microbenchmark, one 3x3 convolution 256->256 on 64x64 (the same
MLAS kernels and thread pool), timed interleaved with the model. Target >= 0.8.

    .venv/bin/python benchmarks/runtimes.py --checkpoint runs/demo/topics-14-1/step5.pt --data runs/demo/data \\
        --json runs/bench/runtimes.json
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import tempfile
from pathlib import Path

import cv2
import numpy as np
import onnxruntime as ort
import torch
from onnx import TensorProto, helper, numpy_helper

from topics.export.decode_plan import plan_decode
from topics.export.exporter import ExportConfig, export_checkpoint
from topics.export.quantize import QuantConfig, quantize_model
from topics.export.reference import ReferencePipeline
from topics.onnx_session import cpu_session
from topics.runtime.bench import environment
from topics.timing import interleaved_times
from topics.trainer.checkpoint import Checkpoint


def conv_microbenchmark(threads: int) -> tuple[ort.InferenceSession, dict, float]:
    """A single 3x3 Conv 256->256 on (1, 256, 64, 64): the achievable FLOP/s of this machine."""
    weight = np.random.default_rng(0).normal(0, 0.05, (256, 256, 3, 3)).astype(np.float32)
    node = helper.make_node("Conv", ["x", "w"], ["y"], pads=[1, 1, 1, 1])
    graph = helper.make_graph([node], "conv", [helper.make_tensor_value_info("x", TensorProto.FLOAT, [1, 256, 64, 64])],
                              [helper.make_tensor_value_info("y", TensorProto.FLOAT, [1, 256, 64, 64])], [numpy_helper.from_array(weight, "w")])
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 18)])
    model.ir_version = 10
    feed = {"x": np.random.default_rng(1).normal(size=(1, 256, 64, 64)).astype(np.float32)}
    flops = 2.0 * 256 * 256 * 9 * 64 * 64
    return cpu_session(model.SerializeToString(), threads), feed, flops


def model_flops(pipeline: ReferencePipeline, image: torch.Tensor) -> float:
    from torch.utils.flop_counter import FlopCounterMode

    with FlopCounterMode(display=False) as counter:
        pipeline(image)
    return float(counter.get_total_flops())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--checkpoint", type=Path, required=True)
    parser.add_argument("--data", type=Path, required=True, help="synthetic dataset (parity and INT8 calibration images)")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--rounds", type=int, default=7)
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    height, width = 256, 512
    torch.set_num_threads(args.threads)
    cv2.setNumThreads(args.threads)
    with tempfile.TemporaryDirectory() as tmp:
        dynamic, static = Path(tmp) / "m.onnx", Path(tmp) / "static.onnx"
        export_checkpoint(args.checkpoint, dynamic, ExportConfig(parity_images=2), args.data)
        export_checkpoint(args.checkpoint, static, ExportConfig(parity_images=2, static_size=(height, width)), args.data)
        int8_report = quantize_model(dynamic, Path(tmp) / "m.int8.onnx", args.data, QuantConfig(max_miou_drop=math.inf))
        image = np.random.default_rng(0).integers(0, 256, (1, height, width, 3), dtype=np.uint8)
        checkpoint = Checkpoint.load(args.checkpoint)
        pipeline = ReferencePipeline(checkpoint.build_model().eval(), plan_decode(checkpoint.class_space(), 0.5))
        torch_image = torch.from_numpy(image)
        fp32, int8 = cpu_session(dynamic, args.threads), cpu_session(Path(tmp) / "m.int8.onnx", args.threads)
        net = cv2.dnn.readNetFromONNX(str(static))
        outputs = net.getUnconnectedOutLayersNames()
        conv, conv_feed, conv_flops = conv_microbenchmark(args.threads)

        def opencv():
            net.setInput(image)
            net.forward(outputs)

        def eager():
            with torch.inference_mode():
                pipeline(torch_image)

        calls = {"onnxruntime_fp32": lambda: fp32.run(["labels"], {"image": image}), "pytorch_eager": eager, "opencv_dnn": opencv,
                 "onnxruntime_int8": lambda: int8.run(["labels"], {"image": image}), "conv3x3_microbenchmark": lambda: conv.run(None, conv_feed)}
        times = interleaved_times(calls, args.rounds, args.runs)
        flops = model_flops(pipeline, torch_image)
    medians = {name: statistics.median(values) for name, values in times.items()}
    peak = conv_flops / (medians["conv3x3_microbenchmark"] / 1000)
    achieved = flops / (medians["onnxruntime_fp32"] / 1000)
    result = {
        "input": [1, height, width, 3], "threads": args.threads, "rounds": args.rounds, "runs_per_round": args.runs, "environment": environment(),
        "median_ms": medians, "all_ms": times,
        "speedup_vs_pytorch_eager": {name: medians["pytorch_eager"] / medians[name] for name in ("onnxruntime_fp32", "opencv_dnn", "onnxruntime_int8")},
        "int8": {k: v for k, v in int8_report.items() if k != "summary"},
        "efficiency": {"model_gflop": flops / 1e9, "model_gflop_per_s": achieved / 1e9, "conv3x3_gflop_per_s": peak / 1e9,
                       "ratio": achieved / peak, "units": "FLOPs = 2 x multiply-accumulates of convolutions"},
        "targets": {"onnxruntime_fp32_vs_pytorch_eager": 3.0, "efficiency_ratio": 0.8},
    }
    for name in ("onnxruntime_fp32", "pytorch_eager", "opencv_dnn", "onnxruntime_int8"):
        print(f"{name:18s} {medians[name]:8.2f} ms   {medians['pytorch_eager'] / medians[name]:5.2f}x PyTorch eager")
    eff = result["efficiency"]
    print(f"efficiency: model {eff['model_gflop']:.2f} GFLOP at {eff['model_gflop_per_s']:.1f} GFLOP/s / 3x3 conv {eff['conv3x3_gflop_per_s']:.1f} GFLOP/s"
          f" = {eff['ratio']:.2f} (target >= 0.8)")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
