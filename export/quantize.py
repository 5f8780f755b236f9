"""INT8 copies of exported models: static QDQ quantisation with onnxruntime, gated on mIoU.

By default activations are QUInt8 and weights QInt8 per channel (U8S8, the combination
onnxruntime's x86 integer GEMMs take), calibrated with MinMax on the given images; the hyperbolic
head and the decision (``head/``, ``hierarchy/`` and ``output/`` nodes) stay FP32, since their
asinh and log-space sums need the range. ``QuantConfig`` holds the choices
``benchmarks/int8_variants.py`` compares. The INT8 copy is written only when its mIoU on labelled
val images is at most ``max_miou_drop`` pp below the FP32 model's; it keeps the FP32 model's
metadata plus a ``quantization`` record.
"""

from __future__ import annotations

import json
import logging
import math
import statistics
import tempfile
import warnings
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import onnx
import onnxruntime as ort
from onnxruntime.quantization import CalibrationDataReader, CalibrationMethod, QuantFormat, QuantType, quantize_static
from onnxruntime.quantization.shape_inference import quant_pre_process

from topics.data.layout import detect_dataset, find_samples
from topics.errors import CheckFailedError, ConfigError, ExportError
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
ACTIVATION_TYPES = {"u8": QuantType.QUInt8, "s8": QuantType.QInt8}
CALIBRATION_METHODS = {"minmax": CalibrationMethod.MinMax, "percentile": CalibrationMethod.Percentile, "entropy": CalibrationMethod.Entropy}


@dataclass(frozen=True)
class QuantConfig:
    """How the INT8 copy is made and gated.

    ``reduce_range`` quantises weights to 7 bits, which keeps the AVX2 u8 x s8 multiply-add (no VNNI)
    from saturating; ``max_miou_drop`` (pp) is the gate, ``math.inf`` writes the copy ungated.
    """

    activations: str = "u8"
    per_channel: bool = True
    reduce_range: bool = False
    calibration: str = "minmax"
    calibration_images: int = 32
    max_miou_drop: float = 1.0

    def __post_init__(self) -> None:
        if self.activations not in ACTIVATION_TYPES:
            raise ConfigError(f"INT8 activations must be one of {sorted(ACTIVATION_TYPES)}, got {self.activations!r}")
        if self.calibration not in CALIBRATION_METHODS:
            raise ConfigError(f"INT8 calibration must be one of {sorted(CALIBRATION_METHODS)}, got {self.calibration!r}")
        if self.calibration_images < 1:
            raise ConfigError(f"--calib-images must be at least 1, got {self.calibration_images}")
        if not self.max_miou_drop >= 0:
            raise ConfigError(f"--max-miou-drop must be >= 0 pp (inf: no gate), got {self.max_miou_drop}")

    def record(self, images: int) -> dict:
        """The ``quantization`` metadata record of a copy made with this config."""
        return {"format": "QDQ", "activations": ACTIVATION_TYPES[self.activations].name,
                "weights": "QInt8 " + ("per channel" if self.per_channel else "per tensor") + (", 7-bit range" if self.reduce_range else ""),
                "calibration": CALIBRATION_METHODS[self.calibration].name, "calibration_images": images,
                "fp32_nodes": "head/, hierarchy/, output/ (hyperbolic head and decision)"}


def calibration_images(folder: Path, count: int, size: tuple[int, int] | None) -> list[np.ndarray]:
    """Up to ``count`` RGB uint8 images from a dataset's train split or a folder, resized to (H, W) =
    ``size`` or, if None, to the first image's size (a dynamic model is calibrated and scored at the
    data's own resolution)."""
    if not folder.is_dir():
        raise ExportError(f"{folder}: calibration folder does not exist")
    kind = detect_dataset(folder)
    if kind:
        paths = [s.image for s in find_samples(folder, kind, "train", labels=False)]
    else:
        paths = sorted(p for p in folder.rglob("*") if p.suffix.lower() in IMAGE_SUFFIXES)
    if not paths:
        raise ExportError(f"{folder}: no calibration images (.png, .jpg) found")
    images = [read_image(paths[i]) for i in evenly_spaced_indices(len(paths), count)]
    height, width = size or images[0].shape[:2]
    return [cv2.resize(image, (width, height), interpolation=cv2.INTER_LINEAR) for image in images]


class _Reader(CalibrationDataReader):
    def __init__(self, images: list[np.ndarray]) -> None:
        self._items = iter([{"image": im[None]} for im in images])

    def get_next(self):
        return next(self._items, None)


def evaluation_data(data: Path | None, calib: Path, config: QuantConfig) -> Path | None:
    """The labelled dataset the mIoU gate scores on: ``data``, else ``calib`` if it is a dataset;
    ``ConfigError`` when ``calib`` is missing, or when there is none and the gate is on."""
    if not calib.is_dir():
        raise ConfigError(f"{calib}: calibration folder does not exist")
    for folder in (data, calib):
        if folder is not None and folder.is_dir() and detect_dataset(folder):
            return folder
    if math.isfinite(config.max_miou_drop):
        raise ConfigError("--int8 gates the mIoU drop on labelled val images: pass --data DATASET (or a dataset as --calib), "
                          "or --max-miou-drop inf to write the copy ungated")
    return None


def quantize_model(fp32: Path, out: Path, calib: Path, config: QuantConfig = QuantConfig(), data: Path | None = None) -> dict:
    """Write the INT8 copy of ``fp32`` to ``out`` (atomically) and return the comparison report.

    mIoU is scored on the val split of ``data`` (or of ``calib`` when it is a dataset);
    ``CheckFailedError`` when the drop exceeds ``config.max_miou_drop`` (nothing is written).
    """
    scored = evaluation_data(data, calib, config)
    model = onnx.load(str(fp32))
    metadata = ModelMetadata.from_props({p.key: p.value for p in model.metadata_props}, str(fp32))
    static = metadata.preprocessing.get("static_size")
    images = calibration_images(calib, config.calibration_images, tuple(static) if static else None)
    excluded = [n.name for n in model.graph.node if n.name.startswith(FP32_STAGES)]
    record = config.record(len(images))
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
            quantize_static(str(prepared), str(quantized), _Reader(images), quant_format=QuantFormat.QDQ,
                            per_channel=config.per_channel, reduce_range=config.reduce_range,
                            activation_type=ACTIVATION_TYPES[config.activations], weight_type=QuantType.QInt8,
                            nodes_to_exclude=excluded, calibrate_method=CALIBRATION_METHODS[config.calibration])
        int8 = onnx.load(str(quantized))
    _copy_metadata(model, int8, record)
    with atomic_path(out) as tmp_path:  # scored in place; a failed gate removes the temporary file
        onnx.save_model(int8, str(tmp_path), save_as_external_data=False)
        report = compare_models(fp32, tmp_path, scored, images[0], metadata)
        report["quantization"] = record
        report["max_miou_drop_pp"] = config.max_miou_drop
        if "miou_drop_pp" in report and report["miou_drop_pp"] > config.max_miou_drop:
            raise CheckFailedError(f"INT8 gate failed: mIoU {report['miou']['fp32']:.2f} -> {report['miou']['int8']:.2f} % on {scored} val "
                                   f"({report['miou_drop_pp']:.2f} pp drop, allowed {config.max_miou_drop:g} pp); {out} was not written")
    return report


def _copy_metadata(source: onnx.ModelProto, target: onnx.ModelProto, quantization: dict) -> None:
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
    pace = f"{report['speedup']:.2f}x faster" if report["speedup"] >= 1 else f"{1 / report['speedup']:.2f}x slower than FP32 on this CPU"
    report["summary"] = f"INT8 {pace} ({latency['fp32']:.1f} -> {latency['int8']:.1f} ms){drop}"
    return report
