"""topics-export on a trained tiny checkpoint: standard ops, parity, metadata, OpenCV, INT8, bad input."""

import json

import cv2
import numpy as np
import onnx
import onnxruntime as ort
import pytest

from topics.errors import CheckFailedError
from topics.export.cli import app
from topics.export.exporter import ExportConfig, export_checkpoint
from topics.onnx_metadata import ModelMetadata

ALLOWED_OPS = {
    "Abs", "Add", "ArgMax", "AveragePool", "Cast", "Clip", "Concat", "Conv", "Div", "Equal", "Exp", "Expand", "Floor", "Gather", "GatherElements",
    "GreaterOrEqual", "Log", "MatMul", "Max", "Min", "Mul", "Neg", "Range", "ReduceL2", "ReduceMax", "ReduceMean", "ReduceSum", "Relu",
    "Pad", "Reshape", "Resize", "Shape", "Sigmoid", "Slice", "Split", "Sqrt", "Squeeze", "Sub", "Tanh", "TopK", "Transpose", "Unsqueeze",
}


def session(path):
    return ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])


def test_graph_uses_only_standard_ops_in_a_single_file(tiny_onnx):
    model = onnx.load(str(tiny_onnx))
    assert {n.op_type for n in model.graph.node} <= ALLOWED_OPS
    assert {n.domain for n in model.graph.node} <= {"", "ai.onnx"}
    assert [o.domain for o in model.opset_import if o.domain not in ("",)] == [] and model.opset_import[0].version == 18
    assert not (tiny_onnx.parent / (tiny_onnx.name + ".data")).exists()
    assert model.ir_version <= 10
    onnx.checker.check_model(model, full_check=True)
    assert [o.name for o in model.graph.output] == ["labels", "confidence", "hierarchy"]


def test_metadata_describes_classes_nodes_preprocessing_and_parity(tiny_onnx):
    props = session(tiny_onnx).get_modelmeta().custom_metadata_map
    meta = ModelMetadata.from_props(props)
    assert [c.name for c in meta.classes][:2] == ["void", "road"] and meta.classes[-1].name == "truck"
    assert meta.classes[-1].label_ids == (27,) and meta.classes[1].color == (128, 64, 128)
    assert meta.nodes[0].name == "void" and meta.step == 1 and meta.protocol["name"] == "14-1"
    assert meta.preprocessing["layout"] == "NHWC" and meta.preprocessing["dtype"] == "uint8"
    assert meta.parity["label_agreement"] >= 0.999 and meta.parity["max_logprob_diff"] <= 1e-3
    assert all(json.loads(v) is not None for v in props.values())


@pytest.mark.parametrize(("size", "periodic"), [((64, 128), True), ((48, 96), True), ((50, 90), False)])
def test_parity_holds_at_static_sizes_with_either_blend(tiny_run, tmp_path, size, periodic):
    # multiples of the output stride (8) get the periodic blend, other sizes the general one
    proto, report = export_checkpoint(tiny_run / "step1.pt", tmp_path / "m.onnx", ExportConfig(parity_images=2, static_size=size))
    assert report.label_agreement >= 0.999 and report.max_logprob_diff <= 1e-3
    assert any(i.name == "output/column_weights" for i in proto.graph.initializer) == periodic
    outputs = session(tmp_path / "m.onnx").run(None, {"image": np.zeros((1, *size, 3), np.uint8)})
    assert [o.shape for o in outputs] == [(1, *size)] * 3


def test_dynamic_export_runs_any_size_and_batch(tiny_onnx):
    labels, confidence, hierarchy = session(tiny_onnx).run(None, {"image": np.zeros((3, 40, 72, 3), np.uint8)})
    assert labels.shape == (3, 40, 72) and labels.dtype == np.int64
    assert ((confidence > 0) & (confidence <= 1)).all()
    assert hierarchy.min() >= -1


def test_node_names_carry_stages_and_no_local_paths(tiny_onnx):
    model = onnx.load(str(tiny_onnx))
    stages = {n.name.split("/")[0] for n in model.graph.node}
    assert stages == {"preprocess", "backbone", "decoder", "head", "hierarchy", "output"}
    assert str(__import__("pathlib").Path.cwd()) not in model.SerializeToString().decode("latin-1")


@pytest.mark.slow
def test_exporting_twice_gives_identical_bytes(tiny_run, tmp_path):
    for name in ("a", "b"):
        # static: the committed golden hashes pin the dynamic graph across runs; this pins one process
        export_checkpoint(tiny_run / "step0.pt", tmp_path / f"{name}.onnx", ExportConfig(parity_images=1, static_size=(64, 128)))
    assert (tmp_path / "a.onnx").read_bytes() == (tmp_path / "b.onnx").read_bytes()


def test_opencv_dnn_agrees_with_onnxruntime_on_the_static_export(tiny_run, tiny_synthetic, tmp_path):
    path = tmp_path / "static.onnx"
    export_checkpoint(tiny_run / "step1.pt", path, ExportConfig(parity_images=1, static_size=(64, 128)), tiny_synthetic)
    from topics.data.layout import find_samples
    from topics.images import read_image

    net = cv2.dnn.readNetFromONNX(str(path))
    agree = total = 0
    for sample in find_samples(tiny_synthetic, "cityscapes", "val")[:4]:
        image = read_image(sample.image)
        net.setInput(image[None])
        names = net.getUnconnectedOutLayersNames()
        opencv = net.forward(names)[list(names).index("labels")].astype(np.int64)
        reference = session(path).run(["labels"], {"image": image[None]})[0]
        agree += int((opencv == reference).sum())
        total += reference.size
    assert agree / total >= 0.999


@pytest.mark.slow
def test_int8_copy_keeps_the_head_in_fp32_and_reports_against_fp32(tiny_run, tiny_synthetic, tmp_path, run_cli):
    out = tmp_path / "m.onnx"
    code, stdout, err = run_cli(app, [str(tiny_run / "step1.pt"), "-o", str(out), "--int8", "--calib", str(tiny_synthetic),
                             "--calib-images", "4", "--parity-images", "1", "--data", str(tiny_synthetic), "--static", "64x128"])
    assert code == 0, err
    int8 = onnx.load(str(out.with_suffix(".int8.onnx")))
    ops = [n.op_type for n in int8.graph.node]
    assert "QuantizeLinear" in ops and "DequantizeLinear" in ops
    assert not any(n.op_type == "QuantizeLinear" and n.name.startswith(("head/", "hierarchy/", "output/")) for n in int8.graph.node)
    meta = ModelMetadata.from_props({p.key: p.value for p in int8.metadata_props})
    assert meta.quantization["activations"] == "QUInt8"
    assert "INT8" in stdout and "mIoU" in stdout


@pytest.mark.slow
def test_int8_copy_failing_the_miou_gate_is_not_written(tiny_onnx, tiny_synthetic, tmp_path, monkeypatch):
    from topics.export import quantize

    measured = {}

    def lossy(fp32, int8, data, image, metadata):
        measured["data"] = data
        return {"latency_ms": {"fp32": 1.0, "int8": 1.0}, "speedup": 1.0, "miou": {"fp32": 40.0, "int8": 38.5}, "miou_drop_pp": 1.5}

    monkeypatch.setattr(quantize, "compare_models", lossy)
    out = tmp_path / "m.int8.onnx"
    with pytest.raises(CheckFailedError, match=r"1.50 pp drop, allowed 1 pp"):
        quantize.quantize_model(tiny_onnx, out, tiny_synthetic, quantize.QuantConfig(calibration_images=2))
    assert measured["data"] == tiny_synthetic and list(tmp_path.iterdir()) == []
    report = quantize.quantize_model(tiny_onnx, out, tiny_synthetic, quantize.QuantConfig(calibration_images=2, max_miou_drop=2.0))
    assert out.is_file() and report["max_miou_drop_pp"] == 2.0


def test_quant_config_records_its_choices():
    from topics.errors import ConfigError
    from topics.export.quantize import QuantConfig

    record = QuantConfig(activations="s8", per_channel=False, reduce_range=True).record(4)
    assert (record["activations"], record["weights"], record["calibration_images"]) == ("QInt8", "QInt8 per tensor, 7-bit range", 4)
    for bad in ({"activations": "u4"}, {"calibration": "mse"}, {"max_miou_drop": -1.0}, {"calibration_images": 0}):
        with pytest.raises(ConfigError):
            QuantConfig(**bad)


@pytest.mark.slow
def test_failing_parity_gate_leaves_no_file(tiny_run, tmp_path):
    with pytest.raises(CheckFailedError, match="parity gate failed"):
        export_checkpoint(tiny_run / "step0.pt", tmp_path / "m.onnx", ExportConfig(parity_images=1, max_logprob_diff=0.0, static_size=(64, 128)))
    assert list(tmp_path.iterdir()) == []


class Payload:
    def __init__(self, marker):
        self.marker = marker

    def __reduce__(self):
        return (open, (self.marker, "w"))


def test_bad_inputs_are_one_line_errors_without_partial_files(tiny_run, tmp_path, run_cli):
    (tmp_path / "notes.txt").write_text("not a checkpoint")
    import torch

    torch.save({"kind": "topics-checkpoint", "x": Payload(str(tmp_path / "pwned"))}, tmp_path / "evil.pt")
    cases = [
        ([str(tmp_path / "notes.txt"), "-o", str(tmp_path / "a.onnx")], "not a readable checkpoint"),
        ([str(tmp_path / "evil.pt"), "-o", str(tmp_path / "a.onnx")], "refused to load"),
        ([str(tiny_run / "step0.pt"), "-o", str(tmp_path / "missing" / "a.onnx")], "output directory does not exist"),
        ([str(tiny_run / "step0.pt"), "-o", str(tmp_path / "a.onnx"), "--int8"], "--int8 needs calibration images"),
        ([str(tiny_run / "step0.pt"), "-o", str(tmp_path / "a.txt")], "must end in .onnx"),
        ([str(tiny_run / "step0.pt"), "-o", str(tmp_path / "a.onnx"), "--static", "big"], "--static must look like HxW"),
    ]
    for argv, message in cases:
        code, _, err = run_cli(app, argv)
        assert code == 2 and message in err and err.count("\n") == 1, (argv, err)
    assert not (tmp_path / "pwned").exists()
    assert not list(tmp_path.glob("*.onnx"))


def test_unwritable_output_directory_is_refused(tiny_run, run_cli):
    # /proc refuses new files even to root, unlike a chmod-ed folder
    code, _, err = run_cli(app, [str(tiny_run / "step0.pt"), "-o", "/proc/topics-model.onnx"])
    assert code == 2 and "not writable" in err


@pytest.mark.slow
def test_path_sum_export_passes_parity_and_decides_as_the_trainer(tiny_synthetic, tiny_config, tmp_path):
    import torch

    from topics.data.augment import IMAGENET_MEAN, IMAGENET_STD
    from topics.data.layout import find_samples
    from topics.images import read_image
    from topics.trainer.checkpoint import Checkpoint
    from topics.trainer.evaluate import predict
    from topics.trainer.methods import StepContext
    from topics.trainer.step_loop import train_run

    train_run(tiny_config(method_options={"decision": "path-sum"}), tiny_synthetic, tmp_path / "run", 0, 0)
    proto, report = export_checkpoint(tmp_path / "run" / "step0.pt", tmp_path / "m.onnx",
                                      ExportConfig(parity_images=2, static_size=(64, 128)), tiny_synthetic)
    assert report.label_agreement >= 0.999 and report.max_logprob_diff <= 1e-3
    assert {n.op_type for n in proto.graph.node} <= ALLOWED_OPS
    meta = ModelMetadata.from_props(session(tmp_path / "m.onnx").get_modelmeta().custom_metadata_map)
    assert meta.preprocessing["decision"] == "path-sum"
    checkpoint = Checkpoint.load(tmp_path / "run" / "step0.pt")
    space, method = checkpoint.class_space(), checkpoint.method()
    model = checkpoint.build_model().eval()
    image = read_image(find_samples(tiny_synthetic, "cityscapes", "val")[0].image)
    labels, confidence, _ = session(tmp_path / "m.onnx").run(None, {"image": image[None]})
    tensor = (torch.from_numpy(image).permute(2, 0, 1)[None].float() / 255 - torch.from_numpy(IMAGENET_MEAN).view(1, 3, 1, 1)) \
        / torch.from_numpy(IMAGENET_STD).view(1, 3, 1, 1)
    trainer = predict(model, method, StepContext(space, None, None, torch.Generator()), tensor.float())[0].numpy()
    assert (np.asarray(space.candidates)[labels[0]] == trainer).mean() >= 0.999, "linear scores: upsampling commutes"
    assert ((confidence > 0) & (confidence < 1)).all()
