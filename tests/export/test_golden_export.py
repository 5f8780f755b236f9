"""Exports of committed checkpoints are byte-identical to what the toolkit wrote when they were made.

The checkpoints under ``tests/fixtures/golden`` were trained by commit df4cd8d
(``tests/fixtures/golden/make_checkpoints.py`` recreates them). A refactoring must leave the
hashes unchanged; a deliberate change of the exported graph or metadata updates them in the same
commit, saying why. History: df4cd8d's exports, then the metadata's ``config.model`` gained
``size`` (``--model-size``; "base" for checkpoints from before), the graph unchanged; then the
decision became the quad-restricted argmax (Resize + ArgMax over every candidate replaced by 7
candidates per quad, issue 12), the body and head unchanged.
"""

import hashlib
from pathlib import Path

import pytest

from topics.export.exporter import ExportConfig, export_checkpoint

GOLDEN = Path(__file__).parents[1] / "fixtures" / "golden"
EXPECTED = {
    ("topics-14-1-step1.pt", None): "780951f18afc1748bc0035198aba6ab2887c8f5704e3332a52bbcf057f44e1b2",
    ("topics-14-1-step1.pt", (48, 80)): "3529714320d9895cc6dde7328fd4b1360b9c6b72628cf23ff116d4823fe6fdf6",
    ("finetune-14-1-step1.pt", None): "7feafcf47bd7bb53182b6229682b6bef00d467f60d7eaffda20649ab171627e0",
    ("finetune-14-1-step1.pt", (48, 80)): "16abb5e9aa4abfe6876385f5c4b03bdb1b7842a7931f5c7b2f6868ed46d3c56d",
}


@pytest.mark.slow  # the two dynamic-shape exports take about 6 s each on 2 cores
@pytest.mark.parametrize(("checkpoint", "static"), list(EXPECTED), ids=lambda v: str(v))
def test_export_of_a_committed_checkpoint_is_byte_identical(checkpoint, static, tmp_path):
    out = tmp_path / "model.onnx"
    export_checkpoint(GOLDEN / checkpoint, out, ExportConfig(parity_images=2, static_size=static), None)
    assert hashlib.sha256(out.read_bytes()).hexdigest() == EXPECTED[(checkpoint, static)]
