"""The classifier head and the decision, folded into plain ONNX ops appended to the body's graph.

Hyperbolic head (see ``topics.trainer.poincare`` and ``HyperbolicHead``): with the per-class
constants precomputed in float64, a_k = B_k·r_k (the transported normal), W_k = B_k·â_k +
2c·π_k·p_k, π_k = ⟨p_k, â_k⟩, B_k = 1 − c‖p_k‖², feature scale e, logit scale L and norm limit R
(the ball projection, or a smaller clipping radius), the logits are

    n = ‖f‖, f' = f·min(1, (R/e)/n), n' = min(n, R/e), z = (√c·e)·n', t = tanh(z), x' = f'·t/z,
    c s = t², ζ = (2L‖a‖/√c) · asinh( 2√c (Conv1x1(x', e·W) − π(1 + c s)) / ((1 − c s)·B) ),

one 1×1 convolution plus elementwise ops: x = e·x' is the ball point of u = e·f, and both scales
live in constants (R/e, √c·e, e·W, 2L‖a‖/√c), so they add no op. The Euclidean head is one 1×1 convolution with bias.
The decision (``decode_plan``) adds log σ(z) = Min(z, 0) − log(1 + exp(−|z|)) (onnxruntime's Sigmoid
underflows to 0, so Log(Sigmoid) would give −inf), two 1×1 convolutions with fixed 0/1 weights
(candidates — on the log-sigmoids, or on the raw logits for the path-sum rule — and node paths),
the hierarchy count, and the quad-restricted argmax at the input size (``restricted_argmax``,
the graph form of ``topics.trainer.decision.quad_restricted_max``). Only standard-domain ops are
used: no Einsum, no loops over classes.
"""

from __future__ import annotations

import math

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper

from topics.export.decode_plan import DecodePlan
from topics.trainer.decision import QUAD_SLOTS_BY_MEAN, DecisionRule

EPS = 1e-12
"""Norm floor of the folded head (matches poincare.NORM_FLOOR's role in float32)."""

SCORES = "hierarchy/scores"
"""Internal tensor (B, N, h, w): candidate scores at the output stride (parity checks read it)."""

END = np.iinfo(np.int64).max
"""Slice end meaning "to the end of the axis"."""


class GraphBuilder:
    """Collects nodes and initializers with deterministic names under ``prefix``."""

    def __init__(self, prefix: str) -> None:
        self.prefix = prefix
        self.nodes: list[onnx.NodeProto] = []
        self.initializers: list[onnx.TensorProto] = []
        self._count = 0

    def const(self, name: str, value: np.ndarray) -> str:
        full = f"{self.prefix}/{name}"
        taken = {t.name for t in self.initializers}
        k = 2
        while full in taken:
            full, k = f"{self.prefix}/{name}_{k}", k + 1
        self.initializers.append(numpy_helper.from_array(np.asarray(value), full))
        return full

    def op(self, op_type: str, inputs: list[str], output: str | None = None, **attrs) -> str:
        self._count += 1
        name = f"{self.prefix}/{op_type}_{self._count}"
        out = output or f"{name}:0"
        self.nodes.append(helper.make_node(op_type, inputs, [out], name=name, **attrs))
        return out



def hyperbolic_constants(offsets: np.ndarray, normals: np.ndarray, c: float) -> dict[str, np.ndarray]:
    """W (K, D), π (K,), B (K,), ‖a‖ (K,) computed in float64 from offsets p and learned normals r
    (K, D), the normal transported to the offset: a = (1 − c‖p‖²)·r; B and ‖a‖ floored at 1e-15.

    The float64 twin of ``poincare.transported_normals`` + ``poincare.folded_hyperplanes``, the
    training head's float32 form (whose ‖a‖ is the overflow-safe scaled norm). Run in float64, those
    differ from these in the last bits and would change about one exported float32 constant in
    three million, so the export keeps this form."""
    p, r = offsets.astype(np.float64), normals.astype(np.float64)
    b = 1.0 - c * (p * p).sum(axis=1)
    a = b[:, None] * r
    a_norm = np.maximum(np.linalg.norm(a, axis=1), 1e-15)
    a_hat = a / a_norm[:, None]
    pi = (p * a_hat).sum(axis=1)
    w = b[:, None] * a_hat + 2.0 * c * pi[:, None] * p
    return {"W": w, "pi": pi, "B": np.maximum(b, 1e-15), "a_norm": a_norm}


def _col(values: np.ndarray) -> np.ndarray:
    """(K,) -> (1, K, 1, 1) float32 for broadcasting over (B, K, h, w)."""
    return np.asarray(values, dtype=np.float32).reshape(1, -1, 1, 1)


def hyperbolic_head(g: GraphBuilder, f: str, offsets: np.ndarray, normals: np.ndarray, c: float, radius: float,
                    feature_scale: float = 1.0, logit_scale: float = 1.0) -> str:
    """Append the folded Poincaré MLR; returns the logits (B, K, h, w). ``radius`` limits ‖e·f‖."""
    k = hyperbolic_constants(offsets, normals, c)
    sqrt_c, e = math.sqrt(c), float(feature_scale)
    norm = g.op("ReduceL2", [f, g.const("axes", np.array([1], np.int64))], keepdims=1)
    one = g.const("one", np.array(1.0, np.float32))
    safe = g.op("Max", [norm, g.const("eps", np.array(EPS, np.float32))])
    scale = g.op("Min", [g.op("Div", [g.const("radius", np.array(radius / e, np.float32)), safe]), one])
    clipped = g.op("Mul", [f, scale])
    z = g.op("Mul", [g.op("Mul", [safe, scale]), g.const("sqrt_c", np.array(sqrt_c * e, np.float32))])
    t = g.op("Tanh", [z])
    x = g.op("Mul", [clipped, g.op("Div", [t, z])])
    cs = g.op("Mul", [t, t])
    y = g.op("Conv", [x, g.const("W", (e * k["W"]).astype(np.float32)[:, :, None, None])])
    numerator = g.op("Sub", [y, g.op("Mul", [g.const("pi", _col(k["pi"])), g.op("Add", [cs, one])])])
    denominator = g.op("Mul", [g.op("Sub", [one, cs]), g.const("B", _col(k["B"]))])
    argument = g.op("Div", [g.op("Mul", [numerator, g.const("two_sqrt_c", np.array(2 * sqrt_c, np.float32))]), denominator])
    return g.op("Mul", [asinh(g, argument), g.const("scale", _col(2 * float(logit_scale) * k["a_norm"] / sqrt_c))])


ASINH_LIMIT = 1e18
"""|x| is clamped here before squaring (float32 x² overflows near 1.8e19): asinh(1e18) ≈ 42.1."""


def asinh(g: GraphBuilder, x: str) -> str:
    """asinh(x) = sign(x) · log(a + √(a² + 1)), a = min(|x|, ASINH_LIMIT), elementwise.

    onnxruntime's Asinh kernel is a scalar loop, about 4.5× slower than these vectorised ops; the
    head runs it on every node at every cell, so it grows with the class count.
    """
    a = g.op("Min", [g.op("Abs", [x]), g.const("asinh_limit", np.array(ASINH_LIMIT, np.float32))])
    root = g.op("Sqrt", [g.op("Add", [g.op("Mul", [a, a]), g.const("asinh_one", np.array(1.0, np.float32))])])
    return g.op("Mul", [g.op("Log", [g.op("Add", [a, root])]), g.op("Sign", [x])])


def euclidean_head(g: GraphBuilder, f: str, weight: np.ndarray, bias: np.ndarray) -> str:
    return g.op("Conv", [f, g.const("W", weight.astype(np.float32)[:, :, None, None]), g.const("b", bias.astype(np.float32))])


def log_sigmoids(g: GraphBuilder, z: str, *, with_negative: bool = True) -> tuple[str, str | None]:
    """(log σ(z), log σ(−z)) = (Min(z, 0) − s, Min(−z, 0) − s) with s = log(1 + exp(−|z|)) (the
    softplus of −|z|, from vectorised Exp and Log: onnxruntime's Softplus is a scalar loop); the
    second is None (no nodes) when ``with_negative`` is False."""
    zero = g.const("zero", np.array(0.0, np.float32))
    decay = g.op("Exp", [g.op("Neg", [g.op("Abs", [z])])])
    soft = g.op("Log", [g.op("Add", [decay, g.const("one", np.array(1.0, np.float32))])])
    positive = g.op("Sub", [g.op("Min", [z, zero]), soft])
    if not with_negative:
        return positive, None
    negative = g.op("Sub", [g.op("Min", [g.op("Neg", [z]), zero]), soft])
    return positive, negative


def decision(hier: GraphBuilder, g: GraphBuilder, logits: str, image: str, plan: DecodePlan,
             static_size: tuple[int, int] | None) -> dict[str, str]:
    """Append the decision: the log-space hierarchy at the output stride (nodes of ``hier``), then
    the restricted upsampling + argmax and the per-pixel outputs (nodes of ``g``); returns the
    output names.

    Only each quad's 7 slots are upsampled; the hierarchy node of the chosen candidate is read
    from a low-resolution table of every candidate's node at the pixel's nearest cell, one
    GatherElements per pixel.
    """
    path_sum = plan.rule is DecisionRule.PATH_SUM
    positive, negative = log_sigmoids(hier, logits, with_negative=not path_sum)  # log σ(−z) only feeds path-product
    if path_sum:
        scores = hier.op("Conv", [logits, hier.const("decode", plan.path_sum_decode[:, :, None, None])], output=SCORES)
    else:
        both = hier.op("Concat", [positive, negative], axis=1)
        scores = hier.op("Conv", [both, hier.const("decode", plan.decode[:, :, None, None])], output=SCORES)
    path = hier.op("Conv", [positive, hier.const("path", plan.path[:, :, None, None])])
    nodes = _hierarchy_nodes(hier, _qualifying_counts(hier, path, plan), plan)
    size = _output_size(g, image, static_size)
    labels, best = restricted_argmax(g, scores, size, plan.num_candidates)  # (B, 1, H, W) each
    hierarchy = _at_pixels(g, nodes, labels, size)
    squeeze = g.const("squeeze_axis", np.array([1], np.int64))
    return {
        "labels": g.op("Squeeze", [labels, squeeze], output="labels"),
        "confidence": g.op("Squeeze", [g.op("Sigmoid" if plan.rule is DecisionRule.PATH_SUM else "Exp", [best]), squeeze],
                           output="confidence"),
        "hierarchy": g.op("Squeeze", [hierarchy, squeeze], output="hierarchy"),
        "scores": scores,
    }


def restricted_argmax(g: GraphBuilder, scores: str, size: str, candidates: int) -> tuple[str, str]:
    """(B, N, h, w) scores, ``size`` = (H, W) int64 -> (label (B, 1, H, W) int64, its bilinear score
    (B, 1, H, W)): ``quad_restricted_max`` in standard ops.

    Edge Pad, the 4 corner Slices of every quad, ArgMax of each and TopK(3) of their sum give the
    quad's 7 slots and, by GatherElements, the slots' 4 corner scores; then the horizontal blend
    at (2(h + 1), W) as one MatMul (``_column_blend``), the vertical difference at the quads' rows,
    a row Gather and the vertical blend at (H, W), ArgMax over the 7 slots, and one GatherElements of
    the slot's candidate. Only the 7 slots reach full resolution. The MatMul rounds the horizontal blend differently from the
    trainer's a + (b − a)·f (in the last bit), so labels can differ from ``quad_restricted_max``
    where two slots tie to within that rounding."""
    padded = g.op("Pad", [scores, g.const("pads", np.array([0, 0, 1, 1, 0, 0, 1, 1], np.int64))], mode="edge")
    axes = g.const("axes", np.array([2, 3], np.int64))
    corners = [g.op("Slice", [padded, g.const(f"start{a}{b}", np.array([a, b], np.int64)),
                              g.const(f"end{a}{b}", np.array([END if a else -1, END if b else -1], np.int64)), axes])
               for a in (0, 1) for b in (0, 1)]  # tl, tr, bl, br: (B, N, h + 1, w + 1)
    total = g.op("Add", [g.op("Add", [corners[0], corners[1]]), g.op("Add", [corners[2], corners[3]])])
    by_mean = f"{g.prefix}/top_by_mean"  # TopK's second output; GraphBuilder.op makes one output
    g.nodes.append(helper.make_node("TopK", [total, g.const("k", np.array([min(QUAD_SLOTS_BY_MEAN, candidates)], np.int64))],
                                    [f"{g.prefix}/top_by_mean_values", by_mean], name=f"{g.prefix}/TopK", axis=1))
    slots = g.op("Concat", [*(g.op("ArgMax", [c], axis=1, keepdims=1) for c in corners), by_mean], axis=1)  # (B, K, h + 1, w + 1)
    values = [g.op("GatherElements", [c, slots], axis=1) for c in corners]
    quads = g.op("Shape", [slots])
    (rows, row_weight), (cols, col_weight) = (_source_quads(g, _dim(g, quads, axis), _dim(g, size, axis - 2)) for axis in (2, 3))
    quad_rows = _dim(g, quads, 2)
    left = g.op("Concat", [values[0], values[2]], axis=2)  # (B, K, 2(h + 1), w + 1): top rows, then bottom rows
    right = g.op("Concat", [values[1], values[3]], axis=2)
    across = g.op("MatMul", [g.op("Concat", [left, right], axis=3), _column_blend(g, cols, col_weight, _dim(g, quads, 3))])
    two = g.const("axis2", np.array([2], np.int64))
    top = g.op("Slice", [across, g.const("zero_row", np.array([0], np.int64)), quad_rows, two])  # (B, K, h + 1, W)
    rise = g.op("Sub", [g.op("Slice", [across, quad_rows, g.const("end_row", np.array([END], np.int64)), two]), top])  # bottom − top
    row_weight = g.op("Unsqueeze", [row_weight, g.const("last", np.array([1], np.int64))])  # (H, 1)
    blended = g.op("Add", [g.op("Gather", [top, rows], axis=2), g.op("Mul", [g.op("Gather", [rise, rows], axis=2), row_weight])])  # (B, K, H, W)
    slot = g.op("ArgMax", [blended], axis=1, keepdims=1)  # (B, 1, H, W)
    best = g.op("GatherElements", [blended, slot], axis=1)
    return _slot_candidates(g, slots, slot, rows, cols), best


def _column_blend(g: GraphBuilder, cols: str, weight: str, quads: str) -> str:
    """(2(w + 1), W) float: the horizontal blend as a matrix, M[q, x] = (1 − f_x)·[q = q_x] and
    M[w + 1 + q, x] = f_x·[q = q_x], so that [left | right] · M = left·(1 − f) + right·f at each
    column. One MatMul instead of a per-column Gather of every slot map: onnxruntime's Gather
    copies one element at a time along the last axis, about 6× slower than this product."""
    index = g.op("Range", [g.const("zero_q", np.array(0, np.int64)), g.op("Squeeze", [quads]), g.const("one_q", np.array(1, np.int64))])
    chosen = g.op("Cast", [g.op("Equal", [g.op("Unsqueeze", [index, g.const("ax1", np.array([1], np.int64))]),
                                          g.op("Unsqueeze", [cols, g.const("ax0", np.array([0], np.int64))])])], to=TensorProto.FLOAT)  # (w + 1, W)
    keep = g.op("Sub", [g.const("one_w", np.array(1.0, np.float32)), weight])
    return g.op("Concat", [g.op("Mul", [chosen, keep]), g.op("Mul", [chosen, weight])], axis=0)


def _slot_candidates(g: GraphBuilder, slots: str, slot: str, rows: str, cols: str) -> str:
    """(B, 1, H, W) int64: slots[b, slot, rows[y], cols[x]], one GatherElements on the flattened
    slots (cheaper than gathering all 7 slot maps to full resolution first)."""
    shape = g.op("Shape", [slots])  # (B, K, h + 1, w + 1)
    quads_w = _dim(g, shape, 3)
    cell_of_pixel = g.op("Add", [g.op("Mul", [g.op("Unsqueeze", [rows, g.const("ax1", np.array([1], np.int64))]), quads_w]), cols])  # (H, W)
    index = g.op("Add", [g.op("Mul", [slot, g.op("Mul", [_dim(g, shape, 2), quads_w])]), cell_of_pixel])  # (B, 1, H, W)
    picked = g.op("GatherElements", _batch_rows(g, shape, slots, index), axis=1)
    return g.op("Reshape", [picked, g.op("Shape", [slot])])


def _dim(g: GraphBuilder, shape: str, axis: int) -> str:
    """(1,) int64: entry ``axis`` of the 1-D ``shape``."""
    return g.op("Slice", [shape, g.const(f"d{axis}", np.array([axis], np.int64)), g.const(f"d{axis + 1}", np.array([axis + 1], np.int64))])


def _source_quads(g: GraphBuilder, quads: str, big: str) -> tuple[str, str]:
    """(big,) int64 quad indices and (big,) float weights of ``source_quads`` (``quads`` = low + 1)."""
    low = g.op("Cast", [g.op("Sub", [quads, g.const("one_i", np.array([1], np.int64))])], to=TensorProto.FLOAT)
    ratio = g.op("Div", [low, g.op("Cast", [big], to=TensorProto.FLOAT)])
    steps = g.op("Range", [g.const("zero_f", np.array(0.0, np.float32)), g.op("Cast", [g.op("Squeeze", [big])], to=TensorProto.FLOAT),
                           g.const("one_f", np.array(1.0, np.float32))])
    half = g.const("half", np.array(0.5, np.float32))
    position = g.op("Add", [g.op("Mul", [g.op("Add", [steps, half]), ratio]), half])
    quad = g.op("Floor", [position])
    return g.op("Cast", [quad], to=TensorProto.INT64), g.op("Sub", [position, quad])


def _at_pixels(g: GraphBuilder, table: str, labels: str, size: str) -> str:
    """(B, 1, H, W) int64: table[b, labels, cell(y, x)] of a (B, N, h, w) int64 table, with cell =
    (⌊y·h/H⌋, ⌊x·w/W⌋) the nearest low-resolution cell (onnx Resize 'asymmetric' + 'floor', torch
    'nearest'); one GatherElements on the flattened table (onnxruntime's Gather copies one element
    at a time and is about 8× slower here)."""
    low = g.op("Shape", [table])  # (B, N, h, w)
    h, w = _dim(g, low, 2), _dim(g, low, 3)
    big_h, big_w = _dim(g, size, 0), _dim(g, size, 1)

    def cells(small: str, big: str) -> str:
        ratio = g.op("Div", [g.op("Cast", [small], to=TensorProto.FLOAT), g.op("Cast", [big], to=TensorProto.FLOAT)])
        steps = g.op("Range", [g.const("zero_f", np.array(0.0, np.float32)), g.op("Cast", [g.op("Squeeze", [big])], to=TensorProto.FLOAT),
                               g.const("one_f", np.array(1.0, np.float32))])
        return g.op("Cast", [g.op("Floor", [g.op("Mul", [steps, ratio])])], to=TensorProto.INT64)

    rows = g.op("Unsqueeze", [g.op("Mul", [cells(h, big_h), w]), g.const("ax1", np.array([1], np.int64))])  # (H, 1)
    cell = g.op("Add", [rows, cells(w, big_w)])  # (H, W): index into the flattened h·w grid
    index = g.op("Add", [g.op("Mul", [labels, g.op("Mul", [h, w])]), cell])  # (B, 1, H, W) into the (N·h·w) table
    picked = g.op("GatherElements", _batch_rows(g, low, table, index), axis=1)  # (B, H·W)
    return g.op("Reshape", [picked, g.op("Shape", [labels])])


def _batch_rows(g: GraphBuilder, shape: str, *tensors: str) -> list[str]:
    """Each of ``tensors`` reshaped to (B, −1), B the first entry of ``shape``."""
    rows = g.op("Concat", [_dim(g, shape, 0), g.const("minus1", np.array([-1], np.int64))], axis=0)
    return [g.op("Reshape", [x, rows]) for x in tensors]


def _hierarchy_nodes(g: GraphBuilder, counts: str, plan: DecodePlan) -> str:
    """(B, N, h, w) int64: per candidate c and cell, node_of[c, K_c] (−1 when K_c = 0), one
    GatherElements of the flattened node_of table at c·(Dmax + 1) + K_c, at the output stride."""
    first = g.const("row_start", (np.arange(plan.num_candidates, dtype=np.int64) * (plan.max_depth + 1)).reshape(1, -1, 1, 1))
    index = g.op("Add", [g.op("Cast", [counts], to=TensorProto.INT64), first])
    shape = g.op("Shape", [counts])
    table = g.const("node_of", plan.node_of.reshape(1, -1))
    batch = g.op("Concat", [_dim(g, shape, 0), g.const("one_i64", np.array([1], np.int64))], axis=0)
    picked = g.op("GatherElements", [g.op("Expand", [table, batch]), *_batch_rows(g, shape, index)], axis=1)
    return g.op("Reshape", [picked, shape])


def _qualifying_counts(g: GraphBuilder, path: str, plan: DecodePlan) -> str:
    """(B, N, h, w) float: per candidate, the number of its path nodes with log-probability ≥ log τ,
    one 1×1 convolution of the 0/1 indicator map with the candidates' ancestor matrix."""
    passed = g.op("Cast", [g.op("GreaterOrEqual", [path, g.const("log_tau", np.array(math.log(plan.threshold), np.float32))])],
                  to=TensorProto.FLOAT)
    return g.op("Conv", [passed, g.const("count", plan.on_path[:, :, None, None])])


def _output_size(g: GraphBuilder, image: str, static_size: tuple[int, int] | None) -> str:
    """(2,) int64 (H, W): the image's height and width (constants for a static export)."""
    if static_size is not None:
        return g.const("hw", np.array(static_size, np.int64))
    return g.op("Slice", [g.op("Shape", [image]), g.const("h1", np.array([1], np.int64)), g.const("h3", np.array([3], np.int64))])
