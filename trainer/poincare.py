"""Poincaré-ball kernels for the hyperbolic segmentation head (torch, differentiable).

Notation (used throughout this package):

==========  ==================================================================================
``c > 0``   curvature; the ball is {x : c‖x‖² < 1}, of radius 1/√c (geoopt's k = −c)
``f``       Euclidean feature, before the exponential map
``x``       point on the ball (a pixel embedding)
``p``       class offset, a point on the ball, shape (K, D)
``a``       class normal, a tangent vector given at the origin, shape (K, D); â = a/‖a‖
``K``       number of classes (taxonomy nodes); ``D`` embedding dimension
shapes      feature maps are (B, D, H, W) with the embedding on dim 1; point sets are (N, D)
==========  ==================================================================================

Möbius addition: u ⊕ v = ((1 + 2c⟨u,v⟩ + c‖v‖²) u + (1 − c‖u‖²) v) / (1 + 2c⟨u,v⟩ + c²‖u‖²‖v‖²).

Hyperplane H(p, a) = {x : ⟨(−p) ⊕ x, a⟩ = 0}. Signed distance of x to it (Ganea et al. 2018):

    d(x; p, a) = (1/√c) · asinh( 2√c ⟨w, â⟩ / (1 − c‖w‖²) ),   w = (−p) ⊕ x.

The MLR logit (TOPICS eq. 2, normal transported from the origin as in Ganea's and HESP's code) is
ζ(x) = 2‖a‖ · d(x; p, a). The folded form never builds w: with s = ‖x‖², π = ⟨p, â⟩,
B = 1 − c‖p‖² and W = B·â + 2c·π·p (one (K, D) matrix),

    2√c ⟨w, â⟩ / (1 − c‖w‖²) = 2√c · (⟨x, W⟩ − π (1 + c s)) / ((1 − c s) · B),

so the head is one 1×1 convolution plus elementwise terms (hyperbolic_math.md §2.2).

The TOPICS reference transports the normal from the origin by the conformal factor,
a_k = (1 − c‖p_k‖²)·r_k with r_k the learned normal (``transported_normals``), so its logit is
2(1 − c‖p_k‖²)‖r_k‖·d; the direction â, and so d, is that of r_k.

Numerics (float32): the exponential map's output is kept inside the ball. Projecting x onto
‖x‖ ≤ (1 − ε)/√c is the same as capping the feature norm at ``projection_radius`` =
artanh(1 − ε)/√c before the map, which is how the folded form applies it (optionally with a
smaller Guo et al. clipping radius, an ablation); 1 − c‖x‖² is computed as 1/cosh²(√c‖f‖), never
as a difference of nearly equal numbers; norms are taken after scaling by the largest component,
so huge features do not overflow. Offsets are kept inside the ball by ``project``.
"""

from __future__ import annotations

import math

import torch
from torch import Tensor

from topics.errors import NonFiniteError

NORM_FLOOR = 1e-15
"""Smallest norm we divide by."""

BALL_EPS = {torch.float32: 4e-3, torch.float64: 1e-5}
"""Relative margin from the boundary used by ``project``: ‖x‖ ≤ (1 − eps)/√c (geoopt's values)."""

TANH_CLAMP = 15.0
"""tanh(15) is 1 to float64 precision; larger arguments only cost accuracy in cosh²."""


def require_finite(tensor: Tensor, what: str) -> Tensor:
    """``tensor`` unchanged; ``NonFiniteError`` when it holds NaN or ±inf (never propagate those).

    Feature maps are checked through their ``robust_norm``, which is non-finite exactly when some
    component is (finite huge components do not overflow it) and is D times smaller.
    """
    if not torch.isfinite(tensor).all():
        bad = (~torch.isfinite(tensor)).sum().item()
        raise NonFiniteError(f"{what} holds {bad} NaN or infinite values; the hyperbolic maths needs finite inputs")
    return tensor


def robust_norm(v: Tensor, dim: int, keepdim: bool = True) -> Tensor:
    """Euclidean norm along ``dim`` that neither overflows nor underflows in float32.

    ‖v‖ = m · ‖v / m‖ with m = max|v| (m = 1 for the zero vector). Same shape as ``v`` with ``dim``
    reduced to size 1 (``keepdim``).
    """
    # ‖v‖ = m‖v/m‖ for any m > 0, so m carries no gradient; detaching it avoids inf/inf in backward
    scale = v.detach().abs().amax(dim=dim, keepdim=True)
    scale = torch.where(scale == 0, torch.ones_like(scale), scale)  # NaN and inf stay: they must show
    unit = v / scale
    squares = (unit * unit).sum(dim=dim, keepdim=True)  # much faster than vector_norm over dim 1
    zero = squares == 0
    root = torch.where(zero, torch.zeros_like(squares), torch.sqrt(torch.where(zero, torch.ones_like(squares), squares)))
    norm = scale * root  # the inner where keeps sqrt's gradient finite at the zero vector
    return norm if keepdim else norm.squeeze(dim)


def clip_features(f: Tensor, radius: float, dim: int = 1) -> Tensor:
    """Guo et al.'s feature clipping: f · min(1, r/‖f‖). Any shape; ``dim`` is the embedding axis.

    ``NonFiniteError`` for NaN or infinite features."""
    norm = require_finite(robust_norm(f, dim), "features")  # non-finite exactly when f is
    # r·(f/‖f‖) rather than f·(r/‖f‖): the gradient of the latter sums f·grad over the embedding,
    # which overflows float32 for huge features
    unit = f / norm.clamp_min(NORM_FLOOR)
    return torch.where(norm > radius, radius * unit, f)


def expmap0(f: Tensor, *, c: float, dim: int = 1) -> Tensor:
    """Exponential map at the origin: x = tanh(√c‖f‖) · f / (√c‖f‖).

    Any shape, embedding on ``dim``; √c‖f‖ is clamped to ≥ NORM_FLOOR, so f = 0 maps to 0 with
    finite gradients. √c‖x‖ = tanh(√c‖f‖) ≤ 1, reaching 1 (the boundary) in float32 from about
    √c‖f‖ = 9 on: clip features first (``clip_features``), or ``project`` the result.
    """
    sqrt_c = math.sqrt(c)
    z = (sqrt_c * require_finite(robust_norm(f, dim), "features")).clamp_min(NORM_FLOOR)
    return f * (torch.tanh(z) / z)


def project(x: Tensor, *, c: float, dim: int = -1, eps: float | None = None) -> Tensor:
    """Pull points back inside the ball: ‖x‖ ≤ (1 − eps)/√c, eps from BALL_EPS by dtype."""
    eps = BALL_EPS.get(x.dtype, 1e-5) if eps is None else eps
    max_norm = (1.0 - eps) / math.sqrt(c)
    norm = robust_norm(x, dim)
    return x * torch.clamp(max_norm / norm.clamp_min(NORM_FLOOR), max=1.0)


def mobius_add(u: Tensor, v: Tensor, *, c: float, dim: int = -1) -> Tensor:
    """Möbius addition u ⊕_c v (broadcasting shapes, vectors on ``dim``); the literal formula."""
    uv = (u * v).sum(dim=dim, keepdim=True)
    uu = (u * u).sum(dim=dim, keepdim=True)
    vv = (v * v).sum(dim=dim, keepdim=True)
    numerator = (1 + 2 * c * uv + c * vv) * u + (1 - c * uu) * v
    return numerator / (1 + 2 * c * uv + c * c * uu * vv).clamp_min(NORM_FLOOR)


def dist0(x: Tensor, *, c: float, dim: int = -1, keepdim: bool = False) -> Tensor:
    """Geodesic distance to the origin: (2/√c) · artanh(√c‖x‖), with √c‖x‖ clamped to 1 − 1e-7."""
    sqrt_c = math.sqrt(c)
    z = (sqrt_c * robust_norm(x, dim, keepdim=keepdim)).clamp(max=1 - 1e-7)
    return 2.0 / sqrt_c * torch.atanh(z)


def dist0_from_features(f: Tensor, *, c: float, dim: int = 1, radius: float | None = None) -> Tensor:
    """dist0(expmap0(f')) without the round trip: (2/√c)·artanh(tanh(√c‖f'‖)) = 2‖f'‖, f' being f
    clipped to norm ``radius`` (or f), i.e. 2·min(‖f‖, r).

    Exact for any ‖f‖ (the round trip saturates in float32 near the boundary). Shape of ``f``
    with ``dim`` reduced to 1.
    """
    norm = robust_norm(f, dim)
    return 2.0 * (norm if radius is None else norm.clamp(max=radius))


def projection_radius(c: float, dtype: torch.dtype = torch.float32) -> float:
    """Feature norm at which expmap0 reaches the projected edge of the ball: artanh(1 − ε)/√c,
    ε = BALL_EPS[dtype] (4e-3 for float32: 2.196 at c = 2). Capping ‖f‖ there equals ``project``
    applied after ``expmap0``."""
    return math.atanh(1.0 - BALL_EPS.get(dtype, 1e-5)) / math.sqrt(c)


def transported_normals(p: Tensor, r: Tensor, *, c: float) -> Tensor:
    """a_k = (1 − c‖p_k‖²)·r_k: the normal r_k given at the origin, scaled by the conformal factor
    at the offset p_k, as the TOPICS reference does. p, r: (K, D) -> (K, D)."""
    return (1.0 - c * (p * p).sum(dim=-1, keepdim=True)) * r


def folded_hyperplanes(p: Tensor, a: Tensor, *, c: float) -> tuple[Tensor, Tensor, Tensor, Tensor]:
    """Per-class constants of the folded MLR: (W (K, D), π (K,), B (K,), ‖a‖ (K,)).

    W_k = B_k·â_k + 2c·π_k·p_k with π_k = ⟨p_k, â_k⟩ and B_k = 1 − c‖p_k‖². p, a: (K, D).
    """
    a_norm = robust_norm(a, dim=-1).clamp_min(NORM_FLOOR)
    a_hat = a / a_norm
    pi = (p * a_hat).sum(dim=-1)
    b = 1.0 - c * (p * p).sum(dim=-1)
    w = b[:, None] * a_hat + 2.0 * c * pi[:, None] * p
    return w, pi, b, a_norm.squeeze(-1)


def hyperplane_distance(f: Tensor, p: Tensor, a: Tensor, *, c: float, radius: float | None = None) -> Tensor:
    """Signed distances d(expmap0(f'); p_k, a_k) of every pixel to every hyperplane, folded form.

    f: (B, D, H, W) Euclidean features; f' = f clipped to norm ``radius`` (Guo et al.), or f itself
    when ``radius`` is None; p, a: (K, D). Returns (B, K, H, W) in f's dtype. With x = expmap0(f')
    and y_k = ⟨x, W_k⟩ (a 1×1 conv): d = asinh( 2√c (y − π(1 + c s)) / ((1 − c s) · B) ) / √c, where
    c s = tanh²(√c‖f'‖) and 1 − c s = 1/cosh²(√c‖f'‖). The norm of f is taken once. B_k is clamped
    to ≥ NORM_FLOOR; offsets should be kept inside the ball with ``project``.
    """
    sqrt_c = math.sqrt(c)
    w, pi, b, _ = folded_hyperplanes(p, a, c=c)
    norm = require_finite(robust_norm(f, dim=1), "features")  # non-finite exactly when f is
    # clipping f to norm R and mapping it is one rescaling of f: x = f · tanh(√c·min(‖f‖, R)) / (√c‖f‖)
    capped = norm if radius is None else norm.clamp(max=radius)
    z = (sqrt_c * capped).clamp_min(NORM_FLOOR)
    t = torch.tanh(z)
    x = f * (t / (sqrt_c * norm).clamp_min(NORM_FLOOR))
    cs, one_minus_cs = t * t, 1.0 / torch.cosh(z.clamp(max=TANH_CLAMP)) ** 2
    batch, _, height, width = x.shape
    y = (w @ x.reshape(batch, x.shape[1], -1)).view(batch, -1, height, width)  # the 1×1 conv, as a matmul
    numerator = y - pi[None, :, None, None] * (1.0 + cs)
    denominator = one_minus_cs * b.clamp_min(NORM_FLOOR)[None, :, None, None]
    return asinh(2.0 * sqrt_c * numerator / denominator) / sqrt_c


def asinh(z: Tensor) -> Tensor:
    """asinh(z) = sign(z)·log1p(|z| + z²/(1 + √(1 + z²))): exact, accurate near 0, twice as fast as
    torch.asinh on CPU. |z| is capped at 1e18 (asinh 42.1) so that z² stays finite in float32."""
    a = z.abs().clamp(max=1e18)
    return torch.sign(z) * torch.log1p(a + a * a / (1.0 + torch.sqrt(1.0 + a * a)))


def mlr_logits(f: Tensor, p: Tensor, a: Tensor, *, c: float, radius: float | None = None) -> Tensor:
    """Poincaré MLR logits ζ_k = 2‖a_k‖ · d(expmap0(f'); p_k, a_k). Shapes as ``hyperplane_distance``."""
    require_finite(p, "class offsets")
    a_norm = robust_norm(require_finite(a, "class normals"), dim=-1).squeeze(-1)
    return 2.0 * a_norm[None, :, None, None] * hyperplane_distance(f, p, a, c=c, radius=radius)


def point_hyperplane_distance(x: Tensor, p: Tensor, a: Tensor, *, c: float) -> Tensor:
    """Signed distances of ball points x (N, D) to hyperplanes (p, a) (K, D): (N, K), literal form.

    d = (1/√c) asinh( 2√c⟨w, â⟩ / (1 − c‖w‖²) ), w = (−p_k) ⊕ x_n. Used for hyperplane relations
    (L_rel), where N and K are small, and as the readable oracle of the folded form.
    """
    sqrt_c = math.sqrt(c)
    w = mobius_add(-p[None, :, :], x[:, None, :], c=c)  # (N, K, D)
    a_hat = a / robust_norm(a, dim=-1).clamp_min(NORM_FLOOR)
    wa = (w * a_hat[None]).sum(dim=-1)
    ww = (w * w).sum(dim=-1)
    return asinh(2.0 * sqrt_c * wa / (1.0 - c * ww).clamp_min(NORM_FLOOR)) / sqrt_c


def riemannian_gradient(p: Tensor, grad: Tensor, *, c: float) -> Tensor:
    """Euclidean gradient -> Riemannian gradient on the ball: grad · (1 − c‖p‖²)² / 4. p: (K, D)."""
    factor = (1.0 - c * (p * p).sum(dim=-1, keepdim=True)) ** 2 / 4.0
    return grad * factor
