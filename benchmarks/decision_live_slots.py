"""How many of a quad's 7 decision slots can still win: design input for pruning the shipped
decision (``topics.export.fold.restricted_argmax``) before its full-resolution work.

A slot is dead in its quad when an earlier slot scores at least as much at all 4 corners, or a
later one strictly more at all 4 (a pixel's score is a convex blend of its quad's corners, so a
dead slot never wins, ties going to the first slot as in the trainer). The full-resolution stage
could then run on K' slots, K' the largest live count of any quad in the image (tensor shapes are
per image). This reads the model's candidate scores at the output stride (the graph's internal
``hierarchy/scores``) on val images and reports the live-count histogram and K' per image.

    .venv/bin/python benchmarks/decision_live_slots.py runs/demo/topics-14-1.onnx --data runs/demo/data \\
        --images 12 --json benchmarks/results/decision_live_slots.json
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from topics.export.fold import SCORES
from topics.trainer.decision import QUAD_SLOTS_BY_MEAN


def quad_slot_corners(scores: np.ndarray) -> np.ndarray:
    """(N, h, w) candidate scores -> (4, K, h + 1, w + 1): each quad's 7 slots' scores at its tl,
    tr, bl, br corner (the slots as ``quad_restricted_max`` picks them, edge padding)."""
    padded = np.pad(scores, ((0, 0), (1, 1), (1, 1)), mode="edge")
    h, w = scores.shape[1:]
    corners = np.stack([padded[:, a:a + h + 1, b:b + w + 1] for a in (0, 1) for b in (0, 1)])  # (4, N, h + 1, w + 1)
    by_mean = np.argsort(-corners.sum(0), axis=0, kind="stable")[:QUAD_SLOTS_BY_MEAN]
    slots = np.concatenate([corners.argmax(1), by_mean])  # (K, h + 1, w + 1)
    return np.take_along_axis(corners, np.broadcast_to(slots[None], (4, *slots.shape)), axis=1)


def live_slots(values: np.ndarray) -> np.ndarray:
    """(4, K, q, r) corner scores -> (q, r) number of slots that can win somewhere in the quad."""
    slots = values.shape[1]
    live = np.ones(values.shape[1:], bool)
    for k in range(slots):
        for j in range(slots):
            if j != k:
                dominated = (values[:, j] >= values[:, k]).all(0) if j < k else (values[:, j] > values[:, k]).all(0)
                live[k] &= ~dominated
    return live.sum(0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("model", type=Path, help="an exported topics ONNX model")
    parser.add_argument("--data", type=Path, required=True, help="a dataset in the Cityscapes layout (its val images are read)")
    parser.add_argument("--images", type=int, default=12)
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()

    import cv2
    import onnx
    import onnxruntime as ort

    model = onnx.load(args.model)
    model.graph.output.append(onnx.helper.make_tensor_value_info(SCORES, onnx.TensorProto.FLOAT, None))
    options = ort.SessionOptions()
    options.intra_op_num_threads = 1
    session = ort.InferenceSession(model.SerializeToString(), options, providers=["CPUExecutionProvider"])
    name = session.get_inputs()[0].name
    files = sorted((args.data / "leftImg8bit" / "val").glob("*/*.png"))[: args.images]
    if not files:
        raise SystemExit(f"error: no val images under {args.data / 'leftImg8bit' / 'val'}")
    rows = []
    for path in files:
        image = cv2.cvtColor(cv2.imread(str(path)), cv2.COLOR_BGR2RGB)[None]
        (scores,) = session.run([SCORES], {name: image})
        counts = live_slots(quad_slot_corners(scores[0]))
        histogram = np.bincount(counts.ravel(), minlength=8)[1:].tolist()
        rows.append({"image": path.name, "most_live": int(counts.max()), "quads_by_live_count": histogram})
        print(f"{path.name}: K' = {counts.max()}, quads with 1..7 live slots: {histogram}", flush=True)
    most = [r["most_live"] for r in rows]
    print(f"K' over {len(rows)} images: min {min(most)}, median {int(np.median(most))}, max {max(most)} of 7")
    if args.json:
        from topics.files import atomic_write_text

        atomic_write_text(args.json, json.dumps({"model": str(args.model), "images": rows}, indent=1))


if __name__ == "__main__":
    main()
