"""Benchmark: time to generate the synthetic dataset (target: 1000 images at 256x512 in <= 60 s
on 2 cores, either format). Repeats the generation, reports every run and the median, and writes JSON.

    .venv/bin/python benchmarks/synthetic_generation.py --images 1000 --repeats 3 --json runs/bench/synthetic.json
    .venv/bin/python benchmarks/synthetic_generation.py --format mapillary --json runs/bench/synthetic_mapillary.json
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import tempfile
import time
from pathlib import Path

from topics.data.synthetic import DataFormat, SyntheticConfig, generate_synthetic


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--images", type=int, default=1000)
    parser.add_argument("--height", type=int, default=256)
    parser.add_argument("--width", type=int, default=512)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--format", choices=[f.value for f in DataFormat], default=DataFormat.CITYSCAPES.value)
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    config = SyntheticConfig(train=args.images, val=0, height=args.height, width=args.width, seed=0, format=DataFormat(args.format))
    seconds = []
    for _ in range(args.repeats):
        with tempfile.TemporaryDirectory() as tmp:
            start = time.perf_counter()
            generate_synthetic(Path(tmp) / "data", config, workers=args.workers)
            seconds.append(time.perf_counter() - start)
    result = {
        "images": args.images, "format": args.format, "size": [args.height, args.width], "workers": args.workers, "cpus": os.cpu_count(),
        "seconds": seconds, "median_seconds": statistics.median(seconds), "target_seconds": 60.0,
        "images_per_second": args.images / statistics.median(seconds), "load_average": os.getloadavg(),
    }
    print(f"{args.images} {args.format} images at {args.height}x{args.width} with {args.workers} workers: "
          f"median {result['median_seconds']:.1f} s over {args.repeats} runs ({', '.join(f'{s:.1f}' for s in seconds)}); target <= 60 s")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
