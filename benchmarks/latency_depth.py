"""Benchmark: onnxruntime latency across taxonomy depths, end to end and head only.

Trees: Cityscapes H2, H4 and H6 (20 classes each), and generated trees over the 111 Mapillary
classes + void: a flat one (depth 1, the class-count reference) and deeper, wider ones of depth 8
and 10 with about 150 nodes; and, for class-count scaling at a fixed depth, generated depth-4
trees over the first 19, 39, 79 and 111 Mapillary classes + void (20 … 112 classes, nodes = 1.35 ×
classes). Every model has all classes of its tree (one task) and the same
network; weights are random (latency does not depend on them). End to end = the exported model on
a 256x512 image; head only = the folded head + decision from the embedding. Variants run
interleaved in rounds; medians. Targets: H6 / H2 <= 1.03; depth-10 150-node / H2 <= 1.10.

    .venv/bin/python benchmarks/latency_depth.py --json runs/bench/latency_depth.json --plot runs/bench/latency_depth.png
"""

from __future__ import annotations

import argparse
import json
import statistics
from pathlib import Path

import numpy as np
import torch
from onnx import TensorProto, helper

from topics.export.decode_plan import plan_decode
from topics.export.exporter import build_onnx
from topics.export.fold import GraphBuilder, decision, hyperbolic_head
from topics.label_specs import MAPILLARY
from topics.onnx_session import cpu_session
from topics.protocol import Protocol, Setting, plan_protocol
from topics.taxonomy import Taxonomy, TaxonomyNode, load_taxonomy
from topics.timing import interleaved_times
from topics.trainer.config import ModelConfig
from topics.trainer.model import SegmentationNet


def generated_tree(depth: int, target_nodes: int, seed: int = 0, classes: int = 111) -> Taxonomy:
    """A tree over the first ``classes`` of the 111 Mapillary classes (+ void) of the given depth and
    about ``target_nodes`` nodes: a spine of depth − 1 internal nodes fixes the depth, the other
    internal nodes hang at random below it, and the classes are spread over the internal nodes
    (each gets at least one)."""
    rng = np.random.default_rng(seed)
    leaves = [l for l in MAPILLARY.labels if l.evaluated and l.id not in MAPILLARY.void_ids][:classes]
    nodes = [TaxonomyNode("void", None, tuple(MAPILLARY.void_ids))]
    if depth <= 1:
        return Taxonomy(name=f"flat-{len(leaves)}", dataset="mapillary", nodes=tuple(nodes + [TaxonomyNode(l.name, None, (l.id,)) for l in leaves]))
    parent: dict[str, str | None] = {}
    level: dict[str, int] = {}
    for i in range(depth - 1):  # the spine
        parent[f"n{i}"], level[f"n{i}"] = (f"n{i - 1}" if i else None), i + 1
    for i in range(depth - 1, target_nodes - len(leaves) - 1):
        host = rng.choice([n for n in parent if level[n] <= depth - 2])
        parent[f"n{i}"], level[f"n{i}"] = str(host), level[str(host)] + 1
    internal = list(parent)
    hosts = [internal[depth - 2]] + internal  # the deepest spine node first: the depth is reached
    hosts += [str(h) for h in rng.choice(internal, size=len(leaves) - len(hosts))]
    nodes += [TaxonomyNode(n, parent[n], ()) for n in internal]
    nodes += [TaxonomyNode(leaf.name, host, (leaf.id,)) for leaf, host in zip(leaves, hosts)]
    return Taxonomy(name=f"depth{depth}-{len(leaves) + 1}", dataset="mapillary", nodes=tuple(nodes))


CLASS_COUNTS = (19, 39, 79, 111)
"""Mapillary classes (+ void) of the fixed-depth class-count sweep."""


def one_task_step(taxonomy: Taxonomy):
    leaves = tuple(taxonomy.names[i] for i in taxonomy.leaves)
    ordered = ("void",) + tuple(n for n in leaves if n != "void")
    protocol = Protocol(name="all", dataset=taxonomy.dataset, setting=Setting.BACKGROUND, tasks=(ordered,))
    return plan_protocol(protocol, taxonomy)[0]


def head_only_model(step, plan, embed_dim: int, seed: int) -> bytes:
    g, hier, out = GraphBuilder("head"), GraphBuilder("hierarchy"), GraphBuilder("output")
    rng = np.random.default_rng(seed)
    offsets = rng.normal(0, 0.05, (step.num_classes, embed_dim))
    normals = rng.normal(0, 0.1, (step.num_classes, embed_dim))
    logits = hyperbolic_head(g, "embedding", offsets, normals, 2.0, 1.0)
    decision(hier, out, logits, "image", plan, None)
    graph = helper.make_graph(g.nodes + hier.nodes + out.nodes, "head",
                              [helper.make_tensor_value_info("embedding", TensorProto.FLOAT, ["b", embed_dim, "h", "w"]),
                               helper.make_tensor_value_info("image", TensorProto.UINT8, ["b", "H", "W", 3])],
                              [helper.make_tensor_value_info("labels", TensorProto.INT64, None)], g.initializers + hier.initializers + out.initializers)
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 18)])
    model.ir_version = 10
    return model.SerializeToString()


def medians(times: dict[str, list[float]]) -> dict[str, float]:
    return {name: statistics.median(values) for name, values in times.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--rounds", type=int, default=7)
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--size", default="256x512")
    parser.add_argument("--json", type=Path)
    parser.add_argument("--plot", type=Path)
    args = parser.parse_args()
    height, width = (int(v) for v in args.size.split("x"))
    trees = {name: load_taxonomy(name, "cityscapes") for name in ("h2", "h4", "h6")}
    trees.update({"flat-112": generated_tree(1, 0), "depth8-150": generated_tree(8, 150, 1), "depth10-150": generated_tree(10, 150, 2)})
    trees.update({f"depth4-c{n + 1}": generated_tree(4, round(1.35 * (n + 1)), 3, n) for n in CLASS_COUNTS})
    torch.manual_seed(0)
    config = ModelConfig()
    image = np.random.default_rng(0).integers(0, 256, (1, height, width, 3), dtype=np.uint8)
    embedding = np.random.default_rng(1).normal(0, 1, (1, config.embed_dim, (height - 1) // 8 + 1, (width - 1) // 8 + 1)).astype(np.float32)
    e2e, head, info = {}, {}, {}
    for name, tree in trees.items():
        step = one_task_step(tree)
        plan = plan_decode(step, 0.5)
        model = SegmentationNet(config, step.num_classes).eval()
        proto = build_onnx(model, step, plan, None)
        full, only = cpu_session(proto.SerializeToString(), args.threads), cpu_session(head_only_model(step, plan, config.embed_dim, 0), args.threads)
        e2e[name] = lambda s=full: s.run(["labels"], {"image": image})
        head[name] = lambda s=only: s.run(["labels"], {"embedding": embedding, "image": image})
        info[name] = {"depth": tree.max_depth, "nodes": len(tree), "classes": len(step.candidates)}
    end_to_end = medians(interleaved_times(e2e, args.rounds, args.runs))
    head_only = medians(interleaved_times(head, args.rounds, args.runs))
    rows = {name: {**info[name], "end_to_end_ms": end_to_end[name], "head_ms": head_only[name],
                   "end_to_end_vs_h2": end_to_end[name] / end_to_end["h2"], "head_vs_h2": head_only[name] / head_only["h2"]} for name in trees}
    print(f"{'tree':14s}{'depth':>6}{'nodes':>7}{'classes':>8}{'e2e ms':>9}{'÷H2':>7}{'head ms':>9}{'÷H2':>7}")
    for name, r in rows.items():
        print(f"{name:14s}{r['depth']:>6}{r['nodes']:>7}{r['classes']:>8}{r['end_to_end_ms']:>9.2f}{r['end_to_end_vs_h2']:>7.3f}{r['head_ms']:>9.2f}{r['head_vs_h2']:>7.3f}")
    print("targets: H6 / H2 <= 1.03 end to end; depth10-150 / H2 <= 1.10 end to end")
    scaling = class_count_scaling(rows)
    for name, r in scaling.items():
        print(f"class-count scaling at depth 4: {name} ({r['classes']} classes) {r['end_to_end_vs_20']:.3f}x end to end, "
              f"{r['head_vs_20']:.3f}x head + decision (target 112 classes <= 1.15x)")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"threads": args.threads, "size": [height, width], "rounds": args.rounds, "runs": args.runs,
                                         "trees": rows, "class_count_scaling_depth4": scaling}, indent=1))
    if args.plot:
        plot(rows, args.plot)


def class_count_scaling(rows: dict) -> dict:
    """The fixed-depth sweep against its 20-class tree: end-to-end and head + decision ratios."""
    sweep = {name: r for name, r in rows.items() if name.startswith("depth4-c")}
    reference = sweep[f"depth4-c{CLASS_COUNTS[0] + 1}"]
    return {name: {"classes": r["classes"], "nodes": r["nodes"], "end_to_end_vs_20": r["end_to_end_ms"] / reference["end_to_end_ms"],
                   "head_vs_20": r["head_ms"] / reference["head_ms"]} for name, r in sweep.items()}


def plot(rows: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(rows)
    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    x = np.arange(len(names))
    ax.bar(x - 0.2, [rows[n]["end_to_end_ms"] for n in names], 0.4, label="end to end")
    ax.bar(x + 0.2, [rows[n]["head_ms"] for n in names], 0.4, label="head + decision only")
    ax.set_xticks(x, [f"{n}\n(d{rows[n]['depth']}, {rows[n]['nodes']} nodes)" for n in names], fontsize=7)
    ax.set_ylabel("median latency (ms)")
    ax.set_title("onnxruntime latency across taxonomy depths (256x512)")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)


if __name__ == "__main__":
    main()
