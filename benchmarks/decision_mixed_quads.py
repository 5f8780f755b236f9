"""Benchmark: the shipped dense decision against one that resolves only the pixels of mixed quads (measured, not shipped).

Issue 12 suggested deciding at the output stride and resolving only where neighbouring cells
disagree. The variant here is exact: where a quad's 4 corners have the same best candidate c, c
beats every other slot at the 4 corners and so at every pixel of the quad (a difference of bilinear
blends is bilinear, and a bilinear function positive at the corners is positive inside). So every
pixel takes slot 0 and its blend (one map instead of 7); NonZero finds the pixels of mixed quads,
which gather their quad's 7 slots × 4 corner scores, blend them and take the best; ScatterND
writes them over. The shipped graph (``topics.export.fold.restricted_argmax``) blends all 7 slots
at every pixel. Both give the same labels (reported). The variant's cost grows with the share of
pixels in mixed quads, which depends on the model and the image, so every model runs on a random
noise image and, with ``--data``, on its first val image: random-weight H2 and 112-class (depth-4)
models and, with ``--checkpoint``, a trained one. Interleaved rounds, medians, end to end.

    .venv/bin/python benchmarks/decision_mixed_quads.py --checkpoint runs/demo/topics-14-1/step5.pt --data runs/demo/data \\
        --json benchmarks/results/decision_mixed_quads.json
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
from pathlib import Path
from unittest import mock

import cv2
import numpy as np
import onnx
from onnx import helper

from topics.data.layout import find_samples
from topics.export import exporter, fold
from topics.export.fold import SCORES, GraphBuilder, quad_slots
from topics.images import read_image
from topics.onnx_session import cpu_session
from topics.runtime.bench import environment
from topics.timing import interleaved_times
from topics.trainer.decision import QUAD_SLOTS_BY_MEAN, source_quads

sys.path.insert(0, str(Path(__file__).parent))
from fold_before_after import random_models  # noqa: E402


def mixed_quads_argmax(g: GraphBuilder, scores: str, size: str, candidates: int, labels: str | None = None,
                       stride: int | None = None) -> tuple[str, str]:
    """``restricted_argmax``'s signature and outputs, resolving per pixel only inside mixed quads
    (``stride`` is None here: the exports compared are dynamic)."""
    one, ax1, minus1 = (g.const(n, np.array([v], np.int64)) for n, v in (("one_i", 1), ("ax1", 1), ("minus1", -1)))
    padded, corners, slots = quad_slots(g, scores, candidates)
    quads = g.op("Shape", [slots])  # (B, K, h + 1, w + 1)
    (rows, row_weight), (cols, col_weight) = (fold._source_quads(g, fold._dim(g, quads, axis), fold._dim(g, size, axis - 2)) for axis in (2, 3))
    pairs = fold._corner_pairs(g, padded, slots, quads)  # [tl | tr], [bl | br]: (B, K, h + 1, 2(w + 1))
    cell_of_pixel = g.op("Add", [g.op("Mul", [g.op("Unsqueeze", [rows, ax1]), fold._dim(g, quads, 3)]), cols])  # (H, W) into (h + 1)·(w + 1)
    per_batch = g.op("Concat", [fold._dim(g, quads, 0), minus1], axis=0)
    flat_pixels = g.op("Reshape", [cell_of_pixel, g.const("row", np.array([1, -1], np.int64))])
    at_pixels = g.op("Expand", [flat_pixels, g.op("Concat", [fold._dim(g, quads, 0), g.op("Shape", [flat_pixels], start=1)], axis=0)])  # (B, H·W)
    # every pixel: slot 0, its candidate and its blend (horizontal MatMul at the quad rows, then vertical)
    first = [g.const("s0", np.array([0], np.int64)), one, ax1]
    label = g.op("GatherElements", [g.op("Reshape", [g.op("Slice", [slots, *first]), per_batch]), at_pixels], axis=1)
    blend = fold._column_blend(g, cols, col_weight, fold._dim(g, quads, 3))
    pair_rows = g.op("Concat", [minus1, g.op("Mul", [fold._dim(g, quads, 3), g.const("two", np.array([2], np.int64))])], axis=0)
    at_w = g.op("Concat", [fold._dim(g, quads, 0), one, fold._dim(g, quads, 2), fold._dim(g, size, 1)], axis=0)
    top, bottom = (g.op("Reshape", [g.op("MatMul", [g.op("Reshape", [g.op("Slice", [pair, *first]), pair_rows]), blend]), at_w]) for pair in pairs)
    down = g.op("Unsqueeze", [row_weight, one])
    best = g.op("Reshape", [g.op("Add", [g.op("Gather", [top, rows], axis=2),
                                         g.op("Mul", [g.op("Gather", [g.op("Sub", [bottom, top]), rows], axis=2), down])]), per_batch])
    # pixels of mixed quads: all 7 slots from a per-quad table of their corner scores
    four = g.op("Concat", corners, axis=1)
    spread = g.op("Sub", [g.op("ReduceMax", [four, ax1]), g.op("ReduceMin", [four, ax1])])  # 0 where the 4 corners agree
    mixed = g.op("NonZero", [g.op("GatherElements", [g.op("Reshape", [spread, per_batch]), at_pixels], axis=1)])  # (2, P)
    batch, pixel = (g.op("Gather", [mixed, g.const(f"nz{i}", np.array(i, np.int64))], axis=0) for i in (0, 1))
    grid = g.op("Mul", [fold._dim(g, quads, 2), fold._dim(g, quads, 3)])
    quad = g.op("Add", [g.op("Mul", [batch, grid]), g.op("Gather", [g.op("Reshape", [cell_of_pixel, minus1]), pixel])])  # (P,)
    k = 4 + min(QUAD_SLOTS_BY_MEAN, candidates)
    split = g.op("Concat", [fold._dim(g, quads, 0), fold._dim(g, quads, 1), fold._dim(g, quads, 2), g.const("two", np.array([2], np.int64)),
                            fold._dim(g, quads, 3)], axis=0)
    table = g.op("Reshape", [g.op("Transpose", [g.op("Concat", [g.op("Reshape", [pair, split]) for pair in pairs], axis=3)], perm=[0, 2, 4, 3, 1]),
                             g.const("quad_rows", np.array([-1, 4 * k], np.int64))])  # (B·(h + 1)·(w + 1), 4K): tl, tr, bl, br
    corner = [f"{g.prefix}/corner_{i}" for i in range(4)]
    g.nodes.append(helper.make_node("Split", [g.op("Gather", [table, quad], axis=0), g.const("sizes", np.full(4, k, np.int64))], corner,
                                    name=f"{g.prefix}/Split_corners", axis=1))  # (P, K) each
    width = fold._dim(g, size, 1)
    y = g.op("Div", [pixel, width])
    fx = g.op("Unsqueeze", [g.op("Gather", [col_weight, g.op("Sub", [pixel, g.op("Mul", [y, width])])]), ax1])  # (P, 1)
    fy = g.op("Unsqueeze", [g.op("Gather", [row_weight, y]), ax1])
    tl, tr, bl, br = corner
    upper = g.op("Add", [tl, g.op("Mul", [g.op("Sub", [tr, tl]), fx])])
    lower = g.op("Add", [bl, g.op("Mul", [g.op("Sub", [br, bl]), fx])])
    blended = g.op("Add", [upper, g.op("Mul", [g.op("Sub", [lower, upper]), fy])])  # (P, K)
    slot = g.op("ArgMax", [blended], axis=1, keepdims=1)
    slot_table = g.op("Reshape", [g.op("Transpose", [slots], perm=[0, 2, 3, 1]), g.const("slot_rows", np.array([-1, k], np.int64))])
    mixed_label = g.op("Reshape", [g.op("GatherElements", [g.op("Gather", [slot_table, quad], axis=0), slot], axis=1), minus1])
    mixed_best = g.op("Reshape", [g.op("GatherElements", [blended, slot], axis=1), minus1])
    where = g.op("Transpose", [mixed], perm=[1, 0])  # (P, 2)
    plane = g.op("Concat", [fold._dim(g, quads, 0), fold._dim(g, size, 0), width], axis=0)
    return (g.op("Reshape", [g.op("ScatterND", [label, where, mixed_label]), plane], output=labels),
            g.op("Reshape", [g.op("ScatterND", [best, where, mixed_best]), plane]))


def mixed_share(model: bytes, image: np.ndarray) -> float:
    """Share of ``image``'s pixels whose quad's 4 corners have different best candidates."""
    proto = onnx.load_from_string(model)
    proto.graph.output.append(helper.make_tensor_value_info(SCORES, onnx.TensorProto.FLOAT, None))
    scores = cpu_session(proto.SerializeToString(), 1).run([SCORES], {"image": image})[0]
    best = np.pad(scores.argmax(axis=1), ((0, 0), (1, 1), (1, 1)), mode="edge")
    h, w = scores.shape[-2:]
    corners = np.stack([best[:, a:a + h + 1, b:b + w + 1] for a in (0, 1) for b in (0, 1)])
    rows, cols = (source_quads(low, high)[0].numpy() for low, high in ((h, image.shape[1]), (w, image.shape[2])))
    return float((corners.max(axis=0) != corners.min(axis=0))[:, rows][:, :, cols].mean())


def exports(args, folder: Path) -> dict[str, dict[str, bytes]]:
    """model name -> {"dense": shipped graph, "mixed": the variant}."""
    models = {}
    for name, model, step, plan in random_models():
        if name in ("h2", "depth4-112"):
            models[name] = {"dense": exporter.build_onnx(model, step, plan, None).SerializeToString()}
            with mock.patch.object(fold, "restricted_argmax", mixed_quads_argmax):
                models[name]["mixed"] = exporter.build_onnx(model, step, plan, None).SerializeToString()
    for index, path in enumerate(args.checkpoint):
        out = folder / f"m{index}.onnx"
        exporter.export_checkpoint(path, out, exporter.ExportConfig(), args.data)
        models[str(path)] = {"dense": out.read_bytes()}
        with mock.patch.object(fold, "restricted_argmax", mixed_quads_argmax):
            exporter.export_checkpoint(path, out, exporter.ExportConfig(), args.data)
        models[str(path)]["mixed"] = out.read_bytes()
    return models


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--checkpoint", type=Path, action="append", default=[])
    parser.add_argument("--data", type=Path, help="dataset of the checkpoints (parity gate) and of the val image")
    parser.add_argument("--size", default="256x512", help="HxW of both images (the val image is resized)")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--rounds", type=int, default=11)
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    if args.checkpoint and args.data is None:
        parser.error("--checkpoint needs --data")
    height, width = (int(v) for v in args.size.lower().split("x"))
    images = {"noise": np.random.default_rng(0).integers(0, 256, (1, height, width, 3), dtype=np.uint8)}
    if args.data is not None:
        first = find_samples(args.data, "cityscapes", "val")[0]
        images["val"] = cv2.resize(read_image(first.image), (width, height), interpolation=cv2.INTER_LINEAR)[None]
    with tempfile.TemporaryDirectory() as folder:
        models = exports(args, Path(folder))
    sessions = {(name, kind): cpu_session(blob, args.threads) for name, pair in models.items() for kind, blob in pair.items()}
    rows = {}
    for name, pair in models.items():
        for key, image in images.items():
            dense, mixed = (sessions[name, kind].run(None, {"image": image}) for kind in ("dense", "mixed"))
            rows[f"{name} @{key}"] = {"mixed_share": mixed_share(pair["dense"], image), "labels_agree": float((dense[0] == mixed[0]).mean()),
                                      "hierarchy_agree": float((dense[2] == mixed[2]).mean())}
    times = interleaved_times({f"{name} {kind} @{key}": (lambda s=s, image=image: s.run(None, {"image": image}))
                               for (name, kind), s in sessions.items() for key, image in images.items()}, args.rounds, args.runs)
    medians = {name: statistics.median(values) for name, values in times.items()}
    for label, row in rows.items():
        name, key = label.rsplit(" @", 1)
        row["dense_ms"], row["mixed_ms"] = medians[f"{name} dense @{key}"], medians[f"{name} mixed @{key}"]
        print(f"{label:48s} dense {row['dense_ms']:7.2f} ms, mixed-quads {row['mixed_ms']:7.2f} ms ({row['mixed_ms'] / row['dense_ms']:.3f}x);"
              f" {100 * row['mixed_share']:5.1f} % of pixels in mixed quads; labels agree on {100 * row['labels_agree']:.3f} %")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"size": [height, width], "threads": args.threads, "rounds": args.rounds, "runs": args.runs,
                                         "environment": environment(), "models": rows, "all_ms": times}, indent=1))


if __name__ == "__main__":
    main()
