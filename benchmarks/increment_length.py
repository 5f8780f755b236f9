"""TOPICS against MiB and MiB-AWT when the incremental steps are longer: the paper-tables scale
with 6 (the full mode's), 24 (as many as the base step, the reference's protocol) or more
incremental epochs, the base step shared; scored on the held-out training images, val for reference.

``paper/claims_notes.md`` puts TOPICS's deficit on 14-1 and 10-1 down to its new classes: a new
node needs more iterations than a 6-epoch step gives (12 to 58 here, about 720 in the reference's
truck step) to become confident before the next step. This measures whether the ranking against
MiB and MiB-AWT moves when every method gets longer steps. It does not choose a
default: the full mode keeps 6 incremental epochs so that the whole paper-tables run fits two hours
on 2 cores. Runs resume (one ``topics-train`` folder each under OUT/runs/); the longer runs reuse
the 6-epoch run's step 0.

    .venv/bin/python benchmarks/increment_length.py --out runs/inc-len --jobs 2 --decisions \\
        --report runs/inc-len/report.md

trains the defaults (4 protocols x 3 variants x 2 seeds x 6 and 24 epochs, 48 runs, about 65 min on
an AVX2 machine with 2 cores); benchmarks/results/README.md has the commands of the committed report,
which adds 60 epochs and ``topics-kd10`` on 14-1.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from paper_tables import FULL, Experiment, add_comparison_options, benchmark_data, check_image_size, fmt, platform_line, run, run_in_waves  # noqa: E402
from report_files import write_report  # noqa: E402
from topics_options import decision_scores, scored  # noqa: E402

# name -> (topics-train method, method options, the variant whose base step it shares)
VARIANTS: dict[str, tuple[str, dict, str]] = {
    "topics": ("topics", {}, "topics"),
    "mib": ("mib", {}, "mib"),
    "mib-awt": ("mib-awt", {}, "mib-awt"),
    "topics-kd10": ("topics", {"distillation_weight": 10.0}, "topics"),  # not in the paper: old-node sigmoid distillation
    "topics-median": ("topics", {"pseudo_threshold_rule": "class-median"}, "topics"),  # PLOP's per-class median threshold, capped at 0.5
}
BASELINES = {"mib": "MiB", "mib-awt": "MiB-AWT"}  # the report's gap columns, where these variants ran
TITLE = "Incremental-step length, TOPICS against MiB and MiB-AWT"


@dataclasses.dataclass(frozen=True)
class Planned:
    experiment: Experiment
    epochs: int


def planned(variant: str, protocol: str, seed: int, epochs: int) -> Planned:
    method, options, base_variant = VARIANTS[variant]
    name = lambda v, e: f"{v}_{protocol}_s{seed}_e{e}"  # noqa: E731
    own_base = variant == base_variant and epochs == FULL.epochs_incremental
    return Planned(Experiment(name(variant, epochs), protocol, method, seed, (),
                              {"method_options": options} if options else {},
                              None if own_base else name(base_variant, FULL.epochs_incremental)), epochs)


def summary(metrics: dict) -> dict[str, float | None]:
    """End-of-protocol holdout mIoU, and what the new classes reach right after their own step
    (learning, before any later step can make them forgotten)."""
    steps = metrics["steps"]
    last = steps[max(steps, key=int)]
    own_step = [step["holdout"]["iou"][name] for key, step in steps.items() if key != "0"
                for name in step["new_classes"] if name in step["holdout"]["iou"]]
    return {"all": last["holdout"]["miou_all"], "base": last["holdout"]["miou_base"], "novel": last["holdout"]["miou_novel"],
            "novel_own_step": sum(own_step) / len(own_step) if own_step else None, "val_all": last["val"]["miou_all"],
            "increment_seconds": sum(s["train_seconds"] for k, s in steps.items() if k != "0")}


def report(results: dict[str, dict], args) -> str:
    baselines = [b for b in BASELINES if b in args.variants]
    lines = [
        f"`benchmarks/increment_length.py`, the paper tables' full mode (128×256 scenes, 64×128 crops, {FULL.epochs_base} base "
        f"epochs) with {', '.join(map(str, args.epochs))} incremental epochs; every run of a method, protocol and seed shares "
        f"the base step of its {FULL.epochs_incremental}-epoch run. mIoU (%) after the last step, mean ± std over seeds "
        f"{' '.join(map(str, args.seeds))}; {platform_line()}. Holdout is the held-out 20 % of the training images; val is "
        "for reference. \"After their own step\": the mean IoU of each step's new classes right after that step (what the step "
        "learned, before later steps could make it forgotten). The last columns are the differences to MiB and MiB-AWT "
        "of holdout all-class mIoU, per seed. `topics-kd10` is TOPICS with old-node sigmoid distillation on the pixels a step labels "
        "background, weight 10 (`distillation_weight`, not in the paper); `topics-median` keeps a pseudo-label when its "
        "probability exceeds min(0.5, the median probability of the background pixels the old model gives that class), PLOP's "
        "per-class median (`pseudo_threshold_rule = class-median`).",
        "",
        "| protocol | incremental epochs | variant | holdout: all | holdout: base | holdout: novel | holdout: new classes after their own step | val: all |"
        + "".join(f" − {BASELINES[b]} (holdout all, per seed) |" for b in baselines),
        "|---|---|---|---|---|---|---|---|" + "---|" * len(baselines),
    ]
    for protocol in args.protocols:
        for epochs in args.epochs:
            by_variant = {v: [results.get(planned(v, protocol, s, epochs).experiment.name) for s in args.seeds] for v in args.variants}
            for variant in args.variants:
                rows = [r for r in by_variant[variant] if r is not None]
                if not rows:
                    continue
                cells = [fmt([r[key] for r in rows]) for key in ("all", "base", "novel", "novel_own_step", "val_all")]
                for baseline in baselines:
                    gaps = [f"{t['all'] - b['all']:+.2f}" for t, b in zip(by_variant[variant], by_variant[baseline]) if t and b]
                    cells.append(" / ".join(gaps) if variant != baseline else "")
                lines.append(f"| {protocol} | {epochs} | {variant} [{len(rows)}] | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def decision_table(decisions: dict[str, dict], args) -> str:
    """The TOPICS variants' last checkpoints scored under both decision rules (``decisions``: run
    name -> rule -> split -> metrics)."""
    lines = ["", "**Decision rule** (the same checkpoints scored under both; the default is path-sum): all-class mIoU after the "
             "last step.", "",
             "| protocol | incremental epochs | variant | holdout: path-product | holdout: path-sum | val: path-product | val: path-sum |",
             "|---|---|---|---|---|---|---|"]
    for protocol in args.protocols:
        for epochs in args.epochs:
            for variant in (v for v in args.variants if VARIANTS[v][0] == "topics"):
                runs = [decisions.get(planned(variant, protocol, s, epochs).experiment.name) for s in args.seeds]
                runs = [r for r in runs if r is not None]
                if runs:
                    cells = [fmt([r[rule][split]["miou_all"] for r in runs]) for split in ("holdout", "val") for rule in ("path-product", "path-sum")]
                    lines.append(f"| {protocol} | {epochs} | {variant} [{len(runs)}] | {cells[0]} | {cells[1]} | {cells[2]} | {cells[3]} |")
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_comparison_options(parser)
    parser.add_argument("--epochs", nargs="+", type=int, default=[FULL.epochs_incremental, 24],
                        help=f"incremental epochs to compare ({FULL.epochs_incremental}, the full mode's, always runs: the others reuse its step 0)")
    parser.add_argument("--variants", nargs="+", default=["topics", "mib", "mib-awt"], choices=list(VARIANTS))
    parser.add_argument("--no-train", action="store_true", help="report the finished runs under OUT only")
    parser.add_argument("--decisions", action="store_true",
                        help="also score the TOPICS runs' last checkpoints under both decision rules (kept in each run folder)")
    args = parser.parse_args()
    if any(e < 1 for e in args.epochs):
        parser.error("--epochs must be at least 1")
    args.epochs = sorted(set(args.epochs) | {FULL.epochs_incremental})

    data = None if args.no_train else benchmark_data(args.data, args.out, FULL)
    log = lambda text: print(text, flush=True)  # noqa: E731
    plan = [planned(m, p, s, e) for e in args.epochs for p in args.protocols for s in args.seeds for m in args.variants]
    # the longer runs copy the default run's step 0, so they start after it
    phases = [[p for p in plan if p.experiment.base_from is None], [p for p in plan if p.experiment.base_from is not None]]

    def train(p: Planned):
        if args.no_train:
            folder = args.out / "runs" / p.experiment.name
            done = (folder / "done").is_file() and (folder / "metrics.json").is_file()
            return json.loads((folder / "metrics.json").read_text()) if done else None
        return run(p.experiment, data, args.out, dataclasses.replace(FULL, epochs_incremental=p.epochs), log, threads=1)

    metrics = run_in_waves(phases, train, args.jobs, name=lambda p: p.experiment.name)
    metrics = {name: m for name, m in metrics.items() if m is not None}
    results = {name: summary(m) for name, m in metrics.items()}
    text = report(results, args)
    decisions = {}
    if args.decisions:
        if data is None:  # --no-train: score on the data the runs trained on, which must still be there
            data = args.data or args.out / "data"
            check_image_size(data, FULL)
        decisions = {p.experiment.name: scored(args.out / "runs" / p.experiment.name, "decisions", decision_scores, data)
                     for p in plan if p.experiment.method == "topics" and p.experiment.name in metrics}
        text += decision_table(decisions, args)
    print(text)
    if args.report:
        write_report(args.report, TITLE, text, {"summary": results, "decisions": decisions, "metrics": metrics})


if __name__ == "__main__":
    main()
