"""Benchmark: exported models timed interleaved, end to end, with the labels they agree on.

For comparing two exports of the same checkpoints (say, before and after a change to the folded
graph): every model runs on the same random 256x512 image, round by round; labels are compared with
the first model of the same file name.

    .venv/bin/python benchmarks/onnx_interleaved.py before/a.onnx before/b.onnx after/a.onnx after/b.onnx --json runs/ab.json
"""

from __future__ import annotations

import argparse
import json
import statistics
from pathlib import Path

import numpy as np

from topics.onnx_session import cpu_session
from topics.runtime.bench import environment
from topics.timing import interleaved_times


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("models", type=Path, nargs="+")
    parser.add_argument("--size", default="256x512")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--rounds", type=int, default=7)
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    height, width = (int(v) for v in args.size.split("x"))
    image = np.random.default_rng(0).integers(0, 256, (1, height, width, 3), dtype=np.uint8)
    sessions = {str(path): cpu_session(path, args.threads) for path in args.models}
    labels = {name: s.run(["labels"], {"image": image})[0] for name, s in sessions.items()}
    first_of_name: dict[str, str] = {}
    agreement = {}
    for path in args.models:
        reference = first_of_name.setdefault(path.name, str(path))
        agreement[str(path)] = float((labels[str(path)] == labels[reference]).mean())
    times = interleaved_times({name: (lambda s=s: s.run(["labels"], {"image": image})) for name, s in sessions.items()}, args.rounds, args.runs)
    medians = {name: statistics.median(values) for name, values in times.items()}
    for name in sessions:
        print(f"{name:48s} {medians[name]:8.2f} ms   labels = {first_of_name[Path(name).name]}: {100 * agreement[name]:.3f} %")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"size": [height, width], "threads": args.threads, "rounds": args.rounds, "runs": args.runs,
                                         "environment": environment(), "median_ms": medians, "label_agreement": agreement,
                                         "all_ms": times}, indent=1))


if __name__ == "__main__":
    main()
