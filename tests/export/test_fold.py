"""The folded ONNX head against the PyTorch head and a float64 oracle."""

import math

import numpy as np
import onnx
import onnxruntime as ort
import pytest
import torch
from onnx import TensorProto, helper

from topics.export.decode_plan import DecodePlan, plan_decode
from topics.export.fold import GraphBuilder, asinh, decision, euclidean_head, hyperbolic_head, log_sigmoids, restricted_argmax
from topics.protocol import load_protocol, plan_protocol
from topics.taxonomy import load_taxonomy
from topics.trainer.decision import DecisionRule, quad_restricted_max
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


def elementwise_values() -> np.ndarray:
    """float32 values from 0 and ±1e-30 to ±3e38 (the float32 limit), both signs, on a (1, 1, 1, n) map."""
    magnitudes = np.concatenate([[0.0, 1e-30, 1e-8], np.geomspace(1e-4, 3e38, 400)])
    return np.concatenate([magnitudes, -magnitudes]).astype(np.float32).reshape(1, 1, 1, -1)


def test_asinh_from_vectorised_ops_matches_float64_over_the_float32_range():
    x = elementwise_values()
    got = run_head(lambda g, v: asinh(g, v), x).astype(np.float64)
    want = np.arcsinh(np.minimum(np.abs(x.astype(np.float64)), 1e18)) * np.sign(x)  # the clamp at 1e18 is documented
    assert np.all(np.isfinite(got))
    np.testing.assert_allclose(got, want, rtol=2e-6, atol=2e-7)
    assert got[0, 0, 0, 1] == 0.0 and np.abs(got[0, 0, 0, 3:403] + got[0, 0, 0, 406:]).max() == 0  # odd, exactly


def test_log_sigmoids_match_float64_without_underflow():
    z = elementwise_values()
    positive = run_head(lambda g, v: log_sigmoids(g, v)[0], z).astype(np.float64)
    negative = run_head(lambda g, v: log_sigmoids(g, v)[1], z).astype(np.float64)
    z64 = z.astype(np.float64)
    np.testing.assert_allclose(positive, -np.logaddexp(0, -z64), rtol=1e-6, atol=1e-7)
    np.testing.assert_allclose(negative, -np.logaddexp(0, z64), rtol=1e-6, atol=1e-7)


def test_euclidean_head_is_a_biased_1x1_convolution():
    w, b = np.random.default_rng(0).normal(size=(3, 4)), np.array([0.5, -1.0, 2.0])
    f = np.random.default_rng(1).normal(size=(1, 4, 2, 3)).astype(np.float32)
    out = run_head(lambda g, x: euclidean_head(g, x, w, b), f)
    np.testing.assert_allclose(out, np.einsum("kd,bdhw->bkhw", w, f) + b[None, :, None, None], rtol=1e-5, atol=1e-5)


def restricted_session(candidates: int, stride: int | None = None) -> ort.InferenceSession:
    g = GraphBuilder("output")
    labels, best = restricted_argmax(g, "scores", "size", candidates, stride=stride)
    inputs = [helper.make_tensor_value_info("scores", TensorProto.FLOAT, ["b", candidates, "h", "w"]),
              helper.make_tensor_value_info("size", TensorProto.INT64, [2])]
    outputs = [helper.make_tensor_value_info(labels, TensorProto.INT64, ["b", "H", "W"]),
               helper.make_tensor_value_info(best, TensorProto.FLOAT, ["b", "H", "W"])]
    model = helper.make_model(helper.make_graph(g.nodes, "decision", inputs, outputs, g.initializers),
                              opset_imports=[helper.make_opsetid("", 18)])
    model.ir_version = 10
    onnx.checker.check_model(model, full_check=True)
    return ort.InferenceSession(model.SerializeToString(), providers=["CPUExecutionProvider"])


@pytest.mark.parametrize(("candidates", "low", "size"), [(3, (7, 9), (56, 72)), (20, (8, 16), (61, 97)), (112, (5, 6), (37, 41)),
                                                          (20, (32, 64), (256, 512))])
def test_restricted_argmax_graph_decides_as_the_trainer(candidates, low, size):
    # i.i.d. noise, batch 2, sizes the quads do not tile: the graph must match its torch twin anyway
    scores = np.random.default_rng(candidates).normal(0, 3, (2, candidates, *low)).astype(np.float32)
    assert_decides_as_the_trainer(scores, size)


@pytest.mark.parametrize(("candidates", "low", "stride"), [(3, (7, 9), 8), (20, (32, 64), 8), (112, (5, 6), 16), (20, (1, 3), 16)])
def test_periodic_blend_decides_as_the_trainer_when_the_input_is_stride_times_the_scores(candidates, low, stride):
    # the static export's blend: its weights and quads come from the stride, not from the sizes
    scores = np.random.default_rng(candidates).normal(0, 3, (2, candidates, *low)).astype(np.float32)
    assert_decides_as_the_trainer(scores, (stride * low[0], stride * low[1]), stride)


@pytest.mark.parametrize(("size", "stride"), [((64, 96), None), ((61, 97), None), ((16, 24), None), ((64, 96), 8)])
def test_restricted_argmax_graph_decides_as_the_trainer_on_regions_and_on_one_winner(size, stride):
    # regions (most quads' 4 corners share their best candidate) beside noise (almost none do) in
    # one batch, and a batch where one candidate wins every cell
    rng = np.random.default_rng(1)
    regions = np.zeros((5, 8, 12), np.float32)
    for k, (top, left) in enumerate([(0, 0), (0, 6), (4, 0), (4, 6), (2, 3)]):
        regions[k, top:top + 4, left:left + 6] = 6.0
    regions += rng.normal(0, 0.5, regions.shape).astype(np.float32)
    noise = rng.normal(0, 3, regions.shape).astype(np.float32)
    labels, _ = assert_decides_as_the_trainer(np.stack([regions, noise]), size, stride)
    assert len(np.unique(labels[0])) == 5
    one_winner = rng.normal(0, 1, (2, 5, 8, 12)).astype(np.float32)
    one_winner[:, 2] += 20.0
    labels, _ = assert_decides_as_the_trainer(one_winner, size, stride)
    assert (labels == 2).all()


def assert_decides_as_the_trainer(scores: np.ndarray, size: tuple[int, int], stride: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The graph's labels and scores on (B, N, h, w) ``scores`` against ``quad_restricted_max``."""
    candidates = scores.shape[1]
    labels, best = restricted_session(candidates, stride).run(None, {"scores": scores, "size": np.array(size, np.int64)})
    want_best, want_labels = quad_restricted_max(torch.from_numpy(scores), size)
    # the graph's MatMuls round the horizontal blend in their own way: a label may differ only
    # where both candidates' bilinear scores tie to within that rounding
    full = torch.nn.functional.interpolate(torch.from_numpy(scores), size=size, mode="bilinear", align_corners=False)
    chosen = full.gather(1, torch.from_numpy(labels)[:, None]).numpy()[:, 0]
    wanted = full.gather(1, want_labels[:, None]).numpy()[:, 0]
    differ = labels != want_labels.numpy()
    assert differ.mean() < 1e-4
    np.testing.assert_allclose(chosen[differ], wanted[differ], atol=1e-5)
    np.testing.assert_allclose(best, want_best.numpy(), atol=1e-5, rtol=1e-6)
    return labels, best


def decision_session(plan: DecodePlan) -> ort.InferenceSession:
    hier, out = GraphBuilder("hierarchy"), GraphBuilder("output")
    names = decision(hier, out, "logits", "image", plan, None)
    inputs = [helper.make_tensor_value_info("logits", TensorProto.FLOAT, ["b", plan.num_channels, "h", "w"]),
              helper.make_tensor_value_info("image", TensorProto.UINT8, ["b", "H", "W", 3])]
    outputs = [helper.make_tensor_value_info(names["labels"], TensorProto.INT64, ["b", "H", "W"]),
               helper.make_tensor_value_info(names["hierarchy"], TensorProto.INT64, ["b", "H", "W"]),
               helper.make_tensor_value_info(names["scores"], TensorProto.FLOAT, ["b", plan.num_candidates, "h", "w"])]
    model = helper.make_model(helper.make_graph(hier.nodes + out.nodes, "decision", inputs, outputs, hier.initializers + out.initializers),
                              opset_imports=[helper.make_opsetid("", 18)])
    model.ir_version = 10
    onnx.checker.check_model(model, full_check=True)
    return ort.InferenceSession(model.SerializeToString(), providers=["CPUExecutionProvider"])


H6_STEPS = plan_protocol(load_protocol("14-1", "cityscapes"), load_taxonomy("h6", "cityscapes"))


@pytest.mark.parametrize("step", [0, len(H6_STEPS) - 1])
@pytest.mark.parametrize("rule", list(DecisionRule))
def test_decision_graph_scores_and_hierarchy_follow_the_plan_in_float64(step, rule):
    # the graph builds path sums and path products level by level; the plan defines them with its
    # 0/1 matrices: scores and, at the output stride (image = logit size, so each pixel's nearest
    # cell is its own), the hierarchy node anc_{K_c}(c) of the chosen candidate must follow
    plan = plan_decode(H6_STEPS[step], 0.5, rule)
    z = np.random.default_rng(step).normal(0, 2.5, (2, plan.num_channels, 9, 11)).astype(np.float32)
    labels, hierarchy, scores = decision_session(plan).run(None, {"logits": z, "image": np.zeros((2, 9, 11, 3), np.uint8)})
    z64 = z.astype(np.float64)
    log_p, log_q = -np.logaddexp(0, -z64), -np.logaddexp(0, z64)  # log σ(z), log σ(−z)
    if rule is DecisionRule.PATH_SUM:
        want = np.einsum("nc,bchw->bnhw", plan.path_sum_decode.astype(np.float64), z64)
    else:
        want = np.einsum("nc,bchw->bnhw", plan.decode.astype(np.float64), np.concatenate([log_p, log_q], axis=1))
    np.testing.assert_allclose(scores, want, atol=2e-5 * max(1.0, np.abs(want).max()))
    path = np.einsum("vc,bchw->bvhw", plan.path.astype(np.float64), log_p)
    counts = np.einsum("nv,bvhw->bnhw", plan.on_path.astype(np.float64), path >= math.log(0.5)).astype(np.int64)
    chosen = np.take_along_axis(counts, labels[:, None], axis=1)[:, 0]
    assert np.array_equal(hierarchy, plan.node_of[labels, chosen])
    assert (hierarchy >= 0).any() and (hierarchy == -1).any() and (chosen > 1).any()  # every branch of the rule is exercised


def test_tree_levels_put_each_node_after_its_parent():
    plan = plan_decode(H6_STEPS[-1], 0.5)
    order = np.concatenate([nodes for nodes, _ in plan.levels])
    assert sorted(order) == list(range(plan.num_channels))
    for depth, (nodes, parents) in enumerate(plan.levels):
        for node, parent in zip(nodes, parents):
            ancestors = set(np.flatnonzero(plan.path[node]))
            if depth == 0:
                assert ancestors == {node} and parent == -1
            else:
                assert ancestors == set(np.flatnonzero(plan.path[plan.levels[depth - 1][0][parent]])) | {node}
    deepest = plan.node_of[np.arange(plan.num_candidates), plan.on_path.sum(axis=1).astype(int)]
    assert np.array_equal(order[plan.candidate_positions], deepest)
