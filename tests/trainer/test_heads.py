import math

import geoopt
import pytest
import torch

from topics.trainer import poincare
from topics.trainer.heads import EuclideanHead, HyperbolicHead, NewClassInit
from topics.trainer.optim import RiemannianSGD, build_optimizer, poly_lambda


def reference_logits(head: HyperbolicHead, f: torch.Tensor) -> torch.Tensor:
    """The TOPICS reference's head in float64 with geoopt: u = exp(α)f, x = project(expmap0(u)),
    ζ = exp(s)·2‖a‖·dist2plane(x; p, a) with a = (1 − c‖p‖²)·r (literal Möbius maths)."""
    import geoopt.manifolds.stereographic.math as pm

    c = head.curvature
    k = torch.tensor(-c, dtype=torch.float64)
    u = (f.double() * math.exp(min(head.feature_log_scale.item(), 0.0))).permute(0, 2, 3, 1)  # (B, H, W, D)
    x = pm.expmap0(u, k=k)
    max_norm = (1 - 4e-3) / math.sqrt(c)
    x = x * (max_norm / x.norm(dim=-1, keepdim=True).clamp_min(1e-300)).clamp(max=1.0)
    p, r = head.offsets.double(), head.normals.double()
    a = (1 - c * (p * p).sum(dim=-1, keepdim=True)) * r
    d = pm.dist2plane(x[..., None, :], p, a, k=k, signed=True)  # (B, H, W, K)
    scale = math.exp(min(head.logit_log_scale.item(), math.log(100)))
    return (scale * 2 * a.norm(dim=-1) * d).permute(0, 3, 1, 2)


@pytest.mark.parametrize(("alpha", "s"), [(None, None), (-1.0, 2.0), (0.7, 6.0)])
def test_hyperbolic_head_matches_the_reference_formula_in_float64(alpha, s):
    head = HyperbolicHead(8, 5, curvature=2.0).double()
    with torch.no_grad():
        head.offsets.copy_(poincare.project(torch.randn(5, 8, dtype=torch.float64), c=2.0, eps=0.1))  # ‖p‖ ≤ 0.9/√c
        if alpha is not None:  # 0.7 and 6.0 exercise the clamps (α ≤ 0, s ≤ ln 100)
            head.feature_log_scale.fill_(alpha)
            head.logit_log_scale.fill_(s)
    f = torch.randn(2, 8, 3, 3, dtype=torch.float64) * 12  # many points reach the projected edge
    torch.testing.assert_close(head(f), reference_logits(head, f), atol=1e-8, rtol=1e-8)


def test_scales_start_at_the_reference_values():
    head = HyperbolicHead(64, 3, curvature=2.0)
    assert head.feature_scale().item() == pytest.approx(64 ** -0.5)
    assert head.logit_scale().item() == pytest.approx(1 / 0.07)


def test_both_scales_get_gradients_and_the_radius_moves_with_the_feature_scale():
    head = HyperbolicHead(8, 4, curvature=2.0)
    f = torch.randn(2, 8, 3, 3)
    (head(f).sum() + head.radius(f).sum()).backward()
    assert head.feature_log_scale.grad.abs() > 0 and head.logit_log_scale.grad.abs() > 0
    with torch.no_grad():
        r0 = head.radius(f)
        head.feature_log_scale.sub_(1.0)
        assert (head.radius(f) < r0).all()  # features not at the edge: the radius follows the scale


def test_clipping_ablation_is_the_clipped_mlr_without_scales():
    head = HyperbolicHead(8, 5, curvature=2.0, clip_radius=1.0, scales=False)
    with torch.no_grad():
        head.offsets.copy_(torch.randn(5, 8) * 0.2)
    f = torch.randn(2, 8, 3, 3) * 3
    normals = poincare.transported_normals(head.offsets, head.normals, c=2.0)
    expected = poincare.mlr_logits(poincare.clip_features(f, 1.0), head.offsets, normals, c=2.0)
    torch.testing.assert_close(head(f), expected)
    assert not any("scale" in name for name, _ in head.named_parameters())


@pytest.mark.parametrize("make", [lambda: HyperbolicHead(8, 4, curvature=2.0), lambda: EuclideanHead(8, 4)])
def test_growing_appends_classes_and_keeps_old_logits(make):
    head = make()
    f = torch.randn(1, 8, 2, 2)
    before = head(f).detach()
    head.grow([1, -1], NewClassInit.ORIGIN, torch.Generator().manual_seed(0))
    after = head(f).detach()
    assert after.shape[1] == 6
    torch.testing.assert_close(after[:, :4], before)


def test_parent_initialisation_starts_a_child_near_its_parent():
    head = HyperbolicHead(8, 3, curvature=2.0)
    with torch.no_grad():
        head.offsets.copy_(torch.randn(3, 8) * 0.2)
    head.grow([2], NewClassInit.PARENT, torch.Generator().manual_seed(0))
    assert torch.equal(head.offsets[3], head.offsets[2])
    cos = torch.nn.functional.cosine_similarity(head.normals[3], head.normals[2], dim=0)
    assert cos > 0.95


@pytest.mark.parametrize("make", [lambda: HyperbolicHead(8, 3, curvature=2.0), lambda: EuclideanHead(8, 3)])
def test_parent_initialisation_follows_a_parent_added_in_the_same_step(make):
    # A step may add an internal node (parent 1) and its leaf (parent = the new node, index 3).
    head = make()
    head.grow([1, 3], NewClassInit.PARENT, torch.Generator().manual_seed(0))
    weights = head.normals if isinstance(head, HyperbolicHead) else head.weight
    assert weights.shape[0] == 5
    assert torch.nn.functional.cosine_similarity(weights[4], weights[1], dim=0) > 0.9


def test_riemannian_step_matches_geoopt_and_stays_in_the_ball():
    torch.manual_seed(0)
    start = poincare.project(torch.randn(4, 3), c=2.0, eps=0.3)  # inside the ball
    grad = torch.randn(4, 3)
    ours = torch.nn.Parameter(start.clone())
    theirs = geoopt.ManifoldParameter(start.clone(), manifold=geoopt.PoincareBall(c=2.0))
    ours.grad, theirs.grad = grad.clone(), grad.clone()
    RiemannianSGD([{"params": [ours], "curvature": 2.0}], lr=0.1, momentum=0.0, weight_decay=0.0).step()
    geoopt.optim.RiemannianSGD([theirs], lr=0.1).step()
    torch.testing.assert_close(ours.data, theirs.data)
    big = torch.nn.Parameter(torch.zeros(1, 3))
    big.grad = torch.full((1, 3), -1e6)
    RiemannianSGD([{"params": [big], "curvature": 2.0}], lr=1.0, momentum=0.9, weight_decay=0.0).step()
    assert big.norm().item() < 1 / math.sqrt(2.0)


def test_optimizer_puts_only_the_offsets_in_the_ball_group():
    head = HyperbolicHead(4, 2, curvature=2.0)
    opt = build_optimizer(head, head.ball_parameters(), 2.0, 0.1, 0.9, 1e-4)
    assert [g["curvature"] for g in opt.param_groups] == [None, 2.0]
    assert opt.param_groups[1]["params"][0] is head.offsets


def test_poly_schedule_decays_to_zero():
    f = poly_lambda(100, 0.9)
    assert f(0) == 1.0 and f(100) == 0.0 and 0 < f(50) < 1


def test_a_scale_past_its_clamp_is_pulled_back_in_training_and_keeps_its_gradient():
    head = HyperbolicHead(8, 4, curvature=2.0)
    with torch.no_grad():
        head.feature_log_scale.fill_(0.5)
        head.logit_log_scale.fill_(6.0)
    head(torch.randn(1, 8, 2, 2)).sum().backward()
    assert head.feature_log_scale.item() == 0.0 and head.logit_log_scale.item() == pytest.approx(math.log(100))
    assert head.feature_log_scale.grad.abs() > 0 and head.logit_log_scale.grad.abs() > 0
