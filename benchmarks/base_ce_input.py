"""The per-level CE on logits in the base step only (``level_ce_input_base = "logits"``), at the
paper-tables scale, against the defaults, under both pseudo-label rules and with per-class median
pseudo-label thresholds (``pseudo_threshold_rule = "class-median"``); scored on the held-out
training images (what chooses defaults), val for reference.

On the demo schedule the per-level CE on logits lifts TOPICS's base step by 3-4.6 pp
(``topics_options_demo.md``) while the default (sigmoids) ends the increments higher at this scale
(``paper/claims_notes.md``); this asks whether logits in the base step and sigmoids afterwards gets
both. Runs resume (one ``topics-train`` folder each under OUT/runs/); the ``*sum`` and ``*med``
variants reuse their base variant's step 0.

    .venv/bin/python benchmarks/base_ce_input.py --out runs/base-ce --jobs 2 \\
        --report benchmarks/results/base_ce_input.md
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from paper_tables import FULL, Experiment, Mode, add_comparison_options, benchmark_data, fmt, platform_line, run, run_in_waves  # noqa: E402

DEMO = dataclasses.replace(FULL, epochs_base=40, epochs_incremental=16, height=256, width=512, crop="128x256")
"""``--demo-schedule``: the scale of ``make demo`` (256×512 scenes, 128×256 crops) at 40 + 16 epochs."""

# name -> (description, method options, the variant whose step 0 it reuses)
VARIANTS: dict[str, tuple[str, dict, str | None]] = {
    "sig": ("the defaults: per-level CE on sigmoids in every step, pseudo-labels by path product", {}, None),
    "hyb": ("per-level CE on logits in the base step, on sigmoids afterwards", {"level_ce_input_base": "logits"}, None),
    "sigsum": ("the defaults, pseudo-labels by σ(path sum) > 0.5 (the reference)", {"pseudo_label_rule": "path-sum"}, "sig"),
    "hybsum": ("logits in the base step and pseudo-labels by σ(path sum)", {"level_ce_input_base": "logits", "pseudo_label_rule": "path-sum"}, "hyb"),
    "sigmed": ("the defaults, per-class median pseudo-label thresholds (PLOP's), capped at 0.5", {"pseudo_threshold_rule": "class-median"}, "sig"),
    "hybmed": ("logits in the base step and per-class median pseudo-label thresholds (PLOP's), capped at 0.5",
               {"level_ce_input_base": "logits", "pseudo_threshold_rule": "class-median"}, "hyb"),
}


def experiment(variant: str, protocol: str, seed: int) -> Experiment:
    _, options, base = VARIANTS[variant]
    return Experiment(f"{variant}_{protocol}_s{seed}", protocol, "topics", seed, (),
                      {"method_options": options} if options else {}, f"{base}_{protocol}_s{seed}" if base else None)


def holdout_and_val(metrics: dict) -> dict[str, float | None]:
    steps = metrics["steps"]
    first, last = steps[min(steps, key=int)], steps[max(steps, key=int)]
    return {"base_step0": first["holdout"]["miou_base"], "all": last["holdout"]["miou_all"],
            "novel": last["holdout"]["miou_novel"], "val_all": last["val"]["miou_all"]}


def report(results: dict[str, dict], args, mode: Mode) -> str:
    title, scale = ("demo schedule", "the demo schedule") if mode == DEMO else ("paper-tables scale", "the paper tables' full mode")
    lines = [
        f"# Per-level CE input of the base step, {title}",
        "",
        f"`benchmarks/base_ce_input.py`, {scale} ({mode.height}×{mode.width} scenes, {mode.crop.replace('x', '×')} crops, "
        f"{mode.epochs_base} + {mode.epochs_incremental} epochs), seeds {' '.join(map(str, args.seeds))}; mIoU (%), mean ± std over seeds; "
        f"{platform_line()}. Holdout (the held-out 20 % of the training images) chooses defaults; val is for reference.",
        "",
        "| protocol | variant | holdout: base after step 0 | holdout: all (last step) | holdout: novel (last step) | val: all (last step) |",
        "|---|---|---|---|---|---|",
    ]
    for protocol in args.protocols:
        for variant in args.variants:
            rows = [results.get(experiment(variant, protocol, seed).name) for seed in args.seeds]
            rows = [r for r in rows if r is not None]
            if not rows:
                continue
            cells = [fmt([r[key] for r in rows]) for key in ("base_step0", "all", "novel", "val_all")]
            lines.append(f"| {protocol} | {variant} [{len(rows)}]: {VARIANTS[variant][0]} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_comparison_options(parser)
    parser.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=list(VARIANTS))
    parser.add_argument("--demo-schedule", action="store_true", help="train at the scale of make demo instead (256x512), 40 + 16 epochs")
    args = parser.parse_args()
    mode = DEMO if args.demo_schedule else FULL

    data = benchmark_data(args.data, args.out, mode)
    log = lambda text: print(text, flush=True)  # noqa: E731
    planned = [experiment(v, p, s) for s in args.seeds for p in args.protocols for v in args.variants]
    # a variant that reuses another's step 0 runs after it (and trains that step itself if it is not planned)
    phases = [[e for e in planned if e.base_from is None], [e for e in planned if e.base_from is not None]]
    metrics = run_in_waves(phases, lambda e: run(e, data, args.out, mode, log, threads=1), args.jobs)
    metrics = {name: m for name, m in metrics.items() if m is not None}
    results = {name: holdout_and_val(m) for name, m in metrics.items()}
    text = report(results, args, mode)
    print(text)
    if args.report:
        from topics.files import atomic_write_text

        atomic_write_text(args.report, text)
        atomic_write_text(args.report.with_suffix(".json"), json.dumps({"summary": results, "metrics": metrics}, indent=1))


if __name__ == "__main__":
    main()
