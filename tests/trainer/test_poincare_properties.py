"""Property tests over the whole float32 range: finite values and gradients, or a clear error."""

import math

import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from topics.errors import NonFiniteError
from topics.trainer import poincare

FLOAT32_MAX = 3.4e38
magnitudes = st.one_of(st.just(0.0), st.floats(1e-38, 1e-30), st.floats(1e-6, 1e2), st.floats(1e20, 1e38))
curvatures = st.sampled_from([0.1, 1.0, 2.0, 5.0, 10.0])


def vectors(scale: float, seed: int, shape) -> torch.Tensor:
    g = torch.Generator().manual_seed(seed)
    v = torch.randn(*shape, generator=g)
    return (v / v.norm(dim=1, keepdim=True).clamp_min(1e-30) * scale).float() if scale else torch.zeros(*shape)


@settings(max_examples=60, deadline=None)
@given(scale=magnitudes, c=curvatures, seed=st.integers(0, 2**16), radius=st.floats(0.0, 1.0))
def test_head_is_finite_with_finite_gradients_for_any_finite_features(scale, c, seed, radius):
    f = vectors(scale, seed, (1, 8, 3, 3)).requires_grad_()
    # offsets from the origin up to the projected edge of the ball
    p = poincare.project(vectors(radius / math.sqrt(c), seed + 1, (4, 8)), c=c).requires_grad_()
    a = vectors(1.0, seed + 2, (4, 8)).requires_grad_()
    logits = poincare.mlr_logits(poincare.clip_features(f, 1.0), p, a, c=c)
    logits.sum().backward()
    assert torch.isfinite(logits).all()
    for t in (f, p, a):
        assert torch.isfinite(t.grad).all()


@settings(max_examples=40, deadline=None)
@given(scale=magnitudes, c=curvatures, seed=st.integers(0, 2**16))
def test_exp_map_stays_in_the_ball_with_finite_gradients(scale, c, seed):
    f = vectors(scale, seed, (5, 6)).requires_grad_()
    x = poincare.expmap0(f, c=c, dim=1)
    x.sum().backward()
    assert torch.isfinite(x).all() and torch.isfinite(f.grad).all()
    assert (x.norm(dim=1) * math.sqrt(c) <= 1.0 + 1e-6).all()
    d = poincare.dist0(poincare.project(x.detach(), c=c, dim=1), c=c, dim=1)
    assert torch.isfinite(d).all()


@settings(max_examples=40, deadline=None)
@given(scale=magnitudes, seed=st.integers(0, 2**16))
def test_robust_norm_matches_float64_over_the_range(scale, seed):
    v = vectors(scale, seed, (3, 7))
    expected = v.double().norm(dim=1)
    got = poincare.robust_norm(v, dim=1, keepdim=False).double()
    assert torch.isfinite(got).all()
    torch.testing.assert_close(got, expected, rtol=1e-5, atol=1e-44)


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -float("inf")])
def test_nan_and_infinite_inputs_are_reported_not_propagated(bad):
    f = torch.zeros(1, 4, 2, 2)
    f[0, 1, 1, 1] = bad
    with pytest.raises(NonFiniteError, match="features holds 1 NaN or infinite"):
        poincare.clip_features(f, 1.0)
    with pytest.raises(NonFiniteError):
        poincare.expmap0(f, c=2.0)
    offsets = torch.zeros(3, 4)
    offsets[0, 0] = bad
    with pytest.raises(NonFiniteError, match="class offsets"):
        poincare.mlr_logits(torch.zeros(1, 4, 2, 2), offsets, torch.ones(3, 4), c=2.0)
