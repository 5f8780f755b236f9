"""Speed of the shipped restricted decision against the full one, in onnxruntime, at 20 and 112 candidates.

The full decision upsamples every candidate's score map bilinearly to the image and takes the
argmax (Resize + ArgMax). The shipped one (``topics.export.fold.restricted_argmax``, the graph
form of ``topics.trainer.decision.quad_restricted_max``) blends only each quad's 7 slots — the 4
cells' best candidates and the 3 best by the quad mean — to full resolution. Both graphs take the
(1, N, h, w) scores and return (1, H, W) labels; static sizes, random scores (the time does not
depend on the values). The restricted graph's labels are checked against its PyTorch twin,
the trainer's ``quad_restricted_max``; its agreement with the exact decision on
trained models is what ``decision_candidates.py`` and ``tests/trainer/test_quad_decision.py`` measure.

    .venv/bin/python benchmarks/decision_restricted_speed.py --json benchmarks/results/decision_restricted_speed.json
"""

from __future__ import annotations

import argparse
import json
import statistics
from pathlib import Path

import numpy as np
import torch
from onnx import TensorProto, helper

from topics.export.fold import GraphBuilder, restricted_argmax
from topics.onnx_session import cpu_session
from topics.timing import interleaved_times
from topics.trainer.decision import quad_restricted_max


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


def restricted_decision(candidates: int, low: tuple[int, int], size: tuple[int, int]) -> bytes:
    """The shipped decision stage (``topics.export.fold.restricted_argmax``) with a constant size."""
    g = GraphBuilder("output")
    labels, _ = restricted_argmax(g, "scores", g.const("size", np.array(size, np.int64)), candidates)
    g.op("Squeeze", [labels, g.const("axis", np.array([1], np.int64))], output="labels")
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
        reference = quad_restricted_max(torch.from_numpy(scores), size)[1].numpy()
        matches[candidates] = float((restricted.run(None, feeds[candidates])[0] == reference).mean())
        calls[f"exact/{candidates}"] = lambda s=exact, f=feeds[candidates]: s.run(None, f)
        calls[f"restricted/{candidates}"] = lambda s=restricted, f=feeds[candidates]: s.run(None, f)
    medians = {name: statistics.median(times) for name, times in interleaved_times(calls, args.rounds, args.runs).items()}
    for name, ms in medians.items():
        print(f"{name:16s} {ms:6.2f} ms")
    for candidates, share in matches.items():
        print(f"{candidates} candidates: restricted / exact {medians[f'restricted/{candidates}'] / medians[f'exact/{candidates}']:.2f}x; "
              f"the graph decides as quad_restricted_max on {100 * share:.2f} % of pixels")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"threads": args.threads, "size": list(size), "rounds": args.rounds, "runs": args.runs,
                                         "median_ms": medians, "graph_matches_rule": matches}, indent=1))


if __name__ == "__main__":
    main()
