"""Base-step learning curves: mIoU after the base step of 14-1 against its epoch budget, flat
softmax CE and TOPICS, on the held-out training images (holdout) and on val.

Each point is a separate ``topics-train --steps 0:0`` run with that many epochs (the poly schedule
spans the whole budget, so a point is what that budget gives, not an intermediate checkpoint).
The budget at which the flat curve stops rising is where a benchmark's base step has converged.
Runs resume; rerunning the command trains only the missing points.

    .venv/bin/python benchmarks/learning_curves.py --data runs/demo/data --out runs/curves \\
        --epochs 5 10 20 40 --jobs 2
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

METHODS = {"flat CE": ["--method", "finetune", "--head", "euclidean"], "TOPICS": ["--method", "topics"]}


def train(method: str, epochs: int, seed: int, args) -> dict:
    folder = args.out / f"{method.replace(' ', '_')}_e{epochs}_s{seed}"
    cmd = [str(Path(sys.executable).parent / "topics-train"), "--data", str(args.data), "--out", str(folder), "--protocol", "14-1",
           "--steps", "0:0", "--epochs-base", str(epochs), "--seed", str(seed), "--threads", str(args.threads), *METHODS[method]]
    if args.crop:
        cmd += ["--crop", args.crop]
    if args.model_size:
        cmd += ["--model-size", args.model_size]
    result = subprocess.run(cmd, capture_output=True, text=True)
    if result.returncode != 0:
        raise SystemExit(f"{folder.name} failed: {result.stderr.strip().splitlines()[-1] if result.stderr else result.returncode}")
    step = json.loads((folder / "metrics.json").read_text())["steps"]["0"]
    print(f"finished {folder.name}", flush=True)
    return {"holdout": step["holdout"]["miou_base"], "val": step["val"]["miou_base"], "seconds": step["train_seconds"]}


def plot(points: dict, args) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    for method, by_epochs in points.items():
        for split, style in (("holdout", "-o"), ("val", "--s")):
            epochs = sorted(by_epochs)
            means = [sum(p[split] for p in by_epochs[e]) / len(by_epochs[e]) for e in epochs]
            ax.plot(epochs, means, style, label=f"{method} ({split})")
    ax.set_xscale("log", base=2)
    ax.set_xlabel("base-step epochs")
    ax.set_ylabel("base mIoU after step 0 (%)")
    ax.set_title("synthetic 14-1 base step: mIoU vs epoch budget")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(args.out / "learning_curves.png", dpi=110)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, required=True)
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--epochs", type=int, nargs="+", default=[5, 10, 20, 40])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0])
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--crop", help="training crop HxW (default: the trainer's)")
    parser.add_argument("--model-size", help="architecture preset (default: the trainer's)")
    args = parser.parse_args()
    args.threads = max(1, 2 // args.jobs)
    args.out.mkdir(parents=True, exist_ok=True)
    jobs = [(m, e, s) for e in sorted(args.epochs, reverse=True) for m in METHODS for s in args.seeds]  # longest first
    with ThreadPoolExecutor(args.jobs) as pool:
        results = list(pool.map(lambda job: train(*job, args), jobs))
    points: dict = {m: {} for m in METHODS}
    for (method, epochs, _), result in zip(jobs, results):
        points[method].setdefault(epochs, []).append(result)
    lines = [f"Base-step mIoU (%) of 14-1 on {args.data} by epoch budget (seeds {' '.join(map(str, args.seeds))}, mean"
             f"{', crop ' + args.crop if args.crop else ''}{', model ' + args.model_size if args.model_size else ''})", "",
             "| epochs | " + " | ".join(f"{m} holdout | {m} val" for m in METHODS) + " | TOPICS − flat (holdout) |",
             "|---|" + "---|---|" * len(METHODS) + "---|"]
    for epochs in sorted(args.epochs):
        cells, hold = [], {}
        for method in METHODS:
            ps = points[method][epochs]
            hold[method] = sum(p["holdout"] for p in ps) / len(ps)
            cells += [f"{hold[method]:.2f}", f"{sum(p['val'] for p in ps) / len(ps):.2f}"]
        lines.append(f"| {epochs} | " + " | ".join(cells) + f" | {hold['TOPICS'] - hold['flat CE']:+.2f} |")
    text = "\n".join(lines)
    (args.out / "learning_curves.md").write_text(text + "\n")
    (args.out / "learning_curves.json").write_text(json.dumps({str(k): v for k, v in points.items()}, indent=1))
    plot(points, args)
    print(text)


if __name__ == "__main__":
    main()
