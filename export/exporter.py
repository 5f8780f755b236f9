"""``export_checkpoint``: checkpoint -> standard-op ONNX with metadata, behind a parity gate.

Steps: load the checkpoint (weights only), export the body with torch.onnx, append the folded head
and the decision (``fold``), attach the metadata (``topics.onnx_metadata``), check the model with
``onnx.checker``, run onnxruntime and the PyTorch reference on validation (or synthetic) images,
and write the file atomically only when the gate passes.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import onnx
from onnx import helper

from topics import __version__
from topics.data.augment import IMAGENET_MEAN, IMAGENET_STD
from topics.errors import ConfigError, ExportError
from topics.export.body import export_body
from topics.export.decode_plan import DecodePlan, plan_decode
from topics.export.fold import GraphBuilder, decision, euclidean_head, hyperbolic_head
from topics.export.parity import ParityReport, check_parity, parity_images
from topics.files import atomic_path, remove_stale_temporaries
from topics.label_specs import get_dataset
from topics.onnx_metadata import ClassEntry, ModelMetadata, NodeEntry
from topics.protocol import ProtocolStep
from topics.trainer.checkpoint import Checkpoint
from topics.trainer.decision import DecisionRule
from topics.trainer.heads import HyperbolicHead
from topics.trainer.model import SegmentationNet

MAX_IR_VERSION = 10
"""onnxruntime reads IR versions up to its own maximum; 10 is safe for every supported release."""

OUTPUTS = ("labels", "confidence", "hierarchy")


@dataclass(frozen=True, kw_only=True)
class ExportConfig:
    static_size: tuple[int, int] | None = None
    hierarchy_threshold: float = 0.5
    parity_images: int = 4
    min_agreement: float = 0.999
    max_logprob_diff: float = 1e-3

    def __post_init__(self) -> None:
        if self.static_size is not None and min(self.static_size) < 16:
            raise ConfigError(f"--static must be at least 16x16, got {self.static_size}")
        if not 0 < self.hierarchy_threshold < 1:
            raise ConfigError(f"the hierarchy threshold must be in (0, 1), got {self.hierarchy_threshold}")
        if self.parity_images < 1:
            raise ConfigError(f"at least one parity image is needed, got {self.parity_images}")


def check_output_path(out: Path) -> None:
    """Refuse early (before minutes of work) an output whose folder is missing or read-only."""
    if out.suffix != ".onnx":
        raise ExportError(f"{out}: the output file must end in .onnx")
    if not out.parent.is_dir():
        raise ExportError(f"{out.parent}: output directory does not exist")
    probe = out.parent / f".{out.name}.probe"
    try:
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        raise ExportError(f"{out.parent}: output directory is not writable ({exc.strerror})") from None


def build_onnx(model: SegmentationNet, space: ProtocolStep, plan: DecodePlan, static_size: tuple[int, int] | None) -> onnx.ModelProto:
    """Body + folded head + decision as one model (outputs labels, confidence, hierarchy).

    Node name prefixes mark the stages: preprocess/, backbone/, decoder/, head/ (the folded MLR),
    hierarchy/ (candidate scores and hierarchy nodes at the output stride), output/ (upsampling and per-pixel maps).
    """
    proto = export_body(model, static_size)
    graph = proto.graph
    g = GraphBuilder("head")
    head = model.head
    if isinstance(head, HyperbolicHead):
        logits = hyperbolic_head(g, "embedding", head.offsets.detach().numpy(), head.normals.detach().numpy(), head.curvature,
                                 head.radius_limit, head.feature_scale().item(), head.logit_scale().item())
    else:
        logits = euclidean_head(g, "embedding", head.weight.detach().numpy(), head.bias.detach().numpy())
    hierarchy, output = GraphBuilder("hierarchy"), GraphBuilder("output")
    decision(hierarchy, output, logits, "image", plan, static_size, periodic_stride=_periodic_stride(graph, static_size, model.config.output_stride))
    for builder in (g, hierarchy, output):
        graph.node.extend(builder.nodes)
        graph.initializer.extend(builder.initializers)
    del graph.output[:]
    batch = "batch" if static_size is None else 1
    height, width = ("height", "width") if static_size is None else static_size
    graph.output.extend([
        helper.make_tensor_value_info("labels", onnx.TensorProto.INT64, [batch, height, width]),
        helper.make_tensor_value_info("confidence", onnx.TensorProto.FLOAT, [batch, height, width]),
        helper.make_tensor_value_info("hierarchy", onnx.TensorProto.INT64, [batch, height, width]),
    ])
    proto.ir_version = min(proto.ir_version, MAX_IR_VERSION)
    proto.doc_string = "topics: taxonomy-aware segmentation (TOPICS), hyperbolic head folded into standard ops"
    _check(proto)
    return proto


def _periodic_stride(graph: onnx.GraphProto, static_size: tuple[int, int] | None, stride: int) -> int | None:
    """``stride`` when the export is static and its size is exactly ``stride`` × the body's
    ``embedding`` map (the periodic blend of ``fold.restricted_argmax`` applies), else None."""
    if static_size is None:
        return None
    dims = next(o for o in graph.output if o.name == "embedding").type.tensor_type.shape.dim
    low = tuple(d.dim_value for d in dims[2:])
    return stride if tuple(static_size) == (stride * low[0], stride * low[1]) else None


def _check(proto: onnx.ModelProto) -> None:
    try:
        onnx.checker.check_model(proto, full_check=True)
    except (onnx.checker.ValidationError, onnx.shape_inference.InferenceError) as exc:
        raise ExportError(f"the exported graph fails onnx.checker ({str(exc).splitlines()[0][:200]})") from None


def make_metadata(checkpoint: Checkpoint, space: ProtocolStep, plan: DecodePlan, config: ExportConfig,
                  parity: ParityReport | None) -> ModelMetadata:
    dataset = get_dataset(checkpoint.config.dataset)
    classes = []
    for index, channel in enumerate(space.candidates):
        ids = tuple(int(i) for i in np.flatnonzero(space.eval_lut == channel))
        # the background writes the dataset's "unlabeled" id; other classes their smallest id
        output_id = dataset.unlabeled_id if channel == 0 else ids[0]
        color = dataset.by_id[output_id].color
        classes.append(ClassEntry(index, space.names[channel], ids, output_id, tuple(color), int(space.task_of_class[channel]), int(channel)))
    nodes = tuple(NodeEntry(c, space.names[c], int(space.parent[c]), int(space.ancestor_matrix[c].sum())) for c in range(space.num_classes))
    preprocessing = {
        "input": "image", "layout": "NHWC", "dtype": "uint8", "channels": "RGB", "scale": 255.0,
        "mean": [float(v) for v in IMAGENET_MEAN], "std": [float(v) for v in IMAGENET_STD],
        "static_size": list(config.static_size) if config.static_size else None,
        "decision": plan.rule.value,
        "outputs": {"labels": "index into classes",
                    "confidence": "σ of the label's path sum of logits" if plan.rule is DecisionRule.PATH_SUM else "path probability of the label",
                    "hierarchy": "index into nodes of the deepest node with path probability >= hierarchy_threshold, or -1"},
    }
    return ModelMetadata(
        classes=tuple(classes), nodes=nodes, dataset=dataset.name, preprocessing=preprocessing,
        hierarchy_threshold=plan.threshold, training_input=tuple(checkpoint.config.schedule.crop), step=checkpoint.step,
        protocol=checkpoint.protocol.to_dict(), taxonomy=checkpoint.taxonomy.to_dict(), toolkit_version=__version__,
        parity=parity.to_dict() if parity else {}, config=checkpoint.config.to_dict(),
    )


def attach_metadata(proto: onnx.ModelProto, metadata: ModelMetadata) -> None:
    del proto.metadata_props[:]
    for key, value in metadata.to_props().items():
        entry = proto.metadata_props.add()
        entry.key, entry.value = key, value


def export_checkpoint(checkpoint: Path, out: Path, config: ExportConfig, data: Path | None = None) -> tuple[onnx.ModelProto, ParityReport]:
    """Export, gate on parity (``CheckFailedError`` otherwise) and write ``out`` atomically."""
    check_output_path(out)
    remove_stale_temporaries(out.parent, out.stem)
    trained = Checkpoint.load(checkpoint)
    space, method = trained.class_space(), trained.method()
    if not method.exportable:
        raise ExportError(f"{checkpoint}: method {method.name!r} decides in a way topics-export cannot fold (see its docstring)")
    model = trained.build_model().eval()
    plan = plan_decode(space, config.hierarchy_threshold, method.decision_rule)
    proto = build_onnx(model, space, plan, config.static_size)
    images = parity_images(data, trained.config.dataset, config.parity_images, config.static_size)
    report = check_parity(proto, model, plan, images, config.min_agreement, config.max_logprob_diff)
    attach_metadata(proto, make_metadata(trained, space, plan, config, report))
    with atomic_path(out) as tmp:
        onnx.save_model(proto, str(tmp), save_as_external_data=False)
    return proto, report
