"""The folded ONNX head against the PyTorch head and a float64 oracle."""

import math

import numpy as np
import onnx
import onnxruntime as ort
import pytest
import torch
from onnx import TensorProto, helper

from topics.export.fold import GraphBuilder, euclidean_head, hyperbolic_head
from topics.trainer.heads import HyperbolicHead


def run_head(build, embedding: np.ndarray) -> np.ndarray:
    g = GraphBuilder("head")
    logits = build(g, "embedding")
    graph = helper.make_graph(g.nodes, "head", [helper.make_tensor_value_info("embedding", TensorProto.FLOAT, ["b", "d", "h", "w"])],
                              [helper.make_tensor_value_info(logits, TensorProto.FLOAT, ["b", "k", "h", "w"])], g.initializers)
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 18)])
    model.ir_version = 10
    onnx.checker.check_model(model, full_check=True)
    session = ort.InferenceSession(model.SerializeToString(), providers=["CPUExecutionProvider"])
    return session.run(None, {"embedding": embedding})[0]


@pytest.mark.parametrize(("c", "max_offset", "feature_scale", "logit_scale", "clip"),
                         [(2.0, 0.5, 0.125, 14.3, None), (2.0, 0.99, 0.3, 100.0, None), (1.0, 0.999, 1.0, 1.0, 1.0),
                          (5.0, 0.9, 0.5, 3.0, 0.8)])
def test_folded_hyperbolic_head_matches_the_float64_head(c, max_offset, feature_scale, logit_scale, clip):
    g = torch.Generator().manual_seed(0)
    d, k = 16, 12
    direction = torch.randn(k, d, generator=g, dtype=torch.float64)
    offsets = direction / direction.norm(dim=1, keepdim=True) * torch.rand(k, 1, generator=g, dtype=torch.float64) * max_offset / math.sqrt(c)
    normals = torch.randn(k, d, generator=g, dtype=torch.float64)
    f = torch.randn(2, d, 5, 7, generator=g, dtype=torch.float64) * 8  # many features reach the limit
    head = HyperbolicHead(d, k, curvature=c, clip_radius=clip).double()
    with torch.no_grad():
        head.offsets.copy_(offsets)
        head.normals.copy_(normals)
        head.feature_log_scale.fill_(math.log(feature_scale))
        head.logit_log_scale.fill_(math.log(logit_scale))
        exact = head(f).numpy()
        torch_head = head.float()(f.float()).double().numpy()
    folded = run_head(lambda gb, x: hyperbolic_head(gb, x, offsets.numpy(), normals.numpy(), c, head.radius_limit,
                                                    feature_scale, logit_scale), f.float().numpy())
    scale = max(1.0, np.abs(exact).max())
    assert np.abs(folded - exact).max() < 2e-3 * scale
    assert np.abs(folded - torch_head).max() < 2e-3 * scale


def test_folded_head_is_finite_for_zero_and_huge_features():
    offsets, normals = np.zeros((3, 4)), np.eye(3, 4)
    features = np.zeros((1, 4, 2, 2), np.float32)
    features[0, :, 1, 1] = 1e18
    out = run_head(lambda g, x: hyperbolic_head(g, x, offsets, normals, 2.0, 1.0), features)
    assert np.isfinite(out).all()


def test_euclidean_head_is_a_biased_1x1_convolution():
    w, b = np.random.default_rng(0).normal(size=(3, 4)), np.array([0.5, -1.0, 2.0])
    f = np.random.default_rng(1).normal(size=(1, 4, 2, 3)).astype(np.float32)
    out = run_head(lambda g, x: euclidean_head(g, x, w, b), f)
    np.testing.assert_allclose(out, np.einsum("kd,bdhw->bkhw", w, f) + b[None, :, None, None], rtol=1e-5, atol=1e-5)
