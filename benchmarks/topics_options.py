"""Choose TOPICS's rule options by measurement on the held-out training images (never on val).

Each variant is one ``topics-train`` run on protocol 14-1 (the base step, or every step for the
pseudo-label rule) that differs from the default configuration in one setting; the decision rule
changes only inference, so it is scored on the default run's checkpoints. The table reports the
mIoU on the held-out 20 % of the training images (``holdout``, what chooses the defaults) and,
for reference only, on val. Runs resume; rerunning the command trains only what is missing.

    .venv/bin/python benchmarks/topics_options.py --data runs/demo/data --out runs/options \\
        --epochs-base 20 --epochs-incremental 8 --seeds 0 1 --jobs 2

The decision scores and internal-node IoU of a finished run are kept in its folder
(``decisions.json``, ``internal_node_iou.json``), so a ``--report-only`` call reads them.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import statistics
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from paper_tables import fmt, write_preset  # noqa: E402  (shared with the paper tables)

# name -> (description, extra topics-train options, preset, whole protocol?); whole-protocol runs
# start from the base step of the run named in BASE_FROM (the same base model, compared from step 1 on)
VARIANTS: dict[str, tuple[str, list[str], dict, bool]] = {
    "flat_ce": ("flat softmax CE (finetune, Euclidean head): reference point", ["--method", "finetune", "--head", "euclidean"], {}, False),
    "default": ("baseline: the paper's rules (internal nodes weighted 1, path-product, all ancestors, CE over reached pixels, "
                "sigmoid CE inputs), learnable scales, no clipping, stride 4", [], {}, False),
    "as_main": ("head as before: Guo clipping r = 1, no learnable scales", [], {"model": {"clip_radius": 1.0, "learnable_scales": False}}, False),
    "clip": ("learnable scales + Guo clipping r = 1", [], {"model": {"clip_radius": 1.0}}, False),
    "top_level": ("tree-min over {self, top-level ancestor} (reference)", [], {"method_options": {"tree_min_ancestors": "top-level"}}, False),
    "ce_all_pixels": ("per-level CE averaged over all pixels (reference)", [], {"method_options": {"level_ce_normalisation": "all-pixels"}}, False),
    "ce_logits": ("per-level CE on the descendant-max logits (HSSN) instead of their sigmoids", [],
                  {"method_options": {"level_ce_input": "logits"}}, False),
    "internal0.5": ("tree-min terms of internal nodes weighted 0.5 (leaves 1)", [], {"method_options": {"internal_node_weight": 0.5}}, False),
    "internal0.25": ("tree-min terms of internal nodes weighted 0.25", [], {"method_options": {"internal_node_weight": 0.25}}, False),
    "internal0": ("tree-min terms of leaves only (internal nodes get only the ancestor-min pushes)", [],
                  {"method_options": {"internal_node_weight": 0.0}}, False),
    "internal0_ce_all_pixels": ("leaves-only tree-min and per-level CE over all pixels (the two best changes together)", [],
                               {"method_options": {"internal_node_weight": 0.0, "level_ce_normalisation": "all-pixels"}}, False),
    "internal0_ce_logits": ("leaves-only tree-min and per-level CE on the descendant-max logits (HSSN)", [],
                           {"method_options": {"internal_node_weight": 0.0, "level_ce_input": "logits"}}, False),
    "stride1": ("loss stride 1 (full label resolution)", [], {"schedule": {"loss_stride": 1}}, False),
    "flat_bce": ("hyperbolic head, flat BCE over the leaves (no taxonomy)", [], {"method_options": {"hierarchical_loss": "flat-bce"}}, False),
    "pl_product": ("14-1 all steps, pseudo-labels by path product > 0.5", [], {"method_options": {"pseudo_label_rule": "path-product"}}, True),
    "pl_sum": ("14-1 all steps, pseudo-labels by σ(path sum) > 0.5 (reference)", [], {"method_options": {"pseudo_label_rule": "path-sum"}}, True),
    "inc_internal0.25": ("14-1 all steps, internal nodes weighted 0.25, pseudo-labels by path product", [],
                         {"method_options": {"internal_node_weight": 0.25}}, True),
    "inc_internal0.25_sum": ("14-1 all steps, internal nodes weighted 0.25, pseudo-labels by σ(path sum)", [],
                             {"method_options": {"internal_node_weight": 0.25, "pseudo_label_rule": "path-sum"}}, True),
    "inc_internal0": ("14-1 all steps, tree-min terms of leaves only, pseudo-labels by path product", [],
                      {"method_options": {"internal_node_weight": 0.0}}, True),
    "inc_internal0_ce_logits": ("14-1 all steps, leaves-only tree-min, per-level CE on logits, pseudo-labels by path product", [],
                                {"method_options": {"internal_node_weight": 0.0, "level_ce_input": "logits"}}, True),
    "inc_internal0_ce_logits_base": ("14-1 all steps from the internal0_ce_logits base step, sigmoid per-level CE from step 1 on", [],
                                     {"method_options": {"internal_node_weight": 0.0}}, True),
    "inc_internal0_ce_logits_sum": ("14-1 all steps, leaves-only tree-min, per-level CE on logits, pseudo-labels by σ(path sum) (reference)",
                                    [], {"method_options": {"internal_node_weight": 0.0, "level_ce_input": "logits",
                                                            "pseudo_label_rule": "path-sum"}}, True),
    "inc_ce_logits_kd1": ("14-1 all steps, the defaults plus old-node sigmoid distillation on background pixels, weight 1 (not in the paper)",
                          [], {"method_options": {"internal_node_weight": 0.0, "level_ce_input": "logits", "distillation_weight": 1.0}}, True),
    "inc_ce_logits_kd10": ("14-1 all steps, the defaults plus old-node sigmoid distillation on background pixels, weight 10 (not in the paper)",
                           [], {"method_options": {"internal_node_weight": 0.0, "level_ce_input": "logits", "distillation_weight": 10.0}}, True),
    "mib": ("14-1 all steps, MiB (flat softmax, its own base step): reference point", ["--method", "mib"], {}, True),
    "inc_internal0_sum": ("14-1 all steps, tree-min terms of leaves only, pseudo-labels by σ(path sum)", [],
                          {"method_options": {"internal_node_weight": 0.0, "pseudo_label_rule": "path-sum"}}, True),
}
BASE_FROM = {"pl_product": "default", "pl_sum": "default", "inc_internal0.25": "internal0.25", "inc_internal0.25_sum": "internal0.25",
             "inc_internal0": "internal0", "inc_internal0_sum": "internal0", "inc_internal0_ce_logits": "internal0_ce_logits",
             "inc_internal0_ce_logits_base": "internal0_ce_logits",
             "inc_internal0_ce_logits_sum": "internal0_ce_logits", "inc_ce_logits_kd1": "internal0_ce_logits",
             "inc_ce_logits_kd10": "internal0_ce_logits"}
BASELINE = {"internal_node_weight": 1.0, "tree_min_ancestors": "all", "level_ce_normalisation": "reached", "level_ce_input": "sigmoid",
            "decision": "path-product", "pseudo_label_rule": "path-product"}
"""The rules every TOPICS variant starts from (the paper's text), pinned so that changing a code
default does not change what a variant measures; each variant changes one of them."""

RARE = ("pole", "traffic-light", "traffic-sign", "person", "rider")


def train(name: str, seed: int, args) -> Path:
    description, options, preset, whole = VARIANTS[name]
    folder = args.out / f"{name}_s{seed}"
    if (folder / "done").is_file():
        return folder
    folder.mkdir(parents=True, exist_ok=True)
    cmd = [str(Path(sys.executable).parent / "topics-train"), "--data", str(args.data), "--out", str(folder), "--protocol", "14-1",
           "--seed", str(seed), "--epochs-base", str(args.epochs_base), "--epochs-incremental", str(args.epochs_incremental),
           "--threads", str(args.threads), *options]
    if not whole:
        cmd += ["--steps", "0:0"]
    elif name in BASE_FROM and not (folder / "step0.pt").exists():
        # the same base model as the run it compares with (the rules differ only from step 1 on)
        base = args.out / f"{BASE_FROM[name]}_s{seed}" / "step0.pt"
        while BASE_FROM[name] in args.variants and not base.is_file():
            time.sleep(10)  # that run is still training its base step
        if base.is_file():
            (folder / "step0.pt").write_bytes(base.read_bytes())
    if "--method" not in options:  # a TOPICS variant: the baseline rules, then the variant's change
        preset = {**preset, "method_options": {**BASELINE, **preset.get("method_options", {})}}
    if preset:
        write_preset(folder / "preset.toml", preset)
        cmd += ["--config", str(folder / "preset.toml")]
    result = subprocess.run(cmd, capture_output=True, text=True)
    if result.returncode != 0:
        raise SystemExit(f"{name} seed {seed} failed: {result.stderr.strip().splitlines()[-1] if result.stderr else result.returncode}")
    (folder / "done").write_text("trained\n")
    print(f"finished {name} seed {seed}", flush=True)
    return folder


def decision_scores(folder: Path, data: Path) -> dict[str, dict]:
    """Holdout and val metrics of ``folder``'s last checkpoint under each decision rule."""
    import torch

    from topics.metrics import step_metrics
    from topics.trainer.checkpoint import Checkpoint
    from topics.trainer.decision import DecisionRule
    from topics.trainer.evaluate import evaluate_confusion
    from topics.trainer.methods import StepContext, make_method
    from topics.trainer.plan import resolve_plan

    path = max(folder.glob("step[0-9]*.pt"), key=lambda p: int(p.stem[4:].split(".")[0]))
    checkpoint = Checkpoint.load(path)
    config = checkpoint.config
    plan = resolve_plan(config, data, folder / "cache")
    space = checkpoint.class_space()
    model = checkpoint.build_model()
    out = {}
    for rule in DecisionRule:
        options = dataclasses.replace(config.options, decision=rule)
        method = make_method("topics", options)
        ctx = StepContext(space, None, None, torch.Generator())
        out[rule.value] = {split: step_metrics(evaluate_confusion(model, method, ctx, samples, 4), space)
                           for split, samples in (("holdout", plan.holdout), ("val", plan.eval_samples))}
    return out


def internal_node_iou(folder: Path, data: Path) -> float | None:
    """Mean IoU (%) of the internal nodes on holdout at ``folder``'s base step: node v predicted
    where its path probability Π σ(z_a) over A(v) reaches 0.5, true where the label lies below v.
    Low when internal nodes are not trained to reject other branches (the hierarchy map needs them)."""
    import numpy as np
    import torch

    from topics.trainer.checkpoint import Checkpoint
    from topics.trainer.choices import HeadKind
    from topics.trainer.dataset import SegmentationSamples
    from topics.trainer.decision import stable_logsigmoid
    from topics.trainer.plan import resolve_plan

    checkpoint = Checkpoint.load(folder / "step0.pt")
    if checkpoint.flat or checkpoint.config.model.head is not HeadKind.HYPERBOLIC:
        return None
    plan = resolve_plan(checkpoint.config, data, folder / "cache")
    space = checkpoint.class_space()
    model = checkpoint.build_model().eval()
    internal = [v for v in range(space.num_classes) if (space.parent == v).any()]
    below = torch.from_numpy(space.ancestor_matrix[:, internal].astype(bool))  # [label, v]: label ∈ D(v)
    path = torch.from_numpy(space.ancestor_matrix[internal].astype(np.float32))  # [v, a]: a ∈ A(v)
    counts = torch.zeros(3, len(internal))
    samples = SegmentationSamples(plan.holdout, space.eval_lut, cache=False)
    with torch.no_grad():
        for index in range(len(samples)):
            image, label = samples[index]
            z = model(image[None]).full_logits(label.shape)[0]
            predicted = torch.einsum("va,ahw->vhw", path, stable_logsigmoid(z)) >= np.log(0.5)
            valid = label != 255
            truth = below[label.clamp_max(space.num_classes - 1)].permute(2, 0, 1) & valid
            predicted &= valid
            counts += torch.stack([(predicted & truth).sum((1, 2)), (predicted & ~truth).sum((1, 2)), (~predicted & truth).sum((1, 2))])
    tp, fp, fn = counts
    has_truth = (tp + fn) > 0
    return float((tp / (tp + fp + fn).clamp_min(1))[has_truth].mean() * 100)


def scored(folder: Path, name: str, score, data: Path):
    """``score(folder, data)``, kept in ``folder/name.json`` so that a rerun only reads it."""
    from topics.files import atomic_write_text

    cache = folder / f"{name}.json"
    if cache.is_file():
        return json.loads(cache.read_text())["value"]
    value = score(folder, data)
    atomic_write_text(cache, json.dumps({"value": value}))
    return value


def summary(metrics: dict, split: str) -> dict:
    steps = metrics["steps"]
    last = steps[max(steps, key=int)][split]
    first = steps[min(steps, key=int)][split]
    rare = [last["iou"][c] for c in RARE if last["iou"].get(c) is not None]
    return {"base_step0": first["miou_base"], "all": last["miou_all"], "novel": last.get("miou_novel"),
            "rare": statistics.mean(rare) if rare else None}


def report(results: dict, decisions: dict, internal: dict, args) -> str:
    lines = [f"TOPICS option comparison on synthetic 14-1 ({args.data}), {args.epochs_base} base + {args.epochs_incremental} "
             f"incremental epochs, seeds {' '.join(map(str, args.seeds))} (a row's seeds in brackets); mIoU (%), mean ± std over seeds.",
             "Defaults are chosen on **holdout** (20 % of the training images); val is shown for reference only.", "",
             "| variant | holdout: base after step 0 | holdout: all (last step) | holdout: novel | holdout: rare classes | "
             "holdout: internal nodes (step 0) | val: all |",
             "|---|---|---|---|---|---|---|"]
    for name, per_seed in results.items():
        hold = [summary(m, "holdout") for m in per_seed]
        val = [summary(m, "val") for m in per_seed]
        lines.append(f"| {name} [{len(per_seed)}]: {VARIANTS[name][0]} | {fmt(h['base_step0'] for h in hold)} | {fmt(h['all'] for h in hold)} | "
                     f"{fmt(h['novel'] for h in hold)} | {fmt(h['rare'] for h in hold)} | {fmt(internal[name])} | {fmt(v['all'] for v in val)} |")
    for which, per_seed in decisions.items():
        for rule in ("path-product", "path-sum"):
            hold = [d[rule]["holdout"] for d in per_seed]
            val = [d[rule]["val"] for d in per_seed]
            lines.append(f"| decision {rule} on {which} [{len(per_seed)}] | - | {fmt(h['miou_all'] for h in hold)} | {fmt(h.get('miou_novel') for h in hold)} | "
                         f"- | - | {fmt(v['miou_all'] for v in val)} |")
    lines += ["", f"Rare classes: mean IoU of {', '.join(RARE)} on the last step. Internal nodes: mean IoU of the nodes with "
              "children, each predicted where its path probability reaches 0.5 (what the hierarchy map shows) and true where the "
              "label lies below it."]
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, required=True)
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--epochs-base", type=int, default=20)
    parser.add_argument("--epochs-incremental", type=int, default=8)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0])
    parser.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=list(VARIANTS))
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--report-only", action="store_true", help="train nothing: report the finished runs among those asked for")
    args = parser.parse_args()
    args.threads = max(1, 2 // args.jobs)
    args.out.mkdir(parents=True, exist_ok=True)
    # the default run first: the pseudo-label variants start from its base checkpoint
    order = [v for v in args.variants if v == "default"] + [v for v in args.variants if v != "default"]
    jobs = [(name, seed) for seed in args.seeds for name in order]
    if args.report_only:
        jobs = [(name, seed) for name, seed in jobs if (args.out / f"{name}_s{seed}" / "done").is_file()]
    jobs.sort(key=lambda job: job[0] in BASE_FROM)  # those wait for another run's base step
    with ThreadPoolExecutor(args.jobs) as pool:
        folders = dict(zip(jobs, pool.map(lambda job: train(job[0], job[1], args), jobs)))
    seeds = {name: [s for s in args.seeds if (name, s) in folders] for name in order}
    order = [name for name in order if seeds[name]]
    results = {name: [json.loads((folders[(name, s)] / "metrics.json").read_text()) for s in seeds[name]] for name in order}
    decisions = {}
    for which in ("default", "pl_product", "inc_internal0.25", "inc_internal0", "internal0", "internal0_ce_logits",
                  "inc_internal0_ce_logits", "inc_internal0_ce_logits_base", "inc_internal0_ce_logits_sum",
                  "inc_ce_logits_kd1", "inc_ce_logits_kd10"):
        if which in order:
            decisions[which] = [scored(folders[(which, s)], "decisions", decision_scores, args.data) for s in seeds[which]]
    internal = {name: [scored(folders[(name, s)], "internal_node_iou", internal_node_iou, args.data) for s in seeds[name]]
                for name in order}
    text = report(results, decisions, internal, args)
    (args.out / "options.md").write_text(text + "\n")
    (args.out / "options.json").write_text(json.dumps({"results": results, "decisions": decisions, "internal_node_iou": internal}, indent=1))
    print(text)


if __name__ == "__main__":
    main()
