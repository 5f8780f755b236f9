"""onnxruntime session settings against the runtime's own (``topics.onnx_session``), end to end.

Variants: the runtime's settings (twice, as the noise control), graph optimisation at the
extended and basic levels instead of all, intra-op thread spinning off, denormals flushed to
zero. One 256x512 image, the variants interleaved round by round, medians.

    .venv/bin/python benchmarks/session_options.py runs/demo/topics-14-1.onnx --json benchmarks/results/session_options.json
"""

from __future__ import annotations

import argparse
import json
import statistics
from pathlib import Path

import numpy as np
import onnxruntime as ort

from topics.onnx_session import session_options
from topics.timing import interleaved_times


def variant_options(name: str, threads: int) -> ort.SessionOptions:
    options = session_options(threads)
    if name == "extended":
        options.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_EXTENDED
    elif name == "basic":
        options.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_BASIC
    elif name == "no-spinning":
        options.add_session_config_entry("session.intra_op.allow_spinning", "0")
    elif name == "denormals-zero":
        options.add_session_config_entry("session.set_denormal_as_zero", "1")
    return options


VARIANTS = ("runtime", "runtime-again", "extended", "basic", "no-spinning", "denormals-zero")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("models", type=Path, nargs="+")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--rounds", type=int, default=11)
    parser.add_argument("--runs", type=int, default=10)
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    image = np.random.default_rng(0).integers(0, 256, (1, 256, 512, 3), dtype=np.uint8)
    result = {}
    for model in args.models:
        sessions = {name: ort.InferenceSession(str(model), variant_options(name, args.threads), providers=["CPUExecutionProvider"])
                    for name in VARIANTS}
        calls = {name: (lambda s=session: s.run(None, {"image": image})) for name, session in sessions.items()}
        medians = {name: statistics.median(times) for name, times in interleaved_times(calls, args.rounds, args.runs).items()}
        result[str(model)] = {name: {"ms": ms, "vs_runtime": ms / medians["runtime"]} for name, ms in medians.items()}
        for name, row in result[str(model)].items():
            print(f"{model.name:24s} {name:15s} {row['ms']:6.2f} ms  {row['vs_runtime']:.3f}x")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"threads": args.threads, "rounds": args.rounds, "runs": args.runs, "models": result}, indent=1))


if __name__ == "__main__":
    main()
