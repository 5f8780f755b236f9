"""Exports of committed checkpoints are byte-identical to what the toolkit wrote when they were made, the parity gate's measured rounding aside.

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
metadata gives the previous hash), the graph unchanged; then the hash left out the parity gate's
measured differences (``topics.parity``'s ``max_*_diff``). Those are ONNX-vs-PyTorch rounding on the
exporting CPU: an AVX-512 EPYC wrote other last bits than the machines the hashes came from, and
``ATEN_CPU_CAPABILITY=default`` others again, with every other byte equal. They are checked against
the gate's limit instead. Then the decision's horizontal blend became one MatMul and the
hierarchy a low-resolution node table read by GatherElements (Gather copies one element at a
time; issue 12), and the input normalisation's mean and std became (1, 3, 1, W) rows (an INT8
copy runs it channels-last, where (1, 1, 1, 3) operands are about 40× slower), the rest of the body
and the head unchanged; since the MatMul may round a tie between two slots otherwise than the
trainer, the gate's measured agreements left the hash as well. Then the two per-pixel lookups
shared one (B, −1) reshape helper, which renamed and reordered a few shape nodes, the computation
unchanged.
"""

import hashlib
import json
from pathlib import Path

import onnx
import pytest

from topics.export.exporter import ExportConfig, export_checkpoint

GOLDEN = Path(__file__).parents[1] / "fixtures" / "golden"
EXPECTED = {
    ("topics-14-1-step1.pt", None): "9da52dbb963f933494abcaed613dbcfa0417256a69bf3cec45d99e67cfba6289",
    ("topics-14-1-step1.pt", (48, 80)): "3324696e6fb50e9a2c8fa12eea7501b0ab1307116313795fc99103053ce3efc1",
    ("finetune-14-1-step1.pt", None): "a70d2a97d1b7380d2722f2cb90b6760b10a3eacf9f54931b5d95fa5c5d1fed0e",
    ("finetune-14-1-step1.pt", (48, 80)): "48e2a25f1707c15cd04896d1bfbde4389f2097371c11313c4e4b959155cff798",
}


@pytest.mark.slow  # the two dynamic-shape exports take about 6 s each on 2 cores
@pytest.mark.parametrize(("checkpoint", "static"), list(EXPECTED), ids=lambda v: str(v))
def test_export_of_a_committed_checkpoint_is_byte_identical(checkpoint, static, tmp_path):
    out = tmp_path / "model.onnx"
    config = ExportConfig(parity_images=2, static_size=static)
    export_checkpoint(GOLDEN / checkpoint, out, config, None)
    model = onnx.load(str(out))
    parity = next(entry for entry in model.metadata_props if entry.key == "topics.parity")
    measured = json.loads(parity.value)
    assert measured.pop("max_logprob_diff") <= config.max_logprob_diff
    assert measured.pop("max_confidence_diff") <= config.max_logprob_diff  # |e^a - e^b| <= |a - b| for a, b <= 0
    assert measured.pop("label_agreement") >= config.min_agreement
    assert measured.pop("hierarchy_agreement") >= config.min_agreement
    parity.value = json.dumps(measured, sort_keys=True, separators=(",", ":"))
    assert hashlib.sha256(model.SerializeToString()).hexdigest() == EXPECTED[(checkpoint, static)]
