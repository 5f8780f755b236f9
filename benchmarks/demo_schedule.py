"""Choose the demo's training schedule: TOPICS on 14-1 with more epochs in the same time budget.

Each schedule (base + incremental epochs) trains TOPICS on the `make demo` data in the default
precision and is scored after its last step on the held-out 20 % of the training images
(``holdout``, what chooses) and, for reference only, on val. The wall time of each
``topics-train`` run is measured: ``git clone`` + ``make demo`` must stay within 10 minutes, so only
schedules whose predicted wall time is within ``--max-train-minutes`` are eligible (default 6.5: the
virtual-env install takes about 1.7 minutes and the other stages of ``make demo`` (data,
statistics, export, inference, benchmark) about 1, which leaves 7.3 for training; 6.5 leaves 12 %
for a slower phase, where one machine's base epochs took 10 % longer in one session (11.2 s) than
the pooled rate of another (10.1 s). Measure on the slowest machine the demo must fit). The prediction
pools every run: seconds per base epoch, per incremental epoch (all steps) and per run outside
training, because one schedule's wall time moves between runs by more than schedules a few
epochs apart differ.
The best eligible schedule on holdout is the choice. Runs resume (``done`` markers).

    .venv/bin/python benchmarks/demo_schedule.py --data runs/demo/data --out runs/demo-schedule \\
        --schedules 24+12,20+12,24+8 --seeds 0,1 --report benchmarks/results/demo_schedule_fp32.md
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


def epochs_of(schedule: str) -> tuple[int, int]:
    """'BASE+INCREMENTAL' -> (base epochs, epochs of each incremental step)."""
    base, incremental = schedule.split("+")
    return int(base), int(incremental)


def train(schedule: str, seed: int, args) -> Path:
    base, incremental = epochs_of(schedule)
    out = args.out / f"{schedule}-seed{seed}"
    cmd = [str(Path(sys.executable).parent / "topics-train"), "--data", str(args.data), "--out", str(out), "--protocol", "14-1",
           "--taxonomy", "h6", "--epochs-base", str(base), "--epochs-incremental", str(incremental), "--seed", str(seed)]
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
    out["base_seconds"] = metrics["0"]["train_seconds"]
    out["incremental_seconds"] = sum(step["train_seconds"] for key, step in metrics.items() if key != "0")
    out["training_minutes"] = (out["base_seconds"] + out["incremental_seconds"]) / 60
    out["wall_minutes"] = json.loads((folder / "done").read_text())["wall_seconds"] / 60
    out["precision"] = config.schedule.precision.value
    return out


def predicted_wall_minutes(results: dict) -> dict[str, float]:
    """Per schedule B+I: overhead + B * (s per base epoch) + I * (s per incremental epoch), in minutes.

    The three costs are pooled over every run in ``results`` ({(schedule, seed): scores}): seconds
    of base training over base epochs, of incremental training (all steps) over epochs per step,
    and the mean wall time outside training.
    """
    epochs = {schedule: epochs_of(schedule) for schedule, _ in results}
    per_base = sum(r["base_seconds"] for r in results.values()) / sum(epochs[s][0] for s, _ in results)
    per_incremental = sum(r["incremental_seconds"] for r in results.values()) / sum(epochs[s][1] for s, _ in results)
    overhead = statistics.mean(60 * (r["wall_minutes"] - r["training_minutes"]) for r in results.values())
    return {s: (overhead + base * per_base + incremental * per_incremental) / 60 for s, (base, incremental) in epochs.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, required=True)
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--schedules", default="24+12,20+12,24+8", help="comma-separated BASE+INCREMENTAL epoch pairs")
    parser.add_argument("--seeds", default="0")
    parser.add_argument("--max-train-minutes", type=float, default=6.5,
                        help="eligible schedules: predicted topics-train wall time at most this (the demo's 10-minute budget less the install and its other stages)")
    parser.add_argument("--report", type=Path)
    args = parser.parse_args()
    schedules, seeds = args.schedules.split(","), [int(s) for s in args.seeds.split(",")]
    results = {(s, seed): scores(train(s, seed, args), args.data) for s in schedules for seed in seeds}
    rows = ["| schedule | precision | holdout: all | holdout: base | holdout: novel | val: all | training minutes "
            "| topics-train wall minutes | predicted wall minutes |", "|---|---|---|---|---|---|---|---|---|"]
    summary, predicted = {}, predicted_wall_minutes(results)
    for schedule in schedules:
        runs = [results[(schedule, seed)] for seed in seeds]

        def mean(split: str, key: str) -> float:
            return statistics.mean(r[split][key] for r in runs)

        summary[schedule] = {"holdout_all": mean("holdout", "miou_all"), "val_all": mean("val", "miou_all"),
                             "training_minutes": statistics.mean(r["training_minutes"] for r in runs),
                             "wall_minutes": statistics.mean(r["wall_minutes"] for r in runs),
                             "predicted_wall_minutes": predicted[schedule]}
        rows.append(f"| {schedule} | {runs[0]['precision']} | {mean('holdout', 'miou_all'):.2f} | {mean('holdout', 'miou_base'):.2f} | "
                    f"{mean('holdout', 'miou_novel'):.2f} | {mean('val', 'miou_all'):.2f} | {summary[schedule]['training_minutes']:.1f} | "
                    f"{summary[schedule]['wall_minutes']:.1f} | {predicted[schedule]:.1f} |")
    eligible = [s for s in summary if predicted[s] <= args.max_train_minutes]
    if eligible:
        best = max(eligible, key=lambda s: summary[s]["holdout_all"])
        verdict = f"Best on holdout of those predicted within {args.max_train_minutes:g} topics-train minutes: {best} (seeds {', '.join(map(str, seeds))})."
    else:
        verdict = f"No schedule is predicted to train within {args.max_train_minutes:g} minutes on this machine."
    text = "\n".join(rows) + f"\n\n{verdict}\n"
    print(text)
    if args.report:
        write_report(args.report, "Demo schedule, TOPICS 14-1 on the demo data", text,
                     {"runs": {f"{s}-seed{seed}": r for (s, seed), r in results.items()}, "summary": summary})


if __name__ == "__main__":
    main()
