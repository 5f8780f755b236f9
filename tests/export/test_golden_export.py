"""Exports of committed checkpoints are byte-identical to what the toolkit wrote when they were made.

The checkpoints under ``tests/fixtures/golden`` were trained by commit df4cd8d
(``tests/fixtures/golden/make_checkpoints.py`` recreates them); the hashes are of that commit's
exports. A refactoring must leave them unchanged; a deliberate change of the exported graph or
metadata updates them in the same commit, saying why.
"""

import hashlib
from pathlib import Path

import pytest

from topics.export.exporter import ExportConfig, export_checkpoint

GOLDEN = Path(__file__).parents[1] / "fixtures" / "golden"
EXPECTED = {
    ("topics-14-1-step1.pt", None): "94d4fb5988cd8f98f810de4e7781cfb3381dccc8c581ec75eb598c3838e19d1b",
    ("topics-14-1-step1.pt", (48, 80)): "9818ce885516678a3826c2c8a5637c6ce6abbdb12f443cd31400d87cc376bef0",
    ("finetune-14-1-step1.pt", None): "c59cc080243ee2209639da15afd893f9857d6ace7c869569eeb959e306852b75",
    ("finetune-14-1-step1.pt", (48, 80)): "42ede37679d494e0d87e3e44eaadc4ca4108b5b2f223c7fb48f1faabf3002a46",
}


@pytest.mark.slow  # the two dynamic-shape exports take about 6 s each on 2 cores
@pytest.mark.parametrize(("checkpoint", "static"), list(EXPECTED), ids=lambda v: str(v))
def test_export_of_a_committed_checkpoint_is_byte_identical(checkpoint, static, tmp_path):
    out = tmp_path / "model.onnx"
    export_checkpoint(GOLDEN / checkpoint, out, ExportConfig(parity_images=2, static_size=static), None)
    assert hashlib.sha256(out.read_bytes()).hexdigest() == EXPECTED[(checkpoint, static)]
