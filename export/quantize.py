"""INT8 copies of exported models: static QDQ quantisation with onnxruntime.

Activations are QUInt8 and weights QInt8 per channel, calibrated with MinMax on the given images;
the hyperbolic head and the decision (``head/``, ``hierarchy/`` and ``output/`` nodes) stay FP32,
since their asinh and log-space sums need the range. The INT8 model keeps the FP32 model's metadata plus a
``quantization`` record; ``compare_models`` measures its latency and mIoU against FP32.
"""

from __future__ import annotations

import logging
import statistics
import tempfile
import warnings
from pathlib import Path

import cv2
import numpy as np
import onnx
import onnxruntime as ort
from onnxruntime.quantization import CalibrationDataReader, CalibrationMethod, QuantFormat, QuantType, quantize_static
from onnxruntime.quantization.shape_inference import quant_pre_process

from topics.data.layout import detect_dataset, find_samples
from topics.errors import ExportError
from topics.evenly_spaced import evenly_spaced_indices
from topics.files import atomic_path
from topics.images import read_image, read_label
from topics.metrics import confusion_matrix, iou_per_class
from topics.onnx_metadata import ModelMetadata
from topics.onnx_session import cpu_session
from topics.timing import interleaved_times

log = logging.getLogger(__name__)

IMAGE_SUFFIXES = {".png", ".jpg", ".jpeg", ".bmp"}
FP32_STAGES = ("head/", "hierarchy/", "output/")
"""Node-name prefixes kept in FP32: everything after the embedding."""


def calibration_images(folder: Path, count: int, size: tuple[int, int]) -> list[np.ndarray]:
    """Up to ``count`` RGB uint8 images (H, W) = ``size`` from a dataset's train split or a folder."""
    if not folder.is_dir():
        raise ExportError(f"{folder}: calibration folder does not exist")
    kind = detect_dataset(folder)
    if kind:
        paths = [s.image for s in find_samples(folder, kind, "train", labels=False)]
    else:
        paths = sorted(p for p in folder.rglob("*") if p.suffix.lower() in IMAGE_SUFFIXES)
    if not paths:
        raise ExportError(f"{folder}: no calibration images (.png, .jpg) found")
    return [cv2.resize(read_image(paths[i]), (size[1], size[0]), interpolation=cv2.INTER_LINEAR)
            for i in evenly_spaced_indices(len(paths), count)]


class _Reader(CalibrationDataReader):
    def __init__(self, images: list[np.ndarray]) -> None:
        self._items = iter([{"image": im[None]} for im in images])

    def get_next(self):
        return next(self._items, None)


def quantize_model(fp32: Path, out: Path, calib: Path, count: int = 32) -> dict:
    """Write the INT8 copy of ``fp32`` to ``out`` (atomically) and return the comparison report."""
    model = onnx.load(str(fp32))
    metadata = ModelMetadata.from_props({p.key: p.value for p in model.metadata_props}, str(fp32))
    size = tuple(metadata.preprocessing.get("static_size") or (256, 512))
    images = calibration_images(calib, count, size)
    excluded = [n.name for n in model.graph.node if n.name.startswith(FP32_STAGES)]
    with tempfile.TemporaryDirectory() as tmp:
        prepared = Path(tmp) / "prepared.onnx"
        try:
            quant_pre_process(str(fp32), str(prepared), skip_symbolic_shape=True)
        except Exception as exc:  # optional optimisation pass; quantise the plain model instead
            log.warning("quantisation pre-processing skipped (%s)", type(exc).__name__)
            prepared = fp32
        quantized = Path(tmp) / "int8.onnx"
        with warnings.catch_warnings():
            # an all-zero weight channel (a dead filter) makes onnxruntime divide 0 by a 0 scale for
            # its zero point; the value is unused for symmetric weights and the model is unaffected
            warnings.filterwarnings("ignore", category=RuntimeWarning, module="onnxruntime.quantization")
            quantize_static(str(prepared), str(quantized), _Reader(images), quant_format=QuantFormat.QDQ, per_channel=True,
                            activation_type=QuantType.QUInt8, weight_type=QuantType.QInt8, nodes_to_exclude=excluded,
                            calibrate_method=CalibrationMethod.MinMax)
        int8 = onnx.load(str(quantized))
    record = {"format": "QDQ", "activations": "QUInt8", "weights": "QInt8 per channel", "calibration": "MinMax",
              "calibration_images": len(images), "fp32_nodes": "head/, hierarchy/, output/ (hyperbolic head and decision)"}
    _copy_metadata(model, int8, record)
    with atomic_path(out) as tmp_path:
        onnx.save_model(int8, str(tmp_path), save_as_external_data=False)
    report = compare_models(fp32, out, calib if detect_dataset(calib) else None, images[0], metadata)
    report["quantization"] = record
    return report


def _copy_metadata(source: onnx.ModelProto, target: onnx.ModelProto, quantization: dict) -> None:
    import json

    del target.metadata_props[:]
    for prop in source.metadata_props:
        entry = target.metadata_props.add()
        entry.key = prop.key
        entry.value = json.dumps(quantization, sort_keys=True, separators=(",", ":")) if prop.key == "topics.quantization" else prop.value


def median_latency(sessions: dict[str, ort.InferenceSession], image: np.ndarray, rounds: int = 5, runs: int = 5) -> dict[str, float]:
    """Median milliseconds per run, the sessions interleaved round by round after a warm-up."""
    feed = {"image": image[None]}
    calls = {name: (lambda s=session: s.run(["labels"], feed)) for name, session in sessions.items()}
    return {name: statistics.median(values) for name, values in interleaved_times(calls, rounds, runs).items()}


def model_miou(session: ort.InferenceSession, metadata: ModelMetadata, data: Path, size: tuple[int, int]) -> float:
    """mIoU (%) of a model's labels on the val split of ``data`` (classes with ground truth)."""
    lut = metadata.label_lut()
    confusion = np.zeros((len(metadata.classes),) * 2, dtype=np.int64)
    for sample in find_samples(data, metadata.dataset, "val"):
        image = cv2.resize(read_image(sample.image), (size[1], size[0]), interpolation=cv2.INTER_LINEAR)
        truth = cv2.resize(lut[read_label(sample.label)].astype(np.uint8), (size[1], size[0]), interpolation=cv2.INTER_NEAREST)
        labels = session.run(["labels"], {"image": image[None]})[0][0]
        confusion += confusion_matrix(truth, labels, len(metadata.classes))
    iou = iou_per_class(confusion)
    return float(np.nanmean(iou) * 100)


def compare_models(fp32: Path, int8: Path, data: Path | None, image: np.ndarray, metadata: ModelMetadata) -> dict:
    sessions = {"fp32": cpu_session(fp32, threads=2), "int8": cpu_session(int8, threads=2)}
    latency = median_latency(sessions, image)
    report: dict = {"latency_ms": latency, "speedup": latency["fp32"] / latency["int8"], "input": list(image.shape[:2])}
    if data is not None:
        size = image.shape[:2]
        miou = {name: model_miou(s, metadata, data, size) for name, s in sessions.items()}
        report.update({"miou": miou, "miou_drop_pp": miou["fp32"] - miou["int8"]})
    drop = f", mIoU {report['miou']['fp32']:.2f} -> {report['miou']['int8']:.2f} %" if "miou" in report else ""
    report["summary"] = f"INT8 {report['speedup']:.2f}x faster ({latency['fp32']:.1f} -> {latency['int8']:.1f} ms){drop}"
    return report
