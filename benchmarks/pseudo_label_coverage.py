"""What the next step's pseudo-labels keep of each class: for a run's checkpoint, on its held-out
training images, the share of each class's pixels that the model would pseudo-label as that class,
as another class, or leave ignored (probability ≤ the threshold), under both pseudo-label rules.

    .venv/bin/python benchmarks/pseudo_label_coverage.py runs/options-demo/inc_internal0_ce_logits_s0 \
        --data runs/demo/data --steps 0 1 --report benchmarks/results/pseudo_label_coverage.md

A class that its pseudo-labels mostly ignore, or give to a sibling, is trained in the next step on
few of its own pixels and many of its rival's: the mechanism behind what TOPICS forgets.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def coverage(folder: Path, step: int, data: Path, rule: str, threshold: float) -> dict[str, dict[str, float]]:
    """{class: {"pixels": n, "self": share, "ignored": share, "top other": name, "top other share": share}}."""
    import torch

    from topics.trainer.checkpoint import Checkpoint
    from topics.trainer.dataset import SegmentationSamples
    from topics.trainer.decision import DecisionRule, decide
    from topics.trainer.plan import resolve_plan

    checkpoint = Checkpoint.load(folder / f"step{step}.pt")
    space, model = checkpoint.class_space(), checkpoint.build_model().eval()
    names = list(space.names)
    samples = SegmentationSamples(resolve_plan(checkpoint.config, data, folder / "cache").holdout, space.eval_lut, cache=False)
    decode, candidates = torch.from_numpy(space.decode_matrix), torch.tensor(space.candidates, dtype=torch.long)
    ignored = len(names)
    counts = torch.zeros(len(names), len(names) + 1, dtype=torch.float64)  # true class x (pseudo-label or ignored)
    with torch.no_grad():
        for index in range(len(samples)):
            image, label = samples[index]
            best, log_prob = decide(model(image[None]).full_logits(label.shape), decode, candidates, DecisionRule(rule))
            pseudo = torch.where(log_prob[0].exp() > threshold, best[0], torch.full_like(best[0], ignored))
            valid = label < len(names)
            counts.index_put_((label[valid], pseudo[valid]), torch.ones(int(valid.sum()), dtype=torch.float64), accumulate=True)
    out = {}
    for c, name in enumerate(names):
        total = float(counts[c].sum())
        if total == 0 or name == "void":
            continue
        others = counts[c, :ignored].clone()
        others[c] = -1
        rival = int(others.argmax())
        out[name] = {"pixels": int(total), "self": float(counts[c, c]) / total, "ignored": float(counts[c, ignored]) / total,
                     "top other": names[rival], "top other share": float(counts[c, rival]) / total}
    return out


def table(step: int, by_rule: dict[str, dict], folder: Path) -> str:
    rules = list(by_rule)
    lines = [f"Step {step} model of `{folder}` on its held-out images: per class, the share of its pixels pseudo-labelled "
             "as itself / left ignored, and the most frequent other class with its share.", "",
             "| class | pixels | " + " | ".join(f"{rule}: self | ignored | other" for rule in rules) + " |",
             "|---|---|" + "---|---|---|" * len(rules)]
    for name, first in by_rule[rules[0]].items():
        cells = [f"{c['self']:.2f} | {c['ignored']:.2f} | {c['top other']} {c['top other share']:.2f}" for c in (by_rule[r][name] for r in rules)]
        lines.append(f"| {name} | {first['pixels']} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folder", type=Path, help="a topics-train run folder")
    parser.add_argument("--data", type=Path, required=True)
    parser.add_argument("--steps", type=int, nargs="+", default=[0])
    parser.add_argument("--threshold", type=float, default=0.5)
    parser.add_argument("--report", type=Path, help="Markdown file to write (a .json beside it)")
    args = parser.parse_args()
    if not args.data.is_dir():
        raise SystemExit(f"error: {args.data}: data directory does not exist")
    missing = [step for step in args.steps if not (args.folder / f"step{step}.pt").is_file()]
    if missing:
        raise SystemExit(f"error: {args.folder} has no checkpoint of step(s) {missing}")
    # one table per step: the classes differ between steps
    per_step = {step: {rule: coverage(args.folder, step, args.data, rule, args.threshold) for rule in ("path-product", "path-sum")}
                for step in args.steps}
    text = "\n\n".join(table(step, by_rule, args.folder) for step, by_rule in per_step.items())
    print(text)
    if args.report:
        args.report.write_text(text + "\n")
        args.report.with_suffix(".json").write_text(json.dumps({"folder": str(args.folder), "threshold": args.threshold,
                                                                "coverage": {f"step{k}": v for k, v in per_step.items()}}, indent=1))


if __name__ == "__main__":
    main()
