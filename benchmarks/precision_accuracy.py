"""Benchmark: does bf16 training cost accuracy? TOPICS on 14-1, fp32 against bf16, several seeds.

Each seed trains the former demo schedule (20 base + 8 incremental epochs, the `make demo` data) once in
fp32 and once in bf16 (``--precision``); evaluation is float32 in both, as in every run. Reports
per seed the base-step mIoU (step 0, all classes of the base task) and the final 14-1 mIoU (step 5:
base, novel, all) on the val split, the bf16 − fp32 difference, its mean and spread over seeds,
and the training time. Runs resume where they stopped (``done`` markers per run).

    .venv/bin/python benchmarks/precision_accuracy.py --data runs/exp/data --out runs/precision --seeds 0,1,2
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from report_files import write_report  # noqa: E402  (shared by the benchmark scripts)

PRECISIONS = ("fp32", "bf16")
FIGURES = {"base step": ("0", "miou_all"), "final base": ("5", "miou_base"), "final novel": ("5", "miou_novel"),
           "final all": ("5", "miou_all")}


def train(precision: str, seed: int, args) -> dict:
    out = args.out / f"{precision}-seed{seed}"
    cmd = [str(Path(sys.executable).parent / "topics-train"), "--data", str(args.data), "--out", str(out), "--protocol", "14-1",
           "--epochs-base", str(args.epochs_base), "--epochs-incremental", str(args.epochs_incremental), "--seed", str(seed),
           "--precision", precision, "--threads", str(max(1, 2 // args.jobs))]
    if not (out / "done").is_file():
        subprocess.run(cmd, check=True, capture_output=args.jobs > 1)
        (out / "done").write_text("trained\n")
    metrics = json.loads((out / "metrics.json").read_text())["steps"]
    figures = {name: metrics[step]["val"][key] for name, (step, key) in FIGURES.items()}
    figures["training minutes"] = sum(step["train_seconds"] for step in metrics.values()) / 60
    return figures


def report(results: dict, seeds: list[int]) -> tuple[str, dict]:
    names = list(FIGURES) + ["training minutes"]
    rows = ["| seed | precision | " + " | ".join(names) + " |", "|---" * (len(names) + 2) + "|"]
    for seed in seeds:
        for precision in PRECISIONS:
            r = results[(precision, seed)]
            rows.append(f"| {seed} | {precision} | " + " | ".join(f"{r[n]:.2f}" for n in names) + " |")
    summary = {}
    rows += ["", "| bf16 − fp32 | mean | min | max | per seed |", "|---|---|---|---|---|"]
    for name in names:
        diffs = [results[("bf16", s)][name] - results[("fp32", s)][name] for s in seeds]
        summary[name] = {"mean": statistics.mean(diffs), "min": min(diffs), "max": max(diffs), "per_seed": diffs}
        rows.append(f"| {name} | {statistics.mean(diffs):+.2f} | {min(diffs):+.2f} | {max(diffs):+.2f} | "
                    + ", ".join(f"{d:+.2f}" for d in diffs) + " |")
    return "\n".join(rows), summary


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, required=True)
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--seeds", default="0,1,2")
    parser.add_argument("--epochs-base", type=int, default=20)
    parser.add_argument("--epochs-incremental", type=int, default=8)
    parser.add_argument("--jobs", type=int, default=1, help="runs at a time (threads are split between them)")
    parser.add_argument("--report", type=Path, help="write the Markdown report here (and JSON beside it)")
    args = parser.parse_args()
    seeds = [int(s) for s in args.seeds.split(",")]
    runs = [(precision, seed) for seed in seeds for precision in PRECISIONS]
    with ThreadPoolExecutor(args.jobs) as pool:
        figures = list(pool.map(lambda run: train(*run, args), runs))
    results = dict(zip(runs, figures))
    text, summary = report(results, seeds)
    print(text)
    if args.report:
        write_report(args.report, "bf16 vs fp32 training, TOPICS 14-1, val split", text,
                     {"runs": {f"{p}-seed{s}": r for (p, s), r in results.items()}, "bf16_minus_fp32": summary})


if __name__ == "__main__":
    main()
