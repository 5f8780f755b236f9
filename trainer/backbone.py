"""A small ResNet-18-style backbone, trainable from scratch on a CPU.

Four stages of two basic residual blocks each, at ``width``, 2·width, 4·width and 8·width
channels (width 16 gives 16/32/64/128). The stem and the first three stages halve the resolution;
to keep ``output_stride`` 8 or 16 the later stages trade stride for dilation, as in DeepLabV3.
``forward`` returns the four stage outputs (PLOP distils them).
"""

from __future__ import annotations

from torch import Tensor, nn

from topics.trainer.norm import SyncBatchNorm2d


def conv_bn_relu(cin: int, cout: int, kernel: int = 3, stride: int = 1, dilation: int = 1) -> nn.Sequential:
    padding = dilation * (kernel - 1) // 2
    return nn.Sequential(
        nn.Conv2d(cin, cout, kernel, stride=stride, padding=padding, dilation=dilation, bias=False),
        SyncBatchNorm2d(cout),
        nn.ReLU(inplace=True),
    )


class BasicBlock(nn.Module):
    """Two 3×3 convolutions with a residual connection (1×1 projection when the shape changes)."""

    def __init__(self, cin: int, cout: int, stride: int, dilation: int) -> None:
        super().__init__()
        self.conv1 = conv_bn_relu(cin, cout, 3, stride, dilation)
        self.conv2 = nn.Conv2d(cout, cout, 3, padding=dilation, dilation=dilation, bias=False)
        self.bn2 = SyncBatchNorm2d(cout)
        self.shortcut = nn.Identity()
        if stride != 1 or cin != cout:
            self.shortcut = nn.Sequential(nn.Conv2d(cin, cout, 1, stride=stride, bias=False), SyncBatchNorm2d(cout))
        self.relu = nn.ReLU(inplace=True)

    def forward(self, x: Tensor) -> Tensor:
        return self.relu(self.bn2(self.conv2(self.conv1(x))) + self.shortcut(x))


class ResNetLite(nn.Module):
    """Stem (stride 4) + 4 stages; total stride ``output_stride`` (8 or 16)."""

    def __init__(self, width: int = 16, output_stride: int = 8) -> None:
        super().__init__()
        if output_stride not in (8, 16):
            raise ValueError(f"output_stride must be 8 or 16, got {output_stride}")
        self.stem = nn.Sequential(conv_bn_relu(3, width, 3, stride=2), conv_bn_relu(width, width, 3, stride=2))
        widths = [width, 2 * width, 4 * width, 8 * width]
        # stage strides: (1, 2, 2, 1) for OS 16, (1, 2, 1, 1) for OS 8; dilation replaces the stride
        strides = [1, 2, 2, 1] if output_stride == 16 else [1, 2, 1, 1]
        dilations = [1, 1, 1, 2] if output_stride == 16 else [1, 1, 2, 4]
        stages, cin = [], width
        for cout, stride, dilation in zip(widths, strides, dilations):
            stages.append(nn.Sequential(BasicBlock(cin, cout, stride, dilation), BasicBlock(cout, cout, 1, dilation)))
            cin = cout
        self.stages = nn.ModuleList(stages)
        self.out_channels = widths[-1]
        self.stage_channels = tuple(widths)

    def forward(self, x: Tensor) -> list[Tensor]:
        x = self.stem(x)
        outputs = []
        for stage in self.stages:
            x = stage(x)
            outputs.append(x)
        return outputs
