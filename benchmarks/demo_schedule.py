"""Choose the demo's training schedule: TOPICS on 14-1 with more epochs in the same time budget.

Each schedule (base + incremental epochs) trains TOPICS on the `make demo` data in the default
precision and is scored after its last step on the held-out 20 % of the training images
(``holdout``, what chooses) and, for reference only, on val. Training time is measured per run;
the demo must stay within 10 minutes from a fresh clone, install, data, export, inference and
benchmark included. Runs resume (``done`` markers).

    .venv/bin/python benchmarks/demo_schedule.py --data runs/exp/data --out runs/demo-schedule \\
        --schedules 20+8,40+16 --seeds 0 --report benchmarks/results/demo_schedule.md
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from report_files import write_report  # noqa: E402  (shared by the benchmark scripts)


def train(schedule: str, seed: int, args) -> Path:
    base, incremental = schedule.split("+")
    out = args.out / f"{schedule}-seed{seed}"
    cmd = [str(Path(sys.executable).parent / "topics-train"), "--data", str(args.data), "--out", str(out), "--protocol", "14-1",
           "--taxonomy", "h6", "--epochs-base", base, "--epochs-incremental", incremental, "--seed", str(seed)]
    if not (out / "done").is_file():
        start = time.perf_counter()
        subprocess.run(cmd, check=True)
        (out / "done").write_text(json.dumps({"wall_seconds": time.perf_counter() - start}))
    return out


def scores(folder: Path, data: Path) -> dict:
    """All-class, base and novel mIoU of the last step on holdout and val, and training minutes."""
    import torch

    from topics.metrics import step_metrics
    from topics.trainer.checkpoint import Checkpoint
    from topics.trainer.evaluate import evaluate_confusion
    from topics.trainer.methods import StepContext
    from topics.trainer.plan import resolve_plan

    path = max(folder.glob("step[0-9].pt"), key=lambda p: int(p.stem[4:]))
    checkpoint = Checkpoint.load(path)
    config = checkpoint.config
    plan = resolve_plan(config, data, folder / "cache")
    space = checkpoint.class_space()
    model = checkpoint.build_model()
    ctx = StepContext(space, None, None, torch.Generator())
    method = checkpoint.method()
    out = {split: step_metrics(evaluate_confusion(model, method, ctx, samples, 4), space)
           for split, samples in (("holdout", plan.holdout), ("val", plan.eval_samples))}
    metrics = json.loads((folder / "metrics.json").read_text())["steps"]
    out["training_minutes"] = sum(step["train_seconds"] for step in metrics.values()) / 60
    out["precision"] = config.schedule.precision.value
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, required=True)
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--schedules", default="20+8,40+16", help="comma-separated BASE+INCREMENTAL epoch pairs")
    parser.add_argument("--seeds", default="0")
    parser.add_argument("--report", type=Path)
    args = parser.parse_args()
    schedules, seeds = args.schedules.split(","), [int(s) for s in args.seeds.split(",")]
    results = {(s, seed): scores(train(s, seed, args), args.data) for s in schedules for seed in seeds}
    rows = ["| schedule | precision | holdout: all | holdout: base | holdout: novel | val: all | training minutes |",
            "|---|---|---|---|---|---|---|"]
    summary = {}
    for schedule in schedules:
        runs = [results[(schedule, seed)] for seed in seeds]

        def mean(split: str, key: str) -> float:
            return statistics.mean(r[split][key] for r in runs)

        summary[schedule] = {"holdout_all": mean("holdout", "miou_all"), "val_all": mean("val", "miou_all"),
                             "training_minutes": statistics.mean(r["training_minutes"] for r in runs)}
        rows.append(f"| {schedule} | {runs[0]['precision']} | {mean('holdout', 'miou_all'):.2f} | {mean('holdout', 'miou_base'):.2f} | "
                    f"{mean('holdout', 'miou_novel'):.2f} | {mean('val', 'miou_all'):.2f} | {summary[schedule]['training_minutes']:.1f} |")
    best = max(summary, key=lambda s: summary[s]["holdout_all"])
    text = "\n".join(rows) + f"\n\nBest on holdout: {best} (seeds {', '.join(map(str, seeds))}).\n"
    print(text)
    if args.report:
        write_report(args.report, "Demo schedule, TOPICS 14-1 on the demo data", text,
                     {"runs": {f"{s}-seed{seed}": r for (s, seed), r in results.items()}, "summary": summary})


if __name__ == "__main__":
    main()
