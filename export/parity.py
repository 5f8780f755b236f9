"""The parity gate: onnxruntime on the exported graph against the PyTorch reference pipeline.

Both run on the same uint8 images (validation images when a dataset is given, else synthetic
scenes). The gate requires label agreement on at least ``min_agreement`` of the pixels and a maximum
absolute difference of the candidates' log-probabilities at the output stride (the folded head and
decode against the unfolded head) of at most ``max_logprob_diff``.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path

import cv2
import numpy as np
import onnx
import onnxruntime as ort
import torch

from topics.data.layout import find_samples
from topics.data.scene import render_scene
from topics.errors import CheckFailedError
from topics.evenly_spaced import evenly_spaced_indices
from topics.export.decode_plan import DecodePlan
from topics.export.fold import SCORES
from topics.export.reference import ReferencePipeline
from topics.images import read_image
from topics.onnx_session import cpu_session
from topics.trainer.decision import score_log_probability
from topics.trainer.model import SegmentationNet

DEFAULT_SIZE = (256, 512)


@dataclass(frozen=True)
class ParityReport:
    images: int
    sizes: list[list[int]]
    pixels: int
    label_agreement: float
    hierarchy_agreement: float
    max_logprob_diff: float
    max_confidence_diff: float

    def to_dict(self) -> dict:
        return asdict(self)

    def summary(self) -> str:
        return (f"parity on {self.images} images: labels agree on {100 * self.label_agreement:.3f} % of pixels, "
                f"max |Δ log p| = {self.max_logprob_diff:.2e}, hierarchy agrees on {100 * self.hierarchy_agreement:.3f} %")


def parity_images(data: Path | None, dataset: str, count: int, static_size: tuple[int, int] | None) -> list[np.ndarray]:
    """``count`` RGB uint8 images: evenly spaced validation images of ``data``, or synthetic scenes."""
    if data is not None:
        samples = find_samples(data, dataset, "val", labels=False)
        images = [read_image(samples[i].image) for i in evenly_spaced_indices(len(samples), count)]
    else:
        height, width = static_size or DEFAULT_SIZE
        images = [render_scene(np.random.default_rng((7, i)), height, width).image for i in range(count)]
    if static_size is not None:
        images = [cv2.resize(im, (static_size[1], static_size[0]), interpolation=cv2.INTER_LINEAR) for im in images]
    return images


def session_with_scores(proto: onnx.ModelProto, threads: int = 2) -> ort.InferenceSession:
    """An onnxruntime session of ``proto`` that also returns the internal score map."""
    debug = onnx.ModelProto()
    debug.CopyFrom(proto)
    debug.graph.output.append(onnx.helper.make_tensor_value_info(SCORES, onnx.TensorProto.FLOAT, None))
    return cpu_session(debug.SerializeToString(), threads)


def check_parity(proto: onnx.ModelProto, model: SegmentationNet, plan: DecodePlan, images: list[np.ndarray],
                 min_agreement: float, max_logprob_diff: float) -> ParityReport:
    """Run both pipelines; ``CheckFailedError`` (no file is written) when the gate fails."""
    session = session_with_scores(proto)
    reference = ReferencePipeline(model, plan)
    agree = hier_agree = pixels = 0
    worst_logp = worst_conf = 0.0
    for image in images:
        labels, confidence, hierarchy, scores = session.run(["labels", "confidence", "hierarchy", SCORES], {"image": image[None]})
        expected = reference(torch.from_numpy(image[None]))
        agree += int((labels == expected["labels"].numpy()).sum())
        hier_agree += int((hierarchy == expected["hierarchy"].numpy()).sum())
        pixels += labels.size
        got, want = (score_log_probability(t, plan.rule) for t in (torch.from_numpy(scores), expected["scores"]))
        worst_logp = max(worst_logp, float((got - want).abs().max()))
        worst_conf = max(worst_conf, float(np.abs(confidence - expected["confidence"].numpy()).max()))
    report = ParityReport(len(images), [list(im.shape[:2]) for im in images], pixels, agree / pixels, hier_agree / pixels,
                          worst_logp, worst_conf)
    if report.label_agreement < min_agreement or report.max_logprob_diff > max_logprob_diff:
        raise CheckFailedError(
            f"parity gate failed: labels agree on {100 * report.label_agreement:.3f} % of pixels (need {100 * min_agreement:.1f} %), "
            f"max |Δ log p| = {report.max_logprob_diff:.3g} (allowed {max_logprob_diff:g}); no ONNX file was written"
        )
    return report
