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
trainer, the gate's measured agreements left the hash as well.
"""

import hashlib
import json
from pathlib import Path

import onnx
import pytest

from topics.export.exporter import ExportConfig, export_checkpoint

GOLDEN = Path(__file__).parents[1] / "fixtures" / "golden"
EXPECTED = {
    ("topics-14-1-step1.pt", None): "5bb57b576b5db23f12b89be4ed8bbd3f65d93e6520a4395dbc17d560f4f09bc9",
    ("topics-14-1-step1.pt", (48, 80)): "d93466122c73cac9d06a697e947d8e8e21b483c1a83e65549393c306eb18c1c5",
    ("finetune-14-1-step1.pt", None): "e55cba62c902aaf61be5b78e9fa1af8d94bdd7f9fc796add9bf4fcc896355911",
    ("finetune-14-1-step1.pt", (48, 80)): "37898b2508d8cdb84367986a56e8d0d58643e0177536dd5c779b0e4bc83713e9",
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
