"""Exporting the body leaves the caller's model and the exporter's loggers as they were."""

import logging

import torch

from topics.export.body import export_body
from topics.trainer.config import ModelConfig
from topics.trainer.model import SegmentationNet


def test_export_body_changes_neither_the_model_nor_the_logger_levels():
    torch.manual_seed(0)
    model = SegmentationNet(ModelConfig(width=4, aspp_channels=8, embed_dim=4, aspp_rates=(1, 2)), 3)
    model.train().to(memory_format=torch.channels_last)
    before = {k: v.clone() for k, v in model.state_dict().items()}
    loggers = [logging.getLogger(name) for name in ("torch.onnx", "onnx_ir", "onnxscript")]
    loggers[0].setLevel(logging.DEBUG)
    levels = [logger.level for logger in loggers]
    proto = export_body(model, (32, 64))
    assert [o.name for o in proto.graph.output] == ["embedding"]
    assert model.training, "the caller's model stays in training mode"
    assert model.backbone.stem[0][0].weight.is_contiguous(memory_format=torch.channels_last), "and in its layout"
    assert all(torch.equal(v, before[k]) for k, v in model.state_dict().items())
    assert [logger.level for logger in loggers] == levels
