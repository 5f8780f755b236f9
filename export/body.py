"""The network body exported by torch.onnx (dynamo, opset 18): uint8 image -> embedding.

The graph takes ``image`` (B, H, W, 3) uint8 RGB and returns ``embedding`` (B, D, h, w), the
Euclidean features before the classifier head (normalisation happens inside the graph). Node
names carry their stage (``preprocess/``, ``backbone/``, ``decoder/``) for profiles.
"""

from __future__ import annotations

import contextlib
import copy
import io
import logging
import warnings
from collections.abc import Iterator

import onnx
import torch
from torch import Tensor, nn

from topics.errors import ExportError
from topics.export.reference import preprocess
from topics.trainer.model import SegmentationNet

OPSET = 18


class Body(nn.Module):
    def __init__(self, model: SegmentationNet) -> None:
        super().__init__()
        self.model = model.eval()

    def forward(self, image: Tensor) -> Tensor:
        return self.model.forward_embedding(self.model.forward_features(preprocess(image)))


def export_body(model: SegmentationNet, static_size: tuple[int, int] | None) -> onnx.ModelProto:
    """ONNX of the body; dynamic batch, height and width unless ``static_size`` (H, W) is given.
    ``model`` is left as it was (the export traces an eval-mode, contiguous copy)."""
    model = copy.deepcopy(model).to(memory_format=torch.contiguous_format)
    if static_size is None:
        example = torch.zeros(2, 64, 128, 3, dtype=torch.uint8)  # sizes >= 2 avoid 0/1 specialisation
        batch, height, width = torch.export.Dim("batch"), torch.export.Dim("height"), torch.export.Dim("width")
        dynamic = {"image": {0: batch, 1: height, 2: width}}
    else:
        example = torch.zeros(1, *static_size, 3, dtype=torch.uint8)
        dynamic = None
    try:
        with _quiet_exporter():
            program = torch.onnx.export(Body(model), (example,), dynamo=True, opset_version=OPSET, external_data=False,
                                        input_names=["image"], output_names=["embedding"], dynamic_shapes=dynamic)
    except Exception as exc:  # the exporter raises many types; the user needs one line
        raise ExportError(f"torch.onnx could not export the network ({type(exc).__name__}: {str(exc).splitlines()[0][:200]})") from None
    proto = program.model_proto
    tag_stages(proto.graph)
    return proto


@contextlib.contextmanager
def _quiet_exporter() -> Iterator[None]:
    """torch.onnx's progress lines, warnings and INFO logs silenced; the logger levels restored after."""
    loggers = [logging.getLogger(name) for name in ("torch.onnx", "onnx_ir", "onnxscript")]
    levels = [logger.level for logger in loggers]
    for logger in loggers:
        logger.setLevel(logging.ERROR)
    try:
        with warnings.catch_warnings(), contextlib.redirect_stdout(io.StringIO()):
            warnings.simplefilter("ignore")
            yield
    finally:
        for logger, level in zip(loggers, levels):
            logger.setLevel(level)


def tag_stages(graph: onnx.GraphProto) -> None:
    """Prefix node *and* intermediate tensor names with their stage (preprocess/, backbone/,
    decoder/): onnxruntime names the nodes it fuses after their output tensors, so profiles keep
    the stage. Torch's per-node annotations are dropped; they hold stack traces with local file
    paths, and an export must not depend on where the toolkit is installed."""
    keep = {value.name for value in graph.input} | {value.name for value in graph.output}
    renamed: dict[str, str] = {}
    for node in graph.node:
        scopes = next((p.value for p in node.metadata_props if p.key == "pkg.torch.onnx.name_scopes"), "")
        if "model.backbone" in scopes:
            stage = "backbone"
        elif "model.aspp" in scopes or "model.embed" in scopes:
            stage = "decoder"
        else:
            stage = "preprocess"
        node.name = f"{stage}/{node.name}"
        del node.metadata_props[:]
        for i, output in enumerate(node.output):
            if output and output not in keep:
                renamed[output] = f"{stage}/{output}"
                node.output[i] = renamed[output]
    for node in graph.node:
        for i, name in enumerate(node.input):
            node.input[i] = renamed.get(name, name)
    for value in graph.value_info:
        value.name = renamed.get(value.name, value.name)
