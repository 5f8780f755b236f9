"""Why TOPICS does not learn a new leaf beside a known sibling in a short increment (issue 11).

Protocol 14-1 at the paper-tables scale (``--data``: synthetic 128x256 scenes, 64x128 crops,
24 base + 6 incremental epochs). For each seed one base step per head (TOPICS and MiB) is trained;
every variant then trains steps 1-5 from its method's base checkpoint, so the variants differ only
in the increments. Scored on the held-out 20 % of the training images (``holdout``): per step the
IoU of car and of each novel class, the base mIoU, and the gradient norm before clipping (mean of
the step's last epoch). With ``--gradient-groups`` the script also records, at the first
iteration of step 1, the gradient norm of each parameter group (backbone, decoder, head
tensors) for TOPICS and MiB. For each TOPICS variant it reports how the step-1 model
pseudo-labels the truck pixels for step 2, and truck's logit there after steps 1 and 2.

    .venv/bin/topics-data synthetic --out runs/x/data --train 300 --val 100 --height 128 --width 256 --seed 0
    .venv/bin/python benchmarks/increment_dynamics.py --data runs/x/data --out runs/increments \\
        --seeds 0 1 --gradient-groups --report benchmarks/results/increment_dynamics.md
"""

from __future__ import annotations

import argparse
import collections
import dataclasses
import json
import shutil
import statistics
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from paper_tables import fmt, write_preset  # noqa: E402  (shared with the paper tables)
from report_files import write_report  # noqa: E402

SCHEDULE = ["--protocol", "14-1", "--epochs-base", "24", "--epochs-incremental", "6", "--crop", "64x128", "--threads", "1"]
# name -> (description, method, preset for the increments); the preset never touches the base step
VARIANTS: dict[str, tuple[str, str, dict]] = {
    "topics": ("TOPICS, defaults (gradient-norm clip 1.0, as the reference)", "topics", {}),
    "topics_clip10": ("TOPICS, increments clipped at norm 10", "topics", {"optim": {"grad_clip": 10.0}}),
    "topics_lr05": ("TOPICS, increments at lr 0.05 (5x)", "topics", {"optim": {"lr_incremental": 0.05}}),
    "topics_clip10_pl02": ("TOPICS, clip 10, pseudo-labels kept above 0.2 (not 0.5)", "topics",
                           {"optim": {"grad_clip": 10.0}, "method_options": {"pseudo_threshold": 0.2}}),
    "topics_plsum": ("TOPICS, pseudo-labels by sigma(path sum) > 0.5 (the reference's rule)", "topics",
                     {"method_options": {"pseudo_label_rule": "path-sum"}}),
    "mib": ("MiB, defaults", "mib", {}),
    "mib_clip10": ("MiB, increments clipped at norm 10", "mib", {"optim": {"grad_clip": 10.0}}),
}
CLASSES = ("car", "truck", "bus", "train", "motorcycle", "bicycle")


def topics_train(args: list[str], log: Path) -> None:
    command = [str(Path(sys.executable).parent / "topics-train"), *args]
    with log.open("w") as stream:
        if subprocess.run(command, stdout=stream, stderr=subprocess.STDOUT).returncode != 0:
            raise SystemExit(f"topics-train failed, see {log}")


def base(method: str, seed: int, args) -> Path:
    folder = args.out / f"base_{method}_s{seed}"
    if not (folder / "done").is_file():
        folder.mkdir(parents=True, exist_ok=True)
        topics_train(["--data", str(args.data), "--out", str(folder), "--method", method, "--seed", str(seed), *SCHEDULE,
                      "--steps", "0:0"], folder / "log.txt")
        (folder / "done").write_text("trained\n")
    return folder / "step0.pt"


def increments(name: str, seed: int, args) -> dict:
    _, method, preset = VARIANTS[name]
    folder = args.out / f"{name}_s{seed}"
    if not (folder / "done").is_file():
        folder.mkdir(parents=True, exist_ok=True)
        shutil.copy(base(method, seed, args), folder / "step0.pt")
        extra = []
        if preset:
            write_preset(folder / "preset.toml", preset)
            extra = ["--config", str(folder / "preset.toml")]
        topics_train(["--data", str(args.data), "--out", str(folder), "--method", method, "--seed", str(seed), *SCHEDULE,
                      "--steps", "1:5", *extra], folder / "log.txt")
        (folder / "done").write_text("trained\n")
        print(f"finished {name} seed {seed}", flush=True)
    return json.loads((folder / "metrics.json").read_text())


def gradient_groups(method: str, seed: int, args) -> dict[str, float]:
    """Gradient norm per parameter group at the first iteration of step 1 (before clipping)."""
    import torch

    import topics.trainer.engine as engine
    from topics.trainer.checkpoint import Checkpoint
    from topics.trainer.step_loop import train_run

    folder = args.out / f"groups_{method}_s{seed}"
    shutil.rmtree(folder, ignore_errors=True)
    folder.mkdir(parents=True)
    shutil.copy(base(method, seed, args), folder / "step0.pt")
    first: dict[str, float] = {}
    iteration, clip = engine._iteration, torch.nn.utils.clip_grad_norm_

    def record(model, *rest):
        def measured_clip(parameters, max_norm):  # the gradients as the clipping receives them
            squares = collections.defaultdict(float)
            for name, p in model.named_parameters():
                if p.grad is not None:
                    squares[name if name.startswith("head.") else name.split(".")[0]] += float(p.grad.float().pow(2).sum())
            total = clip(parameters, max_norm)
            first.update({group: value ** 0.5 for group, value in squares.items()}, total=float(total))
            return total

        if first:
            return iteration(model, *rest)
        torch.nn.utils.clip_grad_norm_ = measured_clip
        try:
            return iteration(model, *rest)
        finally:
            torch.nn.utils.clip_grad_norm_ = clip

    engine._iteration = record
    try:
        config = Checkpoint.load(folder / "step0.pt").config
        config = dataclasses.replace(config, schedule=dataclasses.replace(config.schedule, epochs_incremental=1))  # one batch is read
        torch.manual_seed(seed)
        train_run(config, args.data, folder, 1, 1)
    finally:
        engine._iteration = iteration
    return first


def truck_pseudo_labels(folder: Path, data: Path) -> dict[str, float]:
    """On holdout truck pixels: how the step-1 model pseudo-labels them for step 2 (the share whose
    best candidate is truck with path probability above 0.5 and 0.2, and the median probability),
    and truck's mean logit there after step 1 and after step 2."""
    import torch

    from topics.trainer.checkpoint import Checkpoint
    from topics.trainer.dataset import SegmentationSamples
    from topics.trainer.decision import decide
    from topics.trainer.plan import resolve_plan

    out: dict[str, float] = {}
    for step in (1, 2):
        checkpoint = Checkpoint.load(folder / f"step{step}.pt")
        space, model = checkpoint.class_space(), checkpoint.build_model().eval()
        truck = list(space.names).index("truck")
        samples = SegmentationSamples(resolve_plan(checkpoint.config, data, folder / "cache").holdout, space.eval_lut, cache=False)
        decode, candidates = torch.from_numpy(space.decode_matrix), torch.tensor(space.candidates, dtype=torch.long)
        logits, predicted, log_prob = [], [], []
        with torch.no_grad():
            for index in range(len(samples)):
                image, label = samples[index]
                mask = label == truck
                if mask.any():
                    z = model(image[None]).full_logits(label.shape)
                    best, best_log_prob = decide(z, decode, candidates)
                    logits.append(z[0, truck][mask])
                    predicted.append(best[0][mask])
                    log_prob.append(best_log_prob[0][mask])
        z, best, prob = torch.cat(logits), torch.cat(predicted), torch.cat(log_prob).exp()
        out[f"truck_logit_step{step}"] = float(z.mean())
        if step == 1:
            is_truck = best == truck
            out["pseudo_above_0.5"] = float((is_truck & (prob > 0.5)).float().mean())
            out["pseudo_above_0.2"] = float((is_truck & (prob > 0.2)).float().mean())
            out["median_probability_of_best"] = float(prob.median())
    return out


def table(results: dict) -> str:
    lines = ["| variant | step | " + " | ".join(CLASSES) + " | base | all | grad norm |", "|---|---|" + "---|" * (len(CLASSES) + 3)]
    for name, per_seed in results.items():
        for step in map(str, range(1, 6)):
            rows = [m["steps"][step] for m in per_seed]
            cells = [fmt([r["holdout"]["iou"].get(c) for r in rows]) for c in CLASSES]
            lines.append(f"| {name} | {step} | " + " | ".join(cells) + f" | {fmt([r['holdout']['miou_base'] for r in rows])} | "
                         f"{fmt([r['holdout']['miou_all'] for r in rows])} | {fmt([r['final_losses']['grad_norm'] for r in rows])} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, required=True, help="synthetic Cityscapes at 128x256 (the paper-tables scale)")
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0])
    parser.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=list(VARIANTS))
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--gradient-groups", action="store_true", help="also record step 1's first-iteration gradient per group")
    parser.add_argument("--report", type=Path)
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    with ThreadPoolExecutor(args.jobs) as pool:  # the bases first, so that no two jobs train the same one
        list(pool.map(lambda job: base(*job, args), [(m, s) for s in args.seeds for m in ("topics", "mib")]))
        jobs = [(name, seed) for seed in args.seeds for name in args.variants]
        metrics = dict(zip(jobs, pool.map(lambda job: increments(*job, args), jobs)))
    results = {name: [metrics[(name, s)] for s in args.seeds] for name in args.variants}
    coverage = {f"{name}_s{s}": truck_pseudo_labels(args.out / f"{name}_s{s}", args.data)
                for name in args.variants if VARIANTS[name][1] == "topics"  # the path-product rule this measures
                and "pseudo_label_rule" not in VARIANTS[name][2].get("method_options", {}) for s in args.seeds}
    groups = {f"{m}_s{s}": gradient_groups(m, s, args) for m in ("topics", "mib") for s in args.seeds} if args.gradient_groups else {}
    text = [f"Synthetic Cityscapes 14-1 ({args.data}), 24 base + 6 incremental epochs, 64x128 crops; seeds "
            f"{' '.join(map(str, args.seeds))}; every variant starts from its method's base step of the same seed. "
            "IoU and mIoU (%) on **holdout** (20 % of the training images), mean ± std over seeds; grad norm: before clipping, "
            "mean over the step's last epoch.", "", "| variant | |", "|---|---|"]
    text += [f"| {name} | {VARIANTS[name][0]} |" for name in args.variants]
    text += ["", table(results)]
    if groups:
        names = sorted({g for values in groups.values() for g in values} - {"total"})
        text += ["", "Gradient norm per parameter group at the first iteration of step 1 (before clipping):", "",
                 "| run | total | " + " | ".join(names) + " |", "|---|---|" + "---|" * len(names)]
        text += [f"| {run} | {values['total']:.2f} | " + " | ".join(f"{values[g]:.2f}" if g in values else "-" for g in names) + " |"
                 for run, values in groups.items()]
    text += ["", "Holdout truck pixels (variants with the default path-product pseudo-labels): the share the step-1 model pseudo-labels as truck for step 2 (best candidate truck, path "
             "probability above 0.5, the default threshold, or 0.2), the median path probability of the best candidate, and truck's "
             "mean logit there after step 1 and step 2:", "",
             "| run | pseudo-labelled > 0.5 | > 0.2 | median probability | truck logit, step 1 | step 2 |", "|---|---|---|---|---|---|"]
    text += [f"| {run} | {c['pseudo_above_0.5']:.2f} | {c['pseudo_above_0.2']:.2f} | {c['median_probability_of_best']:.2f} | "
             f"{c['truck_logit_step1']:+.2f} | {c['truck_logit_step2']:+.2f} |" for run, c in coverage.items()]
    last = {name: statistics.mean(m["steps"]["5"]["holdout"]["miou_all"] for m in per_seed) for name, per_seed in results.items()}
    report = "\n".join(text)
    print(report)
    if args.report:
        write_report(args.report, "New leaves in short increments: TOPICS against MiB", report,
                     {"results": {n: [m["steps"] for m in r] for n, r in results.items()}, "gradient_groups": groups, "truck_pseudo_labels": coverage,
                      "final_all": last})


if __name__ == "__main__":
    main()
