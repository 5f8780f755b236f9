"""The decision rule at the paper-tables scale: every finished TOPICS run of a ``paper_tables.py``
folder, its last checkpoint scored under each rule (path product of sigmoids, path sum of logits).

The rule changes only inference, so one trained run gives both scores. Holdout (the 20 % of the
training images that defaults are chosen on) decides; val is shown for reference only.

    .venv/bin/python benchmarks/decision_rules.py runs/paper --report benchmarks/results/decision_rules.md

Scores are kept in each run's folder (``decisions.json``), so a rerun only reads them.
"""

from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from paper_tables import PROTOCOLS, fmt  # noqa: E402
from report_files import write_report  # noqa: E402
from topics_options import decision_scores, scored  # noqa: E402

RULES = ("path-product", "path-sum")


def collect(out: Path, data: Path) -> dict[str, dict[int, dict]]:
    """protocol -> seed -> rule -> split -> metrics, for the finished ``topics_{protocol}_s{seed}`` runs."""
    found: dict[str, dict[int, dict]] = {}
    for protocol in PROTOCOLS:
        for folder in sorted((out / "runs").glob(f"topics_{protocol}_s*")):
            if (folder / "done").is_file() and any(folder.glob("step*.pt")):
                seed = int(folder.name.rsplit("_s", 1)[1])
                found.setdefault(protocol, {})[seed] = scored(folder, "decisions", decision_scores, data)
    return found


def report(found: dict[str, dict[int, dict]], out: Path) -> str:
    lines = [f"TOPICS's decision rule on the finished runs of `{out}` (the paper-tables scale), last step; "
             "all-class mIoU (%), mean ± std over seeds. Holdout chooses; val is for reference.", "",
             "| protocol | seeds | holdout: path-product | holdout: path-sum | holdout novel: product / sum | val: path-product | val: path-sum |",
             "|---|---|---|---|---|---|---|"]
    differences = []
    for protocol, per_seed in found.items():
        seeds = sorted(per_seed)
        values = lambda rule, split, key="miou_all", runs=per_seed: [runs[s][rule][split].get(key) for s in sorted(runs)]  # noqa: E731

        differences += [b - a for a, b in zip(values("path-product", "holdout"), values("path-sum", "holdout"))]
        lines.append(f"| {protocol} | {' '.join(map(str, seeds))} | {fmt(values('path-product', 'holdout'))} | "
                     f"{fmt(values('path-sum', 'holdout'))} | {fmt(values('path-product', 'holdout', 'miou_novel'))} / "
                     f"{fmt(values('path-sum', 'holdout', 'miou_novel'))} | {fmt(values('path-product', 'val'))} | "
                     f"{fmt(values('path-sum', 'val'))} |")
    if differences:
        lines += ["", f"Path-sum minus path-product on holdout, over the {len(differences)} runs: mean "
                  f"{statistics.mean(differences):+.2f} pp, {sum(d > 0 for d in differences)} of {len(differences)} runs higher with path-sum."]
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path, help="a paper_tables.py --out folder")
    parser.add_argument("--data", type=Path, help="its dataset (default: OUT/data)")
    parser.add_argument("--report", type=Path, help="write the table here (Markdown) and beside it the .json")
    args = parser.parse_args()
    if not (args.out / "runs").is_dir():
        raise SystemExit(f"error: {args.out} holds no paper-tables runs (no runs/ folder)")
    found = collect(args.out, args.data or args.out / "data")
    if not found:
        raise SystemExit(f"error: {args.out} holds no finished TOPICS run with its checkpoints")
    text = report(found, args.out)
    print(text)
    if args.report:
        write_report(args.report, "Decision rules at the paper-tables scale", text, {"runs": found})


if __name__ == "__main__":
    main()
