"""Speed of a restricted decision against today's, in onnxruntime, at 20 and 112 candidates.

Today's decision stage upsamples every candidate's score map bilinearly to the image and takes the
argmax (Resize + ArgMax). The restricted rule of ``decision_candidates.py`` that kept every image at
≥ 99.9 % agreement — per quad of 2×2 cells, the 4 cells' best candidates and the 3 best by the quad
mean (7 slots) — is built here with standard ops: edge Pad, 4 Slices, ArgMax / TopK at the output
stride, GatherElements of the 7 slots' corner scores, then at full resolution two column Gathers,
two row Gathers, the bilinear blend and an ArgMax over 7, and one GatherElements for the label.
Both graphs take the (1, N, h, w) scores and return (1, H, W) labels; static shapes, random
scores (the time does not depend on the values). The restricted graph's labels are checked against
the rule's PyTorch form (``decision_candidates.restricted_decision``); its agreement with the exact
decision on trained models is what ``decision_candidates.py`` measures.

    .venv/bin/python benchmarks/decision_restricted_speed.py --json benchmarks/results/decision_restricted_speed.json
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
from pathlib import Path

import numpy as np
import torch
from onnx import TensorProto, helper

from topics.export.fold import GraphBuilder
from topics.onnx_session import cpu_session
from topics.timing import interleaved_times

sys.path.insert(0, str(Path(__file__).resolve().parent))
from decision_candidates import restricted_decision as rule_in_torch  # noqa: E402  (the rule's reference)

END = np.iinfo(np.int64).max
SLOTS_BY_MEAN = 3


def _model(g: GraphBuilder, candidates: int, low: tuple[int, int], size: tuple[int, int]) -> bytes:
    graph = helper.make_graph(g.nodes, "decision", [helper.make_tensor_value_info("scores", TensorProto.FLOAT, [1, candidates, *low])],
                              [helper.make_tensor_value_info("labels", TensorProto.INT64, [1, *size])], g.initializers)
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 18)])
    model.ir_version = 10
    return model.SerializeToString()


def exact_decision(candidates: int, low: tuple[int, int], size: tuple[int, int]) -> bytes:
    g = GraphBuilder("exact")
    full = g.op("Resize", ["scores", "", "", g.const("size", np.array([1, candidates, *size], np.int64))], mode="linear",
                coordinate_transformation_mode="half_pixel")
    g.op("ArgMax", [full], output="labels", axis=1, keepdims=0)
    return _model(g, candidates, low, size)


def source_cells(low: int, high: int) -> tuple[np.ndarray, np.ndarray]:
    """Per output index, the quad (row of the edge-padded grid) and the blend weight: the source
    coordinate (i + 0.5)·low/high − 0.5, shifted by the one-cell pad."""
    position = (np.arange(high, dtype=np.float64) + 0.5) * (low / high) + 0.5
    quad = np.floor(position).astype(np.int64)
    return quad, (position - quad).astype(np.float32)


def restricted_decision(candidates: int, low: tuple[int, int], size: tuple[int, int]) -> bytes:
    g = GraphBuilder("restricted")
    (h, w), (height, width) = low, size
    padded = g.op("Pad", ["scores", g.const("pads", np.array([0, 0, 1, 1, 0, 0, 1, 1], np.int64))], mode="edge")
    axes = g.const("axes", np.array([2, 3], np.int64))
    corners = [g.op("Slice", [padded, g.const(f"s{a}{b}", np.array([a, b], np.int64)),
                              g.const(f"e{a}{b}", np.array([END if a else -1, END if b else -1], np.int64)), axes])
               for a in (0, 1) for b in (0, 1)]
    best = [g.op("ArgMax", [c], axis=1, keepdims=1) for c in corners]
    total = g.op("Add", [g.op("Add", [corners[0], corners[1]]), g.op("Add", [corners[2], corners[3]])])
    by_mean = "restricted/top_by_mean_indices"  # TopK has two outputs; GraphBuilder.op makes one
    g.nodes.append(helper.make_node("TopK", [total, g.const("k", np.array([SLOTS_BY_MEAN], np.int64))],
                                    ["restricted/top_by_mean_values", by_mean], name="restricted/TopK", axis=1))
    slots = g.op("Concat", [*best, by_mean], axis=1)  # (1, 7, h + 1, w + 1)
    values = [g.op("GatherElements", [c, slots], axis=1) for c in corners]
    qy, fy = source_cells(h, height)
    qx, fx = source_cells(w, width)
    cols, col_weight = g.const("qx", qx), g.const("fx", fx.reshape(1, 1, 1, -1))
    rows, row_weight = g.const("qy", qy), g.const("fy", fy.reshape(1, 1, -1, 1))

    def blend(a: str, b: str, weight: str) -> str:
        return g.op("Add", [a, g.op("Mul", [g.op("Sub", [b, a]), weight])])

    top = blend(g.op("Gather", [values[0], cols], axis=3), g.op("Gather", [values[1], cols], axis=3), col_weight)
    bottom = blend(g.op("Gather", [values[2], cols], axis=3), g.op("Gather", [values[3], cols], axis=3), col_weight)
    scores = blend(g.op("Gather", [top, rows], axis=2), g.op("Gather", [bottom, rows], axis=2), row_weight)  # (1, 7, H, W)
    slot = g.op("ArgMax", [scores], axis=1, keepdims=0)  # (1, H, W)
    cells = (h + 1) * (w + 1)
    cell_of_pixel = (qy[:, None] * (w + 1) + qx[None, :]).reshape(1, -1)
    index = g.op("Add", [g.op("Mul", [g.op("Reshape", [slot, g.const("flat", np.array([1, -1], np.int64))]),
                                      g.const("cells", np.array(cells, np.int64))]), g.const("cell_of_pixel", cell_of_pixel)])
    picked = g.op("GatherElements", [g.op("Reshape", [slots, g.const("flat2", np.array([1, -1], np.int64))]), index], axis=1)
    g.op("Reshape", [picked, g.const("image", np.array([1, height, width], np.int64))], output="labels")
    return _model(g, candidates, low, size)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--rounds", type=int, default=11)
    parser.add_argument("--runs", type=int, default=20)
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    size, low = (256, 512), (32, 64)
    calls, feeds, matches = {}, {}, {}
    for candidates in (20, 112):
        scores = np.random.default_rng(candidates).normal(0, 3, (1, candidates, *low)).astype(np.float32)
        exact = cpu_session(exact_decision(candidates, low, size), args.threads)
        restricted = cpu_session(restricted_decision(candidates, low, size), args.threads)
        feeds[candidates] = {"scores": scores}
        reference = rule_in_torch(torch.from_numpy(scores), size, f"corner-top1+mean-top{SLOTS_BY_MEAN}").numpy()
        matches[candidates] = float((restricted.run(None, feeds[candidates])[0] == reference).mean())
        calls[f"exact/{candidates}"] = lambda s=exact, f=feeds[candidates]: s.run(None, f)
        calls[f"restricted/{candidates}"] = lambda s=restricted, f=feeds[candidates]: s.run(None, f)
    medians = {name: statistics.median(times) for name, times in interleaved_times(calls, args.rounds, args.runs).items()}
    for name, ms in medians.items():
        print(f"{name:16s} {ms:6.2f} ms")
    for candidates, share in matches.items():
        print(f"{candidates} candidates: restricted / exact {medians[f'restricted/{candidates}'] / medians[f'exact/{candidates}']:.2f}x; "
              f"the graph decides as the rule's PyTorch form on {100 * share:.2f} % of pixels")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"threads": args.threads, "size": list(size), "rounds": args.rounds, "runs": args.runs,
                                         "median_ms": medians, "graph_matches_rule": matches}, indent=1))


if __name__ == "__main__":
    main()
