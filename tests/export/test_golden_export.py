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
unchanged. Then the decision's path sums (path-sum scores) and the hierarchy's path products of σ
were built level by level (a Split by depth and Gathers along the node axis) instead of 0/1
convolutions over nodes × candidates, the quads' top-3 came from an AveragePool and a channels-last
TopK, one ArgMax per cell replaced the four per corner, two GatherElements read the corner scores
(the horizontal blend one MatMul per row of corners), and the head's per-cell
factors moved past its convolution (B and 2√c into its weights) with asinh's Sign a Div (issue 12:
the class count's cost); the body unchanged. Then the decision's two Range constants were shared
(one initializer fewer per pair), the computation unchanged. Then the TOPICS metadata's method
options gained ``level_ce_input_base`` (null for checkpoints from before; removing that key from the
metadata gives the previous hash), the graph unchanged. Then they gained ``pseudo_threshold_rule``
("fixed") and ``median_images`` (128), the same way. Then a static export whose size is exactly
the output stride × its score map (48×80 is 8 × 6×10) got the periodic blend (``fold._periodic_blend``:
broadcast weights and a crop instead of the row Gathers and the (2(w + 1), W) blend matrix; issue 12),
so the two static hashes changed; the dynamic exports are byte-identical.
"""

import hashlib
import json
from pathlib import Path

import onnx
import pytest

from topics.export.exporter import ExportConfig, export_checkpoint

GOLDEN = Path(__file__).parents[1] / "fixtures" / "golden"
EXPECTED = {
    ("topics-14-1-step1.pt", None): "b9810ffc83a7a9f893d39a24844f54dd172b990fe5da6b96cfcf2e0197c5d07f",
    ("topics-14-1-step1.pt", (48, 80)): "2b1e35b3ea463f282c3edcd852836c9db00f465499c3509acff554e86c27526f",
    ("finetune-14-1-step1.pt", None): "d7d61d2bc931af0e01f722ef0e21c38e16f68c1cf62eb5e4521edd19683c3e4d",
    ("finetune-14-1-step1.pt", (48, 80)): "e508d7cccd9be532030606adb3548fa219f7c2c0be1410806254a2a5a8a55955",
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
