"""Exports of committed checkpoints are byte-identical to what the toolkit wrote when they were made.

The checkpoints under ``tests/fixtures/golden`` were trained by commit df4cd8d
(``tests/fixtures/golden/make_checkpoints.py`` recreates them). A refactoring must leave the
hashes unchanged; a deliberate change of the exported graph or metadata updates them in the same
commit, saying why. History: df4cd8d's exports, then the metadata's ``config.model`` gained
``size`` (``--model-size``; "base" for checkpoints from before), the graph unchanged; then the
decision became the quad-restricted argmax (Resize + ArgMax over every candidate replaced by 7
candidates per quad, issue 12), the body and head unchanged; then Asinh (head) and Softplus
(log-sigmoids) became vectorised Abs/Min/Mul/Add/Sqrt/Log/Sign and Exp/Add/Log (onnxruntime runs
both as scalar loops; issue 12), the body unchanged; then the TOPICS metadata's method options
gained ``distillation_weight`` (0.0 for checkpoints from before; removing that key from the
metadata gives the previous hash), the graph unchanged.
"""

import hashlib
from pathlib import Path

import pytest

from topics.export.exporter import ExportConfig, export_checkpoint

GOLDEN = Path(__file__).parents[1] / "fixtures" / "golden"
EXPECTED = {
    ("topics-14-1-step1.pt", None): "cfba4c16ef634a38f0658fc390f04c1da4440f4f4397d02b89ab180aed147937",
    ("topics-14-1-step1.pt", (48, 80)): "c9b0ab2c3ddcf8cdd3832ee0e725f574992864fe72cd56e1bf2d5e49386fb075",
    ("finetune-14-1-step1.pt", None): "7fe1f716337460a6ea0bbe8acf508230c3eb918c56809abf0004cb8f90a103e7",
    ("finetune-14-1-step1.pt", (48, 80)): "7e59e71fdb9b184d149577804766e2bc8e8aee4b79dcc29e268f71fe5f600eb2",
}


@pytest.mark.slow  # the two dynamic-shape exports take about 6 s each on 2 cores
@pytest.mark.parametrize(("checkpoint", "static"), list(EXPECTED), ids=lambda v: str(v))
def test_export_of_a_committed_checkpoint_is_byte_identical(checkpoint, static, tmp_path):
    out = tmp_path / "model.onnx"
    export_checkpoint(GOLDEN / checkpoint, out, ExportConfig(parity_images=2, static_size=static), None)
    assert hashlib.sha256(out.read_bytes()).hexdigest() == EXPECTED[(checkpoint, static)]
