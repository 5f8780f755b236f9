"""Benchmark: joint training (upper bound) vs fine-tuning (lower bound) vs TOPICS on synthetic 14-1.

Every method trains with the same network, data and epochs; joint learns all 19 classes in one
step (base epochs), the others run the 6 steps. Reports mIoU base (1-14), novel (15-19), all and
all+bg after the last step on the val split, as Markdown and JSON. Runs resume where they stopped.

    .venv/bin/python benchmarks/bounds_14_1.py --data runs/bench/syn1000 --out runs/bench/bounds \\
        --epochs-base 12 --epochs-incremental 12
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

METHODS = {
    "joint": ["--method", "joint"],
    "finetune": ["--method", "finetune"],
    "topics": ["--method", "topics"],
}


def run_method(name: str, args) -> dict:
    out = args.out / name
    cmd = [str(Path(sys.executable).parent / "topics-train"), "--data", str(args.data), "--out", str(out), "--protocol", "14-1",
           "--epochs-base", str(args.epochs_base), "--epochs-incremental", str(args.epochs_incremental), "--seed", str(args.seed),
           *METHODS[name]]
    start = time.perf_counter()
    subprocess.run(cmd, check=True)
    metrics = json.loads((out / "metrics.json").read_text())
    last = metrics["steps"][max(metrics["steps"], key=int)]
    return {"val": last["val"], "minutes": (time.perf_counter() - start) / 60, "steps": len(metrics["steps"])}


def table(results: dict) -> str:
    rows = ["| method | 1-14 (base) | 15-19 (novel) | all | all + bg | minutes |", "|---|---|---|---|---|---|"]
    for name, r in results.items():
        v = r["val"]
        cells = [v.get(k) for k in ("miou_base", "miou_novel", "miou_all", "miou_all_bg")]
        rows.append(f"| {name} | " + " | ".join("-" if c is None else f"{c:.2f}" for c in cells) + f" | {r['minutes']:.1f} |")
    return "\n".join(rows)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, required=True)
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--epochs-base", type=int, default=12)
    parser.add_argument("--epochs-incremental", type=int, default=12)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    results = {name: run_method(name, args) for name in METHODS}
    text = f"Synthetic Cityscapes 14-1, mIoU (%) after the last step on the val split\n\n{table(results)}\n"
    print(text)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "bounds.md").write_text(text)
    (args.out / "bounds.json").write_text(json.dumps({"args": {k: str(v) for k, v in vars(args).items()}, "results": results}, indent=1))


if __name__ == "__main__":
    main()
