"""Candidate pruning for the decision: how often a restricted argmax agrees with the exact one.

The shipped decision upsamples every candidate's score bilinearly to the image and takes the
argmax (``topics.trainer.decision.decide_at``): work that grows with pixels × candidates. Each
output pixel mixes the scores of one quad of 2×2 cells (edge-padded), so a cheaper decision could
rank only a few candidates per quad. This measures, per rule, the share of pixels where the argmax
over the quad's chosen candidates equals the exact argmax:

- ``corner-top1``: the best candidate of each of the quad's 4 cells (4 slots);
- ``corner-top2``: the best two of each cell (8 slots);
- ``max-topK`` / ``mean-topK``: the K best by the maximum / the mean of the 4 cells' scores;
- ``corner-top1+mean-topK``: both of the first and the K best by the mean (4 + K slots);
- ``corner-top2+mean-top2``: the best two of each cell and the best two by the mean (10 slots);
- ``max-topN`` with N = all candidates: the control, which must agree everywhere.

Trained checkpoint and a random-weight twin, on val images at 256×512.

    .venv/bin/python benchmarks/decision_candidates.py --checkpoint runs/demo/topics-14-1/step5.pt \\
        --data runs/demo/data --json benchmarks/results/decision_candidates.json
    (and --checkpoint runs/model-sizes/large/step5.pt --json .../decision_candidates_large.json)
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from torch import Tensor

from topics.data.layout import find_samples
from topics.evenly_spaced import evenly_spaced_indices
from topics.export.reference import preprocess
from topics.images import read_image
from topics.trainer.checkpoint import Checkpoint
from topics.trainer.decision import candidate_scores
from topics.trainer.model import SegmentationNet


def quad_corners(scores: Tensor) -> list[Tensor]:
    """The 4 corner cells of every quad of the edge-padded grid: 4 × (B, N, h + 1, w + 1)."""
    h, w = scores.shape[-2:]
    padded = F.pad(scores, (1, 1, 1, 1), mode="replicate")
    return [padded[:, :, a:a + h + 1, b:b + w + 1] for a in (0, 1) for b in (0, 1)]


def quad_candidates(corners: list[Tensor], rule: str) -> Tensor:
    """(B, slots, h + 1, w + 1) candidate indices per quad under ``rule``."""
    stacked = torch.stack(corners)
    parts = []
    for part in rule.split("+"):
        kind, k = part.rsplit("-top", 1)
        if kind == "corner":
            parts += [c.topk(int(k), dim=1).indices for c in corners]
        else:
            parts.append((stacked.amax(0) if kind == "max" else stacked.mean(0)).topk(int(k), dim=1).indices)
    return torch.cat(parts, dim=1)


def restricted_decision(scores: Tensor, size: tuple[int, int], rule: str) -> Tensor:
    """(B, H, W) argmax of the bilinear scores over each pixel's quad candidates (half-pixel
    centres: the source row of output row y is (y + 0.5)·h/H + 0.5 in the padded grid)."""
    (h, w), (height, width) = scores.shape[-2:], size
    corners = quad_corners(scores)
    chosen = quad_candidates(corners, rule)
    values = [c.gather(1, chosen) for c in corners]
    sy = (torch.arange(height, dtype=torch.float32) + 0.5) * (h / height) + 0.5
    sx = (torch.arange(width, dtype=torch.float32) + 0.5) * (w / width) + 0.5
    qy, qx = sy.floor().long(), sx.floor().long()
    fy, fx = (sy - qy)[:, None], (sx - qx)[None, :]
    top = values[0][..., qx] * (1 - fx) + values[1][..., qx] * fx
    bottom = values[2][..., qx] * (1 - fx) + values[3][..., qx] * fx
    best = (top[:, :, qy] * (1 - fy) + bottom[:, :, qy] * fy).argmax(1, keepdim=True)
    return chosen[:, :, qy][:, :, :, qx].gather(1, best)[:, 0]


RULES = ("corner-top1", "corner-top2", "max-top4", "mean-top4", "corner-top1+mean-top2", "corner-top1+mean-top3",
         "corner-top1+mean-top4", "corner-top2+mean-top2")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--checkpoint", type=Path, required=True)
    parser.add_argument("--data", type=Path, required=True)
    parser.add_argument("--images", type=int, default=24)
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    checkpoint = Checkpoint.load(args.checkpoint)
    space = checkpoint.class_space()
    decode = torch.from_numpy(space.decode_matrix)
    torch.manual_seed(0)
    models = {"trained": checkpoint.build_model().eval(), "random": SegmentationNet(checkpoint.config.model, space.num_classes).eval()}
    samples = find_samples(args.data, checkpoint.config.dataset, "val")
    picks = [samples[i] for i in evenly_spaced_indices(len(samples), args.images)]
    rules = (*RULES, f"max-top{len(space.candidates)}")
    result = {}
    for name, model in models.items():
        agreement: dict[str, list[float]] = {rule: [] for rule in rules}
        for sample in picks:
            image = torch.from_numpy(np.ascontiguousarray(read_image(sample.image)))[None]
            size = tuple(image.shape[1:3])
            with torch.no_grad():
                scores = candidate_scores(model(preprocess(image)).logits, decode)
            exact = F.interpolate(scores, size=size, mode="bilinear", align_corners=False).argmax(1)
            for rule in rules:
                agreement[rule].append(float((restricted_decision(scores, size, rule) == exact).float().mean()))
        result[name] = {rule: {"mean": float(np.mean(v)), "worst_image": float(np.min(v))} for rule, v in agreement.items()}
        for rule, r in result[name].items():
            print(f"{name:8s} {rule:24s} agreement {100 * r['mean']:.3f} %  (worst image {100 * r['worst_image']:.3f} %)")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"checkpoint": str(args.checkpoint), "images": len(picks), "candidates": len(space.candidates),
                                         "agreement": result}, indent=1))


if __name__ == "__main__":
    main()
