"""The deployed pipeline in PyTorch, with the model's own (unfolded) head: the parity reference
of the ONNX export and the "PyTorch eager" contender of the runtime benchmarks.

Input: (B, H, W, 3) uint8 RGB. Output: ``labels`` (B, H, W) int64 candidate index, ``confidence``
(B, H, W) float32, ``hierarchy`` (B, H, W) int64 node index or −1, and ``scores`` (B, N, h, w),
the candidates' scores at the output stride (log-probabilities, or path sums under path-sum). See
``decode_plan`` for the semantics; labels and confidence come from the trainer's own decision
(``quad_restricted_max``).
"""

from __future__ import annotations

import math

import torch
from torch import Tensor, nn

from topics.data.augment import IMAGENET_MEAN, IMAGENET_STD
from topics.export.decode_plan import DecodePlan
from topics.trainer.decision import DecisionRule, candidate_scores, quad_restricted_max, stable_logsigmoid
from topics.trainer.model import SegmentationNet


def preprocess(image: Tensor) -> Tensor:
    """(B, H, W, 3) uint8 RGB -> (B, 3, H, W) float32 normalised with the ImageNet statistics.

    The statistics are broadcast as (1, 3, 1, W) rows, not (1, 3, 1, 1): in an INT8 copy
    onnxruntime moves this normalisation to the channels-last layout of its integer convolutions,
    where a (1, 1, 1, 3) operand makes its elementwise kernels step 3 values at a time (about 40×
    slower); rows of W·3 values keep them vectorised in both layouts. The values are the same."""
    width = image.shape[2]
    mean = torch.from_numpy(IMAGENET_MEAN).view(1, 3, 1, 1).expand(1, 3, 1, width)
    std = torch.from_numpy(IMAGENET_STD).view(1, 3, 1, 1).expand(1, 3, 1, width)
    return (image.permute(0, 3, 1, 2).float() / 255.0 - mean) / std


def nearest_cells(low: Tensor, size: tuple[int, int]) -> Tensor:
    """(B, N, h, w) -> (B, N, H, W), each pixel taking cell (⌊y·h/H⌋, ⌊x·w/W⌋) (float32 ratios,
    as the ONNX graph computes them)."""
    height, width = size
    rows = torch.floor(torch.arange(height, dtype=torch.float32) * (low.shape[2] / height)).long()
    cols = torch.floor(torch.arange(width, dtype=torch.float32) * (low.shape[3] / width)).long()
    return low[:, :, rows][:, :, :, cols]


class ReferencePipeline(nn.Module):
    def __init__(self, model: SegmentationNet, plan: DecodePlan) -> None:
        super().__init__()
        self.model = model.eval()
        self.register_buffer("decode", torch.from_numpy(plan.decode))
        self.register_buffer("path", torch.from_numpy(plan.path))
        self.register_buffer("on_path", torch.from_numpy(plan.on_path))
        self.register_buffer("node_of", torch.from_numpy(plan.node_of.reshape(-1)))
        self.rule = plan.rule
        self.max_depth = plan.max_depth
        self.log_threshold = math.log(plan.threshold)

    @torch.no_grad()
    def forward(self, image: Tensor) -> dict[str, Tensor]:
        z = self.model(preprocess(image)).logits
        size = image.shape[1:3]
        scores = candidate_scores(z, self.decode, self.rule)
        best, labels = quad_restricted_max(scores, size)  # the trainer's own decision
        path = torch.einsum("vc,bchw->bvhw", self.path, stable_logsigmoid(z))
        qualifying = torch.einsum("nv,bvhw->bnhw", self.on_path, (path >= self.log_threshold).float())
        depth = nearest_cells(qualifying, size).gather(1, labels[:, None]).long()[:, 0]
        hierarchy = self.node_of[labels * (self.max_depth + 1) + depth]
        confidence = torch.sigmoid(best) if self.rule is DecisionRule.PATH_SUM else best.exp()
        return {"labels": labels, "confidence": confidence, "hierarchy": hierarchy, "scores": scores}
