"""Regenerate the paper's tables on the synthetic benchmark: methods x protocols, ablations,
per-step plots and a report on the paper's claims. One command; every run resumes.

    .venv/bin/python benchmarks/paper_tables.py --out runs/paper --quick            # about 3 minutes
    .venv/bin/python benchmarks/paper_tables.py --out runs/paper --jobs 2           # about 2 hours; rerun to resume
    .venv/bin/python benchmarks/paper_tables.py --out runs/paper --jobs 2 --resume-from benchmarks/results/paper/results.json
                                                                   # in a fresh checkout: only the runs that file lacks
    .venv/bin/python benchmarks/paper_tables.py --out runs/paper-mapillary --dataset mapillary --jobs 2   # Table II

Every experiment is one ``topics-train`` run folder under OUT/runs/; an interrupted command reruns
only what is missing. The same schedule applies to every method (CPU-sized versions of each
method's defaults). Outputs: OUT/report.md (tables and claims), OUT/results.json, OUT/*.png.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import shutil
import statistics
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

PROTOCOLS = ("14-1", "10-1", "7-18h", "7-5-4h")
METHODS = ("finetune", "mib", "plop", "mib-awt", "dkd", "microseg", "topics")
EUCLIDEAN = {"finetune", "mib", "plop", "mib-awt", "dkd", "microseg"}
MAPILLARY_PROTOCOLS = ("39-21h", "51-30")  # the Mapillary section: the paper's Table II on two of its four protocols


def group_names(protocol: str, dataset: str) -> tuple[str, str]:
    """Column names of the base and the later classes, e.g. ("1-14", "15-19") for 14-1."""
    from topics.protocol import load_protocol

    counts = [sum(name != "void" for name in task) for task in load_protocol(protocol, dataset).tasks]
    return f"1-{counts[0]}", f"{counts[0] + 1}-{sum(counts)}"


@dataclass(frozen=True)
class Mode:
    train: int
    val: int
    epochs_base: int
    epochs_incremental: int
    seeds: tuple[int, ...]
    protocols: tuple[str, ...]
    methods: tuple[str, ...]
    ablations: bool
    height: int = 128
    width: int = 256
    crop: str = "64x128"
    dataset: str = "cityscapes"
    curvatures: tuple[float, ...] = (0.1, 1.0, 2.0, 5.0, 10.0)
    taxonomies: tuple[str, ...] = ("h2", "h3a", "h4", "h4a", "h5a", "h6")
    schedule_ablation: bool = True


QUICK = Mode(train=60, val=20, epochs_base=2, epochs_incremental=1, seeds=(0,), protocols=("14-1", "7-18h"),
             methods=("finetune", "mib", "topics"), ablations=True, curvatures=(1.0, 2.0, 5.0), taxonomies=("h2", "h6"),
             schedule_ablation=False)
FULL = Mode(train=300, val=100, epochs_base=24, epochs_incremental=6, seeds=(0, 1, 2), protocols=PROTOCOLS,
            methods=METHODS, ablations=True)
"""The benchmark scale: half-resolution scenes (128x256) and quarter crops, as the demo's 256x512 scenes
and 128x256 crops scaled down 2x, so the whole run fits two hours on 2 cores (benchmarks/results/
learning_curves.md shows what the base step gives at 20 to 160 epochs at this scale)."""
MAPILLARY = dataclasses.replace(FULL, seeds=(0, 1), protocols=MAPILLARY_PROTOCOLS, ablations=False, dataset="mapillary")
QUICK_MAPILLARY = dataclasses.replace(QUICK, train=120, protocols=MAPILLARY_PROTOCOLS, ablations=False, dataset="mapillary")
"""``--dataset mapillary``: the same schedule on synthetic Mapillary scenes (all 111 classes, the
146-node tree), every method and both bounds on 39-21h and 51-30, no ablations (120 training images
in the quick version, the fewest that hold every class of both protocols). Two seeds, so that it fits
a session with room to spare: a seed is 18 runs, about 45 min with --jobs 2 (51-30's runs take twice
39-21h's); ``--seeds 3`` adds a third to the same folder's runs."""


@dataclass(frozen=True)
class Experiment:
    """One run: a method on a protocol with extra ``topics-train`` options."""

    name: str
    protocol: str
    method: str
    seed: int = 0
    options: tuple[str, ...] = ()
    preset: dict = field(default_factory=dict, compare=False, hash=False)
    base_from: str | None = None  # reuse step 0 of that experiment (same base training)


def ablations(mode: Mode) -> dict[str, list[tuple[str, Experiment]]]:
    """Ablation tables on 14-1 (seed 0): (row label, experiment) per table."""
    topics = Experiment("topics_14-1_s0", "14-1", "topics")
    share = topics.name

    def variant(name, preset=None, options=(), base=None):
        return Experiment(f"abl_{name}", "14-1", "topics", 0, tuple(options), preset or {}, base)

    flat_eu = {"model": {"head": "euclidean"}, "method_options": {"hierarchical_loss": "flat-bce"}}
    tables = {
        "elements": [
            ("Euclidean, no PL, flat BCE", variant("eu_nopl", {**flat_eu, "method_options": {**flat_eu["method_options"], "pseudo_labels": False,
                                                                                              "relation_weight": 0.0, "radius_weight": 0.0}})),
            ("Euclidean, PL, flat BCE", variant("eu_pl", {**flat_eu, "method_options": {**flat_eu["method_options"], "relation_weight": 0.0, "radius_weight": 0.0}},
                                                base="abl_eu_nopl")),
            ("hyperbolic, PL, flat BCE", variant("hy_pl", {"method_options": {"hierarchical_loss": "flat-bce", "relation_weight": 0.0, "radius_weight": 0.0}})),
            ("hyperbolic, PL, L_hier", variant("hy_pl_hier", {"method_options": {"relation_weight": 0.0, "radius_weight": 0.0}}, base=share)),
            ("  + L_dist", variant("hy_dist", {"method_options": {"relation_weight": 0.0}}, base=share)),
            ("  + L_rel (TOPICS)", topics),
            ("TOPICS without L_dist", variant("no_dist", {"method_options": {"radius_weight": 0.0}}, base=share)),
            ("TOPICS + old-node distillation (not in the paper)", variant("kd1", {"method_options": {"distillation_weight": 1.0}}, base=share)),
        ],
        "hierarchical loss": [
            ("flat BCE", variant("hy_pl_flatbce", {"method_options": {"hierarchical_loss": "flat-bce"}})),
            ("hierarchical BCE", variant("loss_hbce", {"method_options": {"hierarchical_loss": "hierarchical-bce"}})),
            ("hierarchical CE", variant("loss_hce", {"method_options": {"hierarchical_loss": "hierarchical-ce"}})),
            ("tree-min", topics),
            ("tree-min + margin", variant("loss_margin", {"method_options": {"hierarchical_loss": "tree-min+margin"}})),
        ],
        "curvature": [(f"c = {c}", variant(f"c{c}", options=("--curvature", str(c))) if c != 2.0 else topics)
                      for c in mode.curvatures],
        "taxonomy": [(name.upper(), variant(f"tax_{name}", options=("--taxonomy", name)) if name != "h6" else topics)
                     for name in mode.taxonomies],
        "incremental schedule": [] if not mode.schedule_ablation else [
            ("lr 0.01, base epochs (default)", topics),
            ("lr 0.001", variant("lr0.001", options=("--lr-incremental", "0.001"), base=share)),
            ("lr 0.05", variant("lr0.05", options=("--lr-incremental", "0.05"), base=share)),
            (f"{2 * mode.epochs_incremental} incremental epochs", variant("epochs2x", options=("--epochs-incremental", str(2 * mode.epochs_incremental)), base=share)),
        ],
        "new-class initialisation": [
            ("origin (reference)", topics),
            ("parent", variant("init_parent", {"method_options": {"new_class_init": "parent"}}, base=share)),
        ],
    }
    return {title: rows for title, rows in tables.items() if rows}


BOUNDS = ("joint", "joint-flat")
"""The two upper bounds: joint training with the TOPICS head and loss, and with a flat softmax head;
both train as many iterations as the whole incremental run."""


def bound_experiment(name: str, protocol: str, seed: int) -> Experiment:
    if name == "joint-flat":
        return Experiment(f"{name}_{protocol}_s{seed}", protocol, "joint", seed, ("--head", "euclidean"),
                          {"method_options": {"hierarchical": False}})
    return Experiment(f"{name}_{protocol}_s{seed}", protocol, "joint", seed)


def main_experiments(mode: Mode) -> list[Experiment]:
    runs = []  # seed-major, so an interrupted run already holds one complete seed
    for seed in mode.seeds:
        for protocol in mode.protocols:
            runs += [Experiment(f"{method}_{protocol}_s{seed}", protocol, method, seed) for method in mode.methods]
            runs += [bound_experiment(name, protocol, seed) for name in BOUNDS]
    return runs


def stronger_bound(results: dict, protocol: str, mode: Mode) -> str:
    """The joint variant with the higher mean all-class mIoU on ``protocol``: the upper bound."""
    return max(BOUNDS, key=lambda name: mean_of(results, f"{name}_{protocol}", mode) or -1.0)


def toml_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    return repr(value)


def write_preset(path: Path, preset: dict) -> None:
    lines = []
    for section, values in preset.items():
        lines.append(f"[{section}]")
        lines += [f"{key} = {toml_value(value)}" for key, value in values.items()]
    path.write_text("\n".join(lines) + "\n")


def train_arguments(experiment: Experiment, data: Path, folder: Path, mode: Mode, threads: int) -> list[str]:
    """The ``topics-train`` arguments of one experiment (its preset, if any, written into ``folder``)."""
    args = ["--data", str(data), "--out", str(folder), "--dataset", mode.dataset, "--protocol", experiment.protocol,
            "--method", experiment.method, "--seed", str(experiment.seed), "--epochs-base", str(mode.epochs_base),
            "--epochs-incremental", str(mode.epochs_incremental), "--crop", mode.crop, "--threads", str(threads),
            *experiment.options]
    if experiment.method in EUCLIDEAN and "--head" not in experiment.options:
        args += ["--head", "euclidean"]
    if experiment.preset:
        folder.mkdir(parents=True, exist_ok=True)
        write_preset(folder / "preset.toml", experiment.preset)
        args += ["--config", str(folder / "preset.toml")]
    return args


def run(experiment: Experiment, data: Path, out: Path, mode: Mode, log, threads: int) -> dict | None:
    """The experiment's metrics, training it unless a finished run is on disk; None if it failed."""
    folder = out / "runs" / experiment.name
    metrics = folder / "metrics.json"
    if metrics.is_file() and (folder / "done").is_file():
        return json.loads(metrics.read_text())
    folder.mkdir(parents=True, exist_ok=True)
    if experiment.base_from and not (folder / "step0.pt").exists():
        source = out / "runs" / experiment.base_from / "step0.pt"
        if source.is_file():
            shutil.copy(source, folder / "step0.pt")
    cmd = [str(Path(sys.executable).parent / "topics-train"), *train_arguments(experiment, data, folder, mode, threads)]
    start = time.perf_counter()
    log(f"running {experiment.name}")
    result = subprocess.run(cmd, capture_output=True, text=True)
    if result.returncode != 0:
        if (folder / "step0.pt").exists() and experiment.base_from and "another configuration" in result.stderr:
            (folder / "step0.pt").unlink()  # a copied base that does not fit: train it instead
            return run(Experiment(experiment.name, experiment.protocol, experiment.method, experiment.seed, experiment.options,
                                  experiment.preset, None), data, out, mode, log, threads)
        log(f"FAILED {experiment.name}: {result.stderr.strip().splitlines()[-1] if result.stderr else result.returncode}")
        return None
    (folder / "done").write_text(f"{time.perf_counter() - start:.0f} s\n")
    log(f"finished {experiment.name} in {time.perf_counter() - start:.0f} s")
    return json.loads(metrics.read_text())


def earlier_runs(source: Path, described: dict, without_seeds) -> tuple[dict[str, dict], dict[str, dict]]:
    """Per-run metrics and recorded configurations of an earlier run's results.json (e.g. a committed
    report's), whose mode must be this command's, seeds aside: run folders do not outlive a session,
    the committed results do."""
    try:
        earlier = json.loads(source.read_text())
    except (OSError, ValueError) as exc:
        raise SystemExit(f"error: cannot read --resume-from {source}: {exc}") from None
    if "metrics" not in earlier or "mode" not in earlier:
        raise SystemExit(f"error: {source} holds no per-run metrics (written before --resume-from existed); rerun those runs instead")
    if without_seeds(earlier["mode"]) != described:
        raise SystemExit(f"error: {source} holds runs of another mode than this command's; use the same options")
    return earlier["metrics"], earlier.get("configs", {})


def to_restore(metrics: dict[str, dict], out: Path, experiments: list[Experiment]) -> list[Experiment]:
    """The planned runs that ``metrics`` holds and OUT/runs/ has not finished."""
    return [e for e in experiments if e.name in metrics and not (out / "runs" / e.name / "done").is_file()]


def check_restored_configs(experiments: list[Experiment], configs: dict[str, dict], data: Path, out: Path, mode: Mode,
                           threads: int, log) -> None:
    """Refuse to restore runs whose recorded configuration (their ``run.json``) is not what this code
    would train for them now, e.g. runs made under TOPICS defaults that have changed since. The
    training precision is only reported: it follows the CPU that trained the run."""
    from typer.testing import CliRunner

    from topics.trainer.cli import train_app
    from topics.trainer.run_folder import RESULT_NEUTRAL, first_difference

    def result_settings(config: dict) -> dict:
        schedule = {k: v for k, v in config.get("schedule", {}).items() if k not in (*RESULT_NEUTRAL, "precision")}
        return {**config, "schedule": schedule}

    unrecorded, precisions, runner = [], {}, CliRunner()
    for experiment in experiments:
        recorded = configs.get(experiment.name)
        if recorded is None:
            unrecorded.append(experiment.name)
            continue
        folder = out / "runs" / experiment.name
        resolved = runner.invoke(train_app, [*train_arguments(experiment, data, folder, mode, threads), "--dry-run"])
        if resolved.exit_code != 0:
            raise SystemExit(f"error: cannot resolve the configuration of {experiment.name}: {resolved.output.strip()}")
        diff = first_difference(result_settings(recorded), result_settings(json.loads(resolved.output)))
        if diff:
            raise SystemExit(f"error: --resume-from: {experiment.name} was trained with another configuration ({diff}); "
                             "retrain it (drop --resume-from, or delete it from that file)")
        precision = recorded.get("schedule", {}).get("precision", "fp32")
        precisions[precision] = precisions.get(precision, 0) + 1
    if precisions:
        log(f"--resume-from: configurations of {sum(precisions.values())} run(s) match this code's; trained in "
            + ", ".join(f"{p} ({n})" for p, n in sorted(precisions.items())))
    if unrecorded:
        log(f"--resume-from: {len(unrecorded)} run(s) have no recorded configuration (a results.json from before "
            "configurations were recorded): restored unchecked")


def restore_runs(metrics: dict[str, dict], configs: dict[str, dict], out: Path, experiments: list[Experiment]) -> int:
    """Mark ``experiments`` finished under OUT/runs/ with their ``metrics`` (and recorded ``run.json``),
    so that only the missing runs train; the number restored."""
    from topics.files import atomic_write_text

    for experiment in experiments:
        folder = out / "runs" / experiment.name
        folder.mkdir(parents=True, exist_ok=True)
        atomic_write_text(folder / "metrics.json", json.dumps(metrics[experiment.name]))
        if experiment.name in configs:
            atomic_write_text(folder / "run.json", json.dumps(configs[experiment.name], indent=1))
        atomic_write_text(folder / "done", "restored by --resume-from\n")
    return len(experiments)


def final(metrics: dict) -> dict:
    return metrics["steps"][max(metrics["steps"], key=int)]["val"]


def first(metrics: dict) -> dict:
    return metrics["steps"][min(metrics["steps"], key=int)]["val"]


def fmt(values: list[float | None]) -> str:
    values = [v for v in values if v is not None]
    if not values:
        return "-"
    if len(values) == 1:
        return f"{values[0]:.2f}"
    return f"{statistics.mean(values):.2f} ± {statistics.stdev(values):.2f}"


def main_table(results: dict, mode: Mode) -> str:
    names = {p: group_names(p, mode.dataset) for p in mode.protocols}
    head = "| method | " + " | ".join(f"{p}: {names[p][0]} | {names[p][1]} | all" for p in mode.protocols) + " |"
    rows = [head, "|" + "---|" * (1 + 3 * len(mode.protocols))]
    labels = {"joint": "joint (TOPICS head)", "joint-flat": "joint (flat softmax head)"}
    for method in (*mode.methods, *BOUNDS):
        cells = []
        for protocol in mode.protocols:
            runs = [results[f"{method}_{protocol}_s{s}"] for s in mode.seeds]
            for key in ("miou_base", "miou_novel", "miou_all"):
                cells.append(fmt([final(r)[key] for r in runs]))
        rows.append(f"| {labels.get(method, method)} | " + " | ".join(cells) + " |")
    bound_cells = [cell for p in mode.protocols for cell in (labels[stronger_bound(results, p, mode)], "", "")]
    rows.append("| upper bound (the stronger joint) | " + " | ".join(bound_cells) + " |")
    return "\n".join(rows)


def degradation_table(results: dict, mode: Mode) -> str:
    rows = ["| method | " + " | ".join(f"{p}: base after step 0 | after last step | rel. degradation (%)" for p in mode.protocols) + " |",
            "|" + "---|" * (1 + 3 * len(mode.protocols))]
    for method in mode.methods:
        cells = []
        for protocol in mode.protocols:
            runs = [results[f"{method}_{protocol}_s{s}"] for s in mode.seeds]
            degr = [final(r).get("relative_degradation") for r in runs]
            cells += [fmt([first(r)["miou_base"] for r in runs]), fmt([final(r)["miou_base"] for r in runs]),
                      fmt([None if d is None else 100 * d for d in degr])]
        rows.append(f"| {method} | " + " | ".join(cells) + " |")
    return "\n".join(rows)


def ablation_table(rows: list[tuple[str, Experiment]], results: dict) -> str:
    lines = ["| variant | 1-14 after step 0 | 1-14 | 15-19 | all |", "|---|---|---|---|---|"]
    for label, experiment in rows:
        m = results[experiment.name]
        lines.append(f"| {label} | {fmt([first(m)['miou_base']])} | {fmt([final(m)['miou_base']])} | "
                     f"{fmt([final(m)['miou_novel']])} | {fmt([final(m)['miou_all']])} |")
    return "\n".join(lines)


def plot_steps(results: dict, mode: Mode, out: Path) -> list[str]:
    """mIoU (all, novel) after every step of the longest protocol run, one line per method."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    protocol = "10-1" if "10-1" in mode.protocols else mode.protocols[0]
    written = []
    for key, title, name in (("miou_all", "all classes", "steps_all.png"), ("miou_novel", "novel classes (Fig. 3 analog)", "steps_novel.png")):
        fig, ax = plt.subplots(figsize=(6.4, 4.0))
        for method in mode.methods:
            curves = []
            for seed in mode.seeds:
                steps = results[f"{method}_{protocol}_s{seed}"]["steps"]
                curves.append([steps[k]["val"][key] for k in sorted(steps, key=int)])
            mean = [statistics.mean([c[i] for c in curves if c[i] is not None] or [math.nan]) for i in range(len(curves[0]))]
            ax.plot(range(len(mean)), mean, marker="o", label=method)
        ax.set_xlabel("step")
        ax.set_ylabel(f"mIoU {title} (%)")
        ax.set_title(f"synthetic Cityscapes {protocol}: mIoU after every step")
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
        fig.tight_layout()
        fig.savefig(out / name, dpi=110)
        plt.close(fig)
        written.append(name)
    return written


def mean_of(results: dict, name: str, mode: Mode, key: str = "miou_all") -> float | None:
    values = [final(results[f"{name}_s{s}"])[key] for s in mode.seeds]
    values = [v for v in values if v is not None]
    return statistics.mean(values) if values else None


def claims(results: dict, mode: Mode, tables: dict) -> list[dict]:
    """Each qualitative claim of the paper: held or not, with the numbers it rests on."""
    out = []
    for protocol in mode.protocols:
        scores = {m: mean_of(results, f"{m}_{protocol}", mode) for m in mode.methods}
        best = max(scores, key=lambda m: -1 if scores[m] is None else scores[m])
        out.append({"claim": f"TOPICS has the best all-class mIoU on {protocol}", "held": best == "topics",
                    "numbers": {m: round(v, 2) for m, v in scores.items() if v is not None}})
    for protocol in mode.protocols:
        bound = stronger_bound(results, protocol, mode)
        ceiling = mean_of(results, f"{bound}_{protocol}", mode)
        incremental = {m: mean_of(results, f"{m}_{protocol}", mode) for m in mode.methods}
        out.append({"claim": f"the upper bound ({bound}) is at least as strong as every incremental method on {protocol}",
                    "held": ceiling is not None and all(v is None or v <= ceiling for v in incremental.values()),
                    "numbers": {bound: None if ceiling is None else round(ceiling, 2),
                                **{m: round(v, 2) for m, v in incremental.items() if v is not None}}})
    ft = [results[f"finetune_{p}_s{s}"] for p in mode.protocols for s in mode.seeds]
    degr = [final(r).get("relative_degradation") for r in ft if final(r).get("relative_degradation") is not None]
    out.append({"claim": "Euclidean fine-tuning without pseudo-labels collapses the base classes (relative degradation > 50 %)",
                "held": bool(degr) and statistics.mean(degr) > 0.5, "numbers": {"mean relative degradation (%)": round(100 * statistics.mean(degr), 1) if degr else None}})
    if mode.ablations:
        value = lambda name: final(results[name])["miou_all"]  # noqa: E731
        out.append({"claim": "hyperbolic beats Euclidean (PL, flat BCE)", "held": value("abl_hy_pl") > value("abl_eu_pl"),
                    "numbers": {"hyperbolic": round(value("abl_hy_pl"), 2), "Euclidean": round(value("abl_eu_pl"), 2)}})
        tm = value("topics_14-1_s0")
        out.append({"claim": "tree-min beats hierarchical BCE and CE", "held": tm > value("abl_loss_hbce") and tm > value("abl_loss_hce"),
                    "numbers": {"tree-min": round(tm, 2), "hierarchical BCE": round(value("abl_loss_hbce"), 2), "hierarchical CE": round(value("abl_loss_hce"), 2)}})
        deeper = {name: value(f"abl_tax_{name}") for name in mode.taxonomies if name not in ("h2", "h6")} | {"h6": tm}
        out.append({"claim": "deeper taxonomies beat H2", "held": all(v > value("abl_tax_h2") for v in deeper.values()),
                    "numbers": {"h2": round(value("abl_tax_h2"), 2), **{k: round(v, 2) for k, v in deeper.items()}}})
        out.append({"claim": "L_dist helps (PL + L_hier, then + L_dist)", "held": value("abl_hy_dist") > value("abl_hy_pl_hier"),
                    "numbers": {"without": round(value("abl_hy_pl_hier"), 2), "with L_dist": round(value("abl_hy_dist"), 2)}})
        out.append({"claim": "L_rel helps (TOPICS without L_rel, then with)", "held": tm > value("abl_hy_dist"),
                    "numbers": {"without L_rel": round(value("abl_hy_dist"), 2), "TOPICS": round(tm, 2)}})
        curv = {c: value(f"abl_c{c}") if c != 2.0 else tm for c in mode.curvatures}
        best_c = max(curv, key=curv.get)
        out.append({"claim": "c = 2 is near the best curvature (within 1 pp of the best)", "held": curv[2.0] >= curv[best_c] - 1.0,
                    "numbers": {f"c={c}": round(v, 2) for c, v in curv.items()}})
    return out


def write_report(out: Path, mode: Mode, results: dict, args, plots: list[str], claim_rows: list[dict], notes: str) -> None:
    lines = [
        f"# TOPICS paper tables on the synthetic {'Mapillary Vistas v2.0' if mode.dataset == 'mapillary' else 'Cityscapes'} benchmark",
        "",
        f"Command: `{' '.join(sys.argv)}`  ",
        f"Mode: {'quick' if args.quick else 'full'}{'' if mode == default_mode(args) else ' (resized by command-line overrides)'}; "
        f"{args.jobs} experiment(s) side by side; data: {mode.train} train + {mode.val} val synthetic images at {mode.height}x{mode.width} (seed 0), "
        f"training crops {mode.crop}; epochs: base {mode.epochs_base}, incremental {mode.epochs_incremental}; seeds: {', '.join(map(str, mode.seeds))}.  ",
        f"Machine: {os.cpu_count()} CPUs, {platform_line()}; mIoU (%) on the val split after the last step (mean ± std over seeds).",
        "",
        "## Main table",
        "",
        main_table(results, mode),
        "",
        "## Base-class degradation",
        "",
        degradation_table(results, mode),
        "",
    ]
    if mode.ablations:
        for title, rows in ablations(mode).items():
            lines += [f"## Ablation: {title} (14-1, seed 0)", "", ablation_table(rows, results), ""]
    lines += ["## Plots", ""] + [f"![{p}]({p})" for p in plots] + ["", "## Claims", "", "| claim | held | numbers |", "|---|---|---|"]
    lines += [f"| {c['claim']} | {'yes' if c['held'] else 'no'} | {json.dumps(c['numbers'])} |" for c in claim_rows]
    if notes:
        lines += ["", "## Notes on the claims", "", notes]
    (out / "report.md").write_text("\n".join(lines) + "\n")


def benchmark_data(data: Path | None, out: Path, mode: Mode) -> Path:
    """The dataset a mode's runs train on: ``data`` as given, else OUT/data, the mode's synthetic
    scenes, rendered on first use; checked against the mode's image size and format."""
    if data is None:
        data = out / "data"
        if not (data / "synthetic.json").is_file():
            from topics.data.synthetic import DataFormat, SyntheticConfig, generate_synthetic

            generate_synthetic(data, SyntheticConfig(train=mode.train, val=mode.val, height=mode.height, width=mode.width, seed=0,
                                                       format=DataFormat(mode.dataset)), overwrite=True)
    check_image_size(data, mode)
    return data


def add_comparison_options(parser) -> None:
    """The options shared by the scripts that compare variants at the full mode's scale, two seeds per
    protocol (``base_ce_input.py``, ``increment_length.py``)."""
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--data", type=Path, help="the paper tables' synthetic data (default: generated under OUT)")
    parser.add_argument("--protocols", nargs="+", default=list(PROTOCOLS), choices=PROTOCOLS)
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1])
    parser.add_argument("--jobs", type=int, default=1, help="runs side by side, 1 thread each")
    parser.add_argument("--report", type=Path, help="Markdown file to write (a .json with every run's metrics beside it)")


def run_in_waves(waves: list[list], train, jobs: int, name=lambda item: item.name) -> dict[str, dict | None]:
    """``train(item)`` for every item, ``jobs`` side by side, one wave after the other (a wave's runs
    may reuse the base steps of the waves before it); the metrics by ``name(item)``, None if it failed."""
    results: dict[str, dict | None] = {}
    for wave in waves:
        with ThreadPoolExecutor(max(1, jobs)) as pool:
            for item, metrics in zip(wave, pool.map(train, wave)):
                results[name(item)] = metrics
    return results


def check_image_size(data: Path, mode: Mode) -> None:
    """Stop, in one line, when a given synthetic dataset was rendered at another size or format than the mode's."""
    if not data.is_dir():
        raise SystemExit(f"error: {data}: data directory does not exist; omit --data to render the mode's synthetic scenes")
    stamp = data / "synthetic.json"
    if not stamp.is_file():
        return  # real data: its size is what it is
    described = json.loads(stamp.read_text())
    if (described.get("height"), described.get("width")) != (mode.height, mode.width):
        raise SystemExit(f"error: {data} holds {described.get('height')}x{described.get('width')} images, this mode uses "
                         f"{mode.height}x{mode.width}; regenerate it or omit --data")
    if described.get("format", "cityscapes") != mode.dataset:
        raise SystemExit(f"error: {data} holds {described.get('format')} scenes, this mode uses {mode.dataset}; regenerate it or omit --data")


def default_mode(args) -> Mode:
    if args.dataset == "mapillary":
        return QUICK_MAPILLARY if args.quick else MAPILLARY
    return QUICK if args.quick else FULL


def platform_line() -> str:
    import platform

    try:
        model = next(line.split(":", 1)[1].strip() for line in Path("/proc/cpuinfo").read_text().splitlines() if line.startswith("model name"))
    except (OSError, StopIteration):
        model = platform.processor() or "unknown CPU"
    return f"{model}, Python {platform.python_version()}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--quick", action="store_true", help="a small version (about 7 minutes on 2 cores)")
    parser.add_argument("--dataset", choices=("cityscapes", "mapillary"), default="cityscapes",
                        help="synthetic Cityscapes (the main tables and ablations) or Mapillary (the Table II section)")
    parser.add_argument("--data", type=Path, help="an existing synthetic dataset (default: generated under OUT)")
    parser.add_argument("--notes", type=Path, help="Markdown notes on the claims to include in the report")
    parser.add_argument("--jobs", type=int, default=1, help="experiments run side by side; CPU threads are split among them")
    for name in ("train", "val", "epochs-base", "epochs-incremental"):
        parser.add_argument(f"--{name}", type=int, help=f"override the mode's {name.replace('-', ' ')}")
    parser.add_argument("--seeds", type=int, help="override the number of seeds (0..N-1)")
    parser.add_argument("--resume-from", type=Path, help="an earlier results.json of the same mode (e.g. the committed report's): "
                                                         "its runs count as finished, only the others train")
    args = parser.parse_args()
    mode = default_mode(args)
    overrides = {key: getattr(args, key) for key in ("train", "val", "epochs_base", "epochs_incremental") if getattr(args, key)}
    if args.seeds:
        overrides["seeds"] = tuple(range(args.seeds))
    mode = dataclasses.replace(mode, **overrides)
    args.out.mkdir(parents=True, exist_ok=True)
    stamp = args.out / "mode.json"
    without_seeds = lambda values: {k: v for k, v in values.items() if k != "seeds"}  # noqa: E731 (more seeds only add runs)
    described = without_seeds(json.loads(json.dumps(vars(mode), default=list)))
    if stamp.is_file() and without_seeds(json.loads(stamp.read_text())) != described:
        raise SystemExit(f"error: {args.out} holds runs of another mode ({stamp.read_text()}); use another --out")
    earlier, earlier_configs = earlier_runs(args.resume_from, described, without_seeds) if args.resume_from else ({}, {})
    stamp.write_text(json.dumps(described, sort_keys=True))
    log = lambda text: print(f"[{time.strftime('%H:%M:%S')}] {text}", flush=True)  # noqa: E731
    data = benchmark_data(args.data, args.out, mode)
    experiments = main_experiments(mode)
    if mode.ablations:
        experiments += [e for rows in ablations(mode).values() for _, e in rows]
    unique = list({e.name: e for e in experiments}.values())
    jobs = max(1, args.jobs)
    threads = max(1, (os.cpu_count() or 1) // jobs)
    if args.resume_from:
        restorable = to_restore(earlier, args.out, unique)
        check_restored_configs(restorable, earlier_configs, data, args.out, mode, threads, log)
        log(f"restored {restore_runs(earlier, earlier_configs, args.out, restorable)} finished run(s) from {args.resume_from}")
    # Experiments that reuse another's base step wait until the first wave has trained it.
    results = run_in_waves([[e for e in unique if not e.base_from], [e for e in unique if e.base_from]],
                           lambda e: run(e, data, args.out, mode, log, threads), jobs)
    failed = [name for name, metrics in results.items() if metrics is None]
    if failed:
        raise SystemExit(f"error: {len(failed)} experiment(s) failed ({', '.join(failed)}); see the log, fix, rerun to resume")
    plots = plot_steps(results, mode, args.out)
    claim_rows = claims(results, mode, {})
    notes = args.notes.read_text() if args.notes else ""
    write_report(args.out, mode, results, args, plots, claim_rows, notes)
    # "metrics" holds the per-step metrics of every finished run in the folder (those of more seeds
    # included), so that --resume-from can continue from this file alone
    finished = [folder for folder in sorted((args.out / "runs").iterdir())
                if (folder / "done").is_file() and (folder / "metrics.json").is_file()]
    metrics = {folder.name: json.loads((folder / "metrics.json").read_text()) for folder in finished}
    # "configs" holds each run's run.json, so that --resume-from can check them against the code of the day
    configs = {folder.name: json.loads((folder / "run.json").read_text()) for folder in finished if (folder / "run.json").is_file()}
    (args.out / "results.json").write_text(json.dumps({"mode": vars(mode), "claims": claim_rows,
                                                       "final": {k: final(v) for k, v in results.items()},
                                                       "metrics": {**metrics, **results}, "configs": configs}, indent=1, default=list))
    log(f"wrote {args.out / 'report.md'}")


if __name__ == "__main__":
    main()
