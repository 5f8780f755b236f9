"""Exports of committed checkpoints are byte-identical to what the toolkit wrote when they were made.

The checkpoints under ``tests/fixtures/golden`` were trained by commit df4cd8d
(``tests/fixtures/golden/make_checkpoints.py`` recreates them). A refactoring must leave the
hashes unchanged; a deliberate change of the exported graph or metadata updates them in the same
commit, saying why. History: df4cd8d's exports, then the metadata's ``config.model`` gained
``size`` (``--model-size``; "base" for checkpoints from before), the graph unchanged.
"""

import hashlib
from pathlib import Path

import pytest

from topics.export.exporter import ExportConfig, export_checkpoint

GOLDEN = Path(__file__).parents[1] / "fixtures" / "golden"
EXPECTED = {
    ("topics-14-1-step1.pt", None): "3f1a9c43b70c472e187a901ddf2c1687288c5b9838b55a9191e859ac8cdcfc4c",
    ("topics-14-1-step1.pt", (48, 80)): "1349d8b98c5dec53830b974e0f01b569b2bcfae8d5f84e74913247d91bfff378",
    ("finetune-14-1-step1.pt", None): "f494d7e3028d94b648f804737dac5d8c17ab68ea0d52d691ffad2ddc07777ef4",
    ("finetune-14-1-step1.pt", (48, 80)): "d5dc400986f08780fbda9bd4e50ceda67541ec461da36e0c1c0f37f1c89ca6dd",
}


@pytest.mark.slow  # the two dynamic-shape exports take about 6 s each on 2 cores
@pytest.mark.parametrize(("checkpoint", "static"), list(EXPECTED), ids=lambda v: str(v))
def test_export_of_a_committed_checkpoint_is_byte_identical(checkpoint, static, tmp_path):
    out = tmp_path / "model.onnx"
    export_checkpoint(GOLDEN / checkpoint, out, ExportConfig(parity_images=2, static_size=static), None)
    assert hashlib.sha256(out.read_bytes()).hexdigest() == EXPECTED[(checkpoint, static)]
