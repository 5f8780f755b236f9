"""DeepLabV3's atrous spatial pyramid pooling: parallel 1×1, dilated 3×3 and image-pool branches."""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from topics.trainer.backbone import conv_bn_relu
from topics.trainer.norm import SyncBatchNorm2d


class ASPP(nn.Module):
    """Branches at ``rates`` (for output stride 8 the DeepLab rates are doubled by the caller)."""

    def __init__(self, cin: int, cout: int, rates: tuple[int, ...]) -> None:
        super().__init__()
        self.branches = nn.ModuleList([conv_bn_relu(cin, cout, 1)] + [conv_bn_relu(cin, cout, 3, dilation=r) for r in rates])
        # image pooling without normalisation: a 1×1 map has no batch statistics worth taking
        self.pool = nn.Sequential(nn.AdaptiveAvgPool2d(1), nn.Conv2d(cin, cout, 1), nn.ReLU(inplace=True))
        self.project = nn.Sequential(
            nn.Conv2d(cout * (len(rates) + 2), cout, 1, bias=False), SyncBatchNorm2d(cout), nn.ReLU(inplace=True)
        )

    def forward(self, x: Tensor) -> Tensor:
        pooled = self.pool(x).expand(-1, -1, x.shape[2], x.shape[3])
        return self.project(torch.cat([branch(x) for branch in self.branches] + [pooled], dim=1))


def interpolate_like(x: Tensor, size: tuple[int, int]) -> Tensor:
    """Bilinear resize to ``size`` (align_corners=False, which exports to ONNX Resize half_pixel)."""
    return F.interpolate(x, size=size, mode="bilinear", align_corners=False)
