"""The Poincaré kernels against independent oracles: geoopt's float64 maths, the literal
Möbius-addition formula, and closed forms."""

import math

import geoopt.manifolds.stereographic.math as pm
import numpy as np
import pytest
import torch

from topics.trainer import poincare

CURVATURES = [0.1, 1.0, 2.0, 5.0]
TOL64 = 1e-10
TOL32 = {"folded_vs_oracle": 2e-3}


def ball_points(n, d, c, max_radius, generator, dtype=torch.float64):
    """n points with radii spread up to max_radius/√c."""
    direction = torch.randn(n, d, generator=generator, dtype=dtype)
    direction /= direction.norm(dim=-1, keepdim=True)
    radius = torch.rand(n, 1, generator=generator, dtype=dtype) * max_radius / math.sqrt(c)
    return direction * radius


def features_for(x, c):
    """Euclidean f with expmap0(f) = x (the inverse map), as (1, D, N, 1)."""
    norm = x.norm(dim=-1, keepdim=True).clamp_min(1e-300)
    f = torch.atanh(math.sqrt(c) * norm) * x / (math.sqrt(c) * norm)
    return f.T[None, :, :, None]


@pytest.mark.parametrize("c", CURVATURES)
def test_folded_distance_matches_literal_mobius_formula_float64(c):
    g = torch.Generator().manual_seed(0)
    x = ball_points(64, 8, c, 0.99, g)
    p = ball_points(7, 8, c, 0.999, g)  # offsets up to 0.999 of the radius
    a = torch.randn(7, 8, generator=g, dtype=torch.float64)
    folded = poincare.hyperplane_distance(features_for(x, c), p, a, c=c)[0, :, :, 0].T
    literal = poincare.point_hyperplane_distance(x, p, a, c=c)
    torch.testing.assert_close(folded, literal, atol=TOL64, rtol=TOL64)


@pytest.mark.parametrize("c", CURVATURES)
def test_signed_distance_matches_geoopt_dist2plane_float64(c):
    g = torch.Generator().manual_seed(1)
    x = ball_points(50, 6, c, 0.99, g)
    p = ball_points(5, 6, c, 0.99, g)
    a = torch.randn(5, 6, generator=g, dtype=torch.float64)
    k = torch.tensor(-c, dtype=torch.float64)
    oracle = pm.dist2plane(x[:, None, :], p[None], a[None], k=k, signed=True)
    ours = poincare.point_hyperplane_distance(x, p, a, c=c)
    torch.testing.assert_close(ours, oracle, atol=TOL64, rtol=TOL64)


def test_logit_is_twice_the_normal_norm_times_the_distance():
    g = torch.Generator().manual_seed(2)
    f = torch.randn(2, 4, 3, 5, generator=g, dtype=torch.float64) * 0.3
    p = ball_points(3, 4, 2.0, 0.9, g)
    a = torch.randn(3, 4, generator=g, dtype=torch.float64)
    logits = poincare.mlr_logits(f, p, a, c=2.0)
    d = poincare.hyperplane_distance(f, p, a, c=2.0)
    torch.testing.assert_close(logits, 2 * a.norm(dim=-1)[None, :, None, None] * d)


@pytest.mark.parametrize("c", CURVATURES)
def test_expmap0_mobius_add_and_dist0_match_geoopt_float64(c):
    g = torch.Generator().manual_seed(3)
    k = torch.tensor(-c, dtype=torch.float64)
    f = torch.randn(20, 5, generator=g, dtype=torch.float64)
    torch.testing.assert_close(poincare.expmap0(f, c=c, dim=-1), pm.expmap0(f, k=k), atol=TOL64, rtol=TOL64)
    u, v = ball_points(20, 5, c, 0.99, g), ball_points(20, 5, c, 0.99, g)
    torch.testing.assert_close(poincare.mobius_add(u, v, c=c), pm.mobius_add(u, v, k=k), atol=TOL64, rtol=TOL64)
    torch.testing.assert_close(poincare.dist0(u, c=c), pm.dist0(u, k=k), atol=TOL64, rtol=TOL64)


def test_distance_to_origin_of_mapped_features_is_twice_their_norm():
    f = torch.randn(3, 4, 2, 2, dtype=torch.float64) * 0.4
    x = poincare.expmap0(f, c=2.0)
    torch.testing.assert_close(poincare.dist0(x, c=2.0, dim=1, keepdim=True), poincare.dist0_from_features(f, c=2.0))


def test_riemannian_gradient_matches_geoopt():
    g = torch.Generator().manual_seed(4)
    p = ball_points(6, 3, 2.0, 0.95, g)
    grad = torch.randn(6, 3, generator=g, dtype=torch.float64)
    ball = __import__("geoopt").PoincareBall(c=2.0)
    torch.testing.assert_close(poincare.riemannian_gradient(p, grad, c=2.0), ball.egrad2rgrad(p, grad))


@pytest.mark.parametrize("c", [1.0, 2.0])
def test_float32_folded_head_is_close_to_the_float64_oracle(c):
    g = torch.Generator().manual_seed(5)
    f = torch.randn(1, 16, 32, 1, generator=g, dtype=torch.float64) * 0.5
    f = poincare.clip_features(f, 1.0)
    p = ball_points(10, 16, c, 0.9, g)
    a = torch.randn(10, 16, generator=g, dtype=torch.float64)
    exact = poincare.mlr_logits(f, p, a, c=c)
    approx = poincare.mlr_logits(f.float(), p.float(), a.float(), c=c).double()
    assert (approx - exact).abs().max() < TOL32["folded_vs_oracle"] * max(1.0, exact.abs().max().item())


def test_clipping_caps_the_norm_and_keeps_small_features():
    f = torch.tensor([[3.0, 4.0], [0.3, 0.4]]).T[None, :, :, None]  # norms 5 and 0.5 along dim 1
    clipped = poincare.clip_features(f, 1.0)
    np.testing.assert_allclose(clipped.norm(dim=1).flatten().numpy(), [1.0, 0.5], rtol=1e-6)
    torch.testing.assert_close(clipped[:, :, 1], f[:, :, 1])


def test_robust_norm_survives_huge_and_tiny_components():
    huge = torch.tensor([[3e30, 4e30]])
    tiny = torch.tensor([[3e-30, 4e-30]])
    assert poincare.robust_norm(huge, dim=-1).item() == pytest.approx(5e30, rel=1e-6)
    assert poincare.robust_norm(tiny, dim=-1).item() == pytest.approx(5e-30, rel=1e-6)


@pytest.mark.parametrize("scale", [0.0, 1e-30, 1.0, 1e30])
def test_head_is_finite_with_finite_gradients_for_extreme_features(scale):
    f = (torch.randn(1, 8, 4, 4) * scale).requires_grad_()
    p = (torch.randn(5, 8) * 0.2).requires_grad_()
    a = torch.randn(5, 8).requires_grad_()
    logits = poincare.mlr_logits(poincare.clip_features(f, 1.0), p, a, c=2.0)
    logits.sum().backward()
    assert torch.isfinite(logits).all()
    for t in (f, p, a):
        assert torch.isfinite(t.grad).all()


def test_project_pulls_points_inside_with_the_dtype_margin():
    x = torch.tensor([[10.0, 0.0], [0.1, 0.0]])
    out = poincare.project(x, c=2.0)
    assert out[0].norm().item() == pytest.approx((1 - 4e-3) / math.sqrt(2.0), rel=1e-6)
    torch.testing.assert_close(out[1], x[1])
