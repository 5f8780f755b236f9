"""Benchmark: the decision stage's share of end-to-end time, by wall clock, dynamic and static exports.

The decision stage (issue 12: hierarchy + upsample + argmax + output maps) is what the graph does
after the head's logits. Its cost here is measured without the profiler (whose per-node overhead
inflates a stage of many small nodes): each model is timed beside a copy of itself cut at the
logits (the same body and head, no decision; one copy for exports that differ only in their
decision), interleaved round by round, and

    decision ms = median over rounds of (model − cut),  share = median over rounds of (1 − cut / model),

pairs within a round, so that the machine's slower and faster phases cancel. With ``--before``,
the static export's change is likewise the median over rounds of (after − before). Each model
is also profiled (``--profile-runs``): the decision nodes' kernel time by op type, the answer to
where its time goes.

Models: random weights (latency does not depend on them) over the Cityscapes H2 tree (20 classes)
and ``latency_depth``'s 112-class depth-4 tree (151 nodes), and, with ``--checkpoint``, trained
checkpoints (parity gate on ``--data``'s val images). Each is exported dynamic (run at ``--size``)
and static at ``--size``; with ``--before REV`` the static export is also written with
``export/fold.py`` of that revision, the comparison of a change to the decision graph.

    .venv/bin/python benchmarks/decision_share.py --before HEAD --checkpoint runs/demo/topics-14-1/step5.pt \\
        --data runs/demo/data --json benchmarks/results/decision_share.json
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
from pathlib import Path

import numpy as np
import onnx
from onnx import TensorProto, helper

from topics.export import exporter
from topics.onnx_session import cpu_session
from topics.runtime.bench import environment
from topics.runtime.profile import node_kernel_ms, stage_of
from topics.timing import interleaved_times

sys.path.insert(0, str(Path(__file__).parent))
from fold_before_after import fold_at, folded_by, random_models  # noqa: E402


def cut_at_logits(model: bytes) -> bytes:
    """``model`` with the head's logits (the first hierarchy node's input) as its only output and
    every node that does not lead to them removed."""
    proto = onnx.load_from_string(model)
    logits = next(n for n in proto.graph.node if n.name.startswith("hierarchy/")).input[0]
    needed, kept = {logits}, []
    for node in reversed(proto.graph.node):
        if needed.intersection(node.output):
            kept.append(node)
            needed.update(name for name in node.input if name)
    del proto.graph.node[:]
    proto.graph.node.extend(reversed(kept))
    initializers = [t for t in proto.graph.initializer if t.name in needed]
    del proto.graph.initializer[:]
    proto.graph.initializer.extend(initializers)
    del proto.graph.output[:]
    proto.graph.output.append(helper.make_tensor_value_info(logits, TensorProto.FLOAT, None))
    return proto.SerializeToString()


def decision_profile(model: bytes, image: np.ndarray, threads: int, runs: int, folder: Path) -> dict:
    """Where the decision's kernel time goes under onnxruntime's profiler (``runs`` runs after one
    warm-up): milliseconds per run by op type over the hierarchy/ and output/ nodes, and how many of
    those nodes take under 20 µs (shape arithmetic, mostly)."""
    session = cpu_session(model, threads, profile_prefix=str(folder / "profile"))
    for _ in range(runs + 1):
        session.run(None, {"image": image})
    nodes, _ = node_kernel_ms(session.end_profiling(), skip_runs=1)
    decision = {name: entry for name, entry in nodes.items() if stage_of(name) in ("hierarchy", "output")}
    by_op: dict[str, float] = {}
    for op, ms in decision.values():
        by_op[op] = by_op.get(op, 0.0) + ms
    small = [ms for _, ms in decision.values() if ms < 0.02]
    return {"kernel_ms": sum(by_op.values()), "by_op_ms": dict(sorted(by_op.items(), key=lambda kv: -kv[1])),
            "nodes": len(decision), "nodes_under_20us": len(small), "under_20us_ms": sum(small)}


def exports(args, folder: Path, size: tuple[int, int]) -> dict[str, bytes]:
    """"MODEL dynamic|static[ before]" -> ONNX bytes."""
    before = fold_at(args.before, folder) if args.before else None
    variants = [("dynamic", None, None), ("static", size, None)] + ([("static before", size, before)] if before else [])
    models = {}
    for name, model, step, plan in random_models(("h2", "depth4-112")):
        for label, static, fold in variants:
            with folded_by(fold):
                models[f"{name} {label}"] = exporter.build_onnx(model, step, plan, static).SerializeToString()
    for index, checkpoint in enumerate(args.checkpoint):
        for label, static, fold in variants:
            out = folder / f"m{index}-{label.replace(' ', '-')}.onnx"
            with folded_by(fold):
                exporter.export_checkpoint(checkpoint, out, exporter.ExportConfig(static_size=static), args.data)
            models[f"{checkpoint} {label}"] = out.read_bytes()
    return models


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--checkpoint", type=Path, action="append", default=[])
    parser.add_argument("--data", type=Path, help="dataset of the checkpoints (parity gate)")
    parser.add_argument("--before", help="git revision whose export/fold.py also writes the static export")
    parser.add_argument("--size", default="256x512")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--rounds", type=int, default=21)
    parser.add_argument("--runs", type=int, default=10)
    parser.add_argument("--profile-runs", type=int, default=20, help="runs of each model under the profiler (where the decision's time goes)")
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    if args.checkpoint and args.data is None:
        parser.error("--checkpoint needs --data")
    size = tuple(int(v) for v in args.size.split("x"))
    image = np.random.default_rng(0).integers(0, 256, (1, *size, 3), dtype=np.uint8)
    with tempfile.TemporaryDirectory() as folder:
        models = exports(args, Path(folder), size)
        profiles = {name: decision_profile(model, image, args.threads, args.profile_runs, Path(folder)) for name, model in models.items()}
    sessions, cut_of, cuts = {}, {}, {}
    for name, model in models.items():
        sessions[name] = cpu_session(model, args.threads)
        cut = cut_at_logits(model)  # byte-identical for exports that differ only in the decision: timed once
        cut_of[name] = cuts.setdefault(cut, f"cut {len(cuts)}")
        if cut_of[name] not in sessions:
            sessions[cut_of[name]] = cpu_session(cut, args.threads)
    calls = {name: (lambda s=s, outputs=[o.name for o in s.get_outputs()]: s.run(outputs, {"image": image})) for name, s in sessions.items()}
    times = interleaved_times(calls, args.rounds, args.runs)
    rows = {}
    for name in models:
        full, cut = np.array(times[name]), np.array(times[cut_of[name]])
        rows[name] = {"end_to_end_ms": statistics.median(full), "without_decision_ms": statistics.median(cut),
                      "decision_ms": float(np.median(full - cut)), "decision_share": float(np.median(1 - cut / full))}
        rows[name]["decision_profile"] = profiles[name]
        print(f"{name:60s} {rows[name]['end_to_end_ms']:7.2f} ms   decision {rows[name]['decision_ms']:5.2f} ms   "
              f"share {100 * rows[name]['decision_share']:5.1f} %")
        top = ", ".join(f"{op} {ms:.2f}" for op, ms in list(profiles[name]["by_op_ms"].items())[:6])
        print(f"{'':60s} profiled decision {profiles[name]['kernel_ms']:.2f} ms: {top}; {profiles[name]['nodes_under_20us']} of "
              f"{profiles[name]['nodes']} nodes under 20 us ({profiles[name]['under_20us_ms']:.2f} ms)")
        if name.endswith(" static before"):
            after = np.array(times[name.removesuffix(" before")])
            change = after - full
            rows[name.removesuffix(" before")]["vs_before_ms"] = {"median": float(np.median(change)), "q25": float(np.percentile(change, 25)),
                                                                   "q75": float(np.percentile(change, 75)), "faster_rounds": int((change < 0).sum())}
            print(f"{'':60s} static after - before: {np.median(change):+.2f} ms per round (median; "
                  f"quartiles {np.percentile(change, 25):+.2f} / {np.percentile(change, 75):+.2f}), faster in {(change < 0).sum()} of {len(change)} rounds")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"size": list(size), "threads": args.threads, "rounds": args.rounds, "runs": args.runs,
                                         "before": args.before, "environment": environment(), "models": rows, "all_ms": times}, indent=1))


if __name__ == "__main__":
    main()
