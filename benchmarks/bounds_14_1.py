"""Benchmark: joint training (upper bound) vs fine-tuning (lower bound) vs TOPICS on synthetic 14-1.

Every method trains with the same network and data; joint learns all 19 classes in one step for as
many iterations as the 6-step run, with the TOPICS head and loss (``joint``) and with a flat softmax
head (``joint-flat``); the stronger of the two is the upper bound; the others run the 6 steps. Reports mIoU base (1-14), novel (15-19), all and
all+bg after the last step on the val split, as Markdown and JSON. Runs resume where they stopped.

    .venv/bin/python benchmarks/bounds_14_1.py --data runs/bench/syn1000 --out runs/bench/bounds \\
        --epochs-base 12 --epochs-incremental 12
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

METHODS = {
    "joint": ["--method", "joint"],
    "joint-flat": ["--method", "joint", "--head", "euclidean", "--config", str(Path(__file__).with_name("joint_flat.toml"))],
    "finetune": ["--method", "finetune"],
    "mib": ["--method", "mib", "--head", "euclidean"],
    "topics": ["--method", "topics"],
}


def run_method(name: str, args) -> dict:
    out = args.out / name
    cmd = [str(Path(sys.executable).parent / "topics-train"), "--data", str(args.data), "--out", str(out), "--protocol", "14-1",
           "--epochs-base", str(args.epochs_base), "--epochs-incremental", str(args.epochs_incremental), "--seed", str(args.seed),
           "--threads", str(max(1, 2 // args.jobs)), *METHODS[name]]
    if not (out / "done").is_file():  # a finished run is read back, not resumed
        subprocess.run(cmd, check=True, capture_output=args.jobs > 1)
        (out / "done").write_text("trained\n")
    metrics = json.loads((out / "metrics.json").read_text())
    last = metrics["steps"][max(metrics["steps"], key=int)]
    minutes = sum(step["train_seconds"] for step in metrics["steps"].values()) / 60
    return {"val": last["val"], "minutes": minutes, "steps": len(metrics["steps"])}


def table(results: dict) -> str:
    rows = ["| method | 1-14 (base) | 15-19 (novel) | all | all + bg | training minutes |", "|---|---|---|---|---|---|"]
    for name, r in results.items():
        v = r["val"]
        cells = [v.get(k) for k in ("miou_base", "miou_novel", "miou_all", "miou_all_bg")]
        rows.append(f"| {name} | " + " | ".join("-" if c is None else f"{c:.2f}" for c in cells) + f" | {r['minutes']:.1f} |")
    bounds = [n for n in ("joint", "joint-flat") if n in results]
    if bounds:
        bound = max(bounds, key=lambda n: results[n]["val"]["miou_all"])
        rows += ["", f"Upper bound: {bound} (the stronger joint run, all-class mIoU {results[bound]['val']['miou_all']:.2f})."]
    return "\n".join(rows)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, required=True)
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--epochs-base", type=int, default=12)
    parser.add_argument("--epochs-incremental", type=int, default=12)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--jobs", type=int, default=1, help="methods trained side by side (threads split among them)")
    parser.add_argument("--methods", nargs="+", choices=list(METHODS), default=list(METHODS), help="train only these (finished runs are read back)")
    args = parser.parse_args()
    with ThreadPoolExecutor(args.jobs) as pool:
        results = dict(zip(args.methods, pool.map(lambda name: run_method(name, args), args.methods)))
    text = f"Synthetic Cityscapes 14-1, mIoU (%) after the last step on the val split\n\n{table(results)}\n"
    print(text)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "bounds.md").write_text(text)
    (args.out / "bounds.json").write_text(json.dumps({"args": {k: str(v) for k, v in vars(args).items()}, "results": results}, indent=1))


if __name__ == "__main__":
    main()
