"""The classifier head and the decision, folded into plain ONNX ops appended to the body's graph.

Hyperbolic head (see ``topics.trainer.poincare`` and ``HyperbolicHead``): with the per-class
constants precomputed in float64, a_k = B_k·r_k (the transported normal), W_k = B_k·â_k +
2c·π_k·p_k, π_k = ⟨p_k, â_k⟩, B_k = 1 − c‖p_k‖², feature scale e, logit scale L and norm limit R
(the ball projection, or a smaller clipping radius), the logits are

    n = ‖f‖, m = min(1, (R/e)/n), z = (√c·e)·n·m, t = tanh(z), c s = t²,
    ζ = (2L‖a‖/√c) · asinh( Conv1x1(f, 2√c·e·W/B) · (m·t/z)/(1 − c s) − (2√c·π/B)·(1 + c s)/(1 − c s) ),

one 1×1 convolution plus elementwise ops: the ball point of e·f is x = e·f·m·t/z, and its per-cell
factors pass the (linear) convolution, so the scales and B live in constants and add no op. The
Euclidean head is one 1×1 convolution with bias. The decision (``decode_plan``) adds the candidate
scores (path sums of the logits built level by level, or under path-product one 1×1 convolution of
log σ(±z) = Min(±z, 0) − log(1 + exp(−|z|)); onnxruntime's Sigmoid underflows to 0, so
Log(Sigmoid) would give −inf), the hierarchy (path products of σ and counts of sure nodes, also
level by level), and the quad-restricted argmax at the input size (``restricted_argmax``, the graph
form of ``topics.trainer.decision.quad_restricted_max``). Only standard-domain ops are used: no
Einsum, no loops over classes.
"""

from __future__ import annotations

import math
from collections.abc import Iterator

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
    """Append the folded Poincaré MLR; returns the logits (B, K, h, w). ``radius`` limits ‖e·f‖.

    The convolution is linear, so the per-cell factor of x/e = f·m·t/z and the per-cell
    1/(1 − c s) move past it, and the per-node 2√c/B into its weights: the argument is
    Conv1x1(f, 2√c·e·W/B)·u − (2√c·π/B)·v with u = m·t/(z·(1 − c s)) and v = (1 + c s)/(1 − c s)
    per cell (B, 1, h, w), three elementwise ops on the (B, K, h, w) maps instead of five."""
    k = hyperbolic_constants(offsets, normals, c)
    sqrt_c, e = math.sqrt(c), float(feature_scale)
    norm = g.op("ReduceL2", [f, g.const("axes", np.array([1], np.int64))], keepdims=1)
    one = g.const("one", np.array(1.0, np.float32))
    safe = g.op("Max", [norm, g.const("eps", np.array(EPS, np.float32))])
    scale = g.op("Min", [g.op("Div", [g.const("radius", np.array(radius / e, np.float32)), safe]), one])
    z = g.op("Mul", [g.op("Mul", [safe, scale]), g.const("sqrt_c", np.array(sqrt_c * e, np.float32))])
    t = g.op("Tanh", [z])
    cs = g.op("Mul", [t, t])
    inverse = g.op("Div", [one, g.op("Sub", [one, cs])])  # 1 / (1 − c s)
    u = g.op("Mul", [g.op("Mul", [scale, g.op("Div", [t, z])]), inverse])
    v = g.op("Mul", [g.op("Add", [cs, one]), inverse])
    per_node = 2.0 * sqrt_c / k["B"]
    y = g.op("Conv", [f, g.const("W", (e * per_node[:, None] * k["W"]).astype(np.float32)[:, :, None, None])])
    argument = g.op("Sub", [g.op("Mul", [y, u]), g.op("Mul", [g.const("pi", _col(per_node * k["pi"])), v])])
    return g.op("Mul", [asinh(g, argument), g.const("scale", _col(2 * float(logit_scale) * k["a_norm"] / sqrt_c))])


ASINH_LIMIT = 1e18
"""x is clamped to ±this before squaring (float32 x² overflows near 1.8e19): asinh(1e18) ≈ 42.1."""

SIGN_FLOOR = 1e-30
"""Added to |x| in sign(x) = x / (|x| + floor): exactly ±1 from |x| ≈ 1e-23 up, and 0 at 0."""


def asinh(g: GraphBuilder, x: str) -> str:
    """asinh(x) = log(a + √(a² + 1)) · x'/(a + 1e-30), x' = clip(x, ±ASINH_LIMIT), a = |x'|, elementwise.

    onnxruntime's Asinh kernel is a scalar loop, about 4.5× slower than these vectorised ops, and
    its Sign about 6× slower than a Div; the head runs this on every node at every cell, so it grows
    with the class count.
    """
    limit = ASINH_LIMIT
    clipped = g.op("Clip", [x, g.const("asinh_low", np.array(-limit, np.float32)), g.const("asinh_high", np.array(limit, np.float32))])
    a = g.op("Abs", [clipped])
    root = g.op("Sqrt", [g.op("Add", [g.op("Mul", [a, a]), g.const("asinh_one", np.array(1.0, np.float32))])])
    sign = g.op("Div", [clipped, g.op("Add", [a, g.const("sign_floor", np.array(SIGN_FLOOR, np.float32))])])
    return g.op("Mul", [g.op("Log", [g.op("Add", [a, root])]), sign])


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
             static_size: tuple[int, int] | None, periodic_stride: int | None = None) -> dict[str, str]:
    """Append the decision: the hierarchy at the output stride (nodes of ``hier``), then the
    restricted upsampling + argmax and the per-pixel outputs (nodes of ``g``); returns the output
    names. ``periodic_stride``: S when the input (static) is exactly S × the score map, else None
    (see ``restricted_argmax``).

    Path sums (the path-sum rule's scores) and path products of σ (the hierarchy) are built one
    tree level at a time (``_Tree``): the logits are gathered once into level order and split by
    depth, and each node's value comes from its parent's by a Gather along the node axis
    (contiguous blocks), so the work grows with the nodes, not with nodes × candidates as 0/1
    convolutions would. Only each quad's 7 slots are upsampled; the hierarchy node of the chosen
    candidate is read from a low-resolution table of every candidate's node at the pixel's nearest
    cell, one GatherElements per pixel.
    """
    tree = _Tree(hier, plan)
    ordered = hier.op("Gather", [logits, tree.order], axis=1)
    if plan.rule is DecisionRule.PATH_SUM:
        sums = tree.down(ordered, lambda own, parent: hier.op("Add", [own, parent]))
        scores = hier.op("Gather", [sums, tree.candidates], axis=1, output=SCORES)
    else:
        both = hier.op("Concat", list(log_sigmoids(hier, logits)), axis=1)
        scores = hier.op("Conv", [both, hier.const("decode", plan.decode[:, :, None, None])], output=SCORES)
    nodes = _hierarchy_nodes(hier, ordered, plan, tree)
    size = _output_size(g, image, static_size)
    labels, best = restricted_argmax(g, scores, size, plan.num_candidates, labels="labels", stride=periodic_stride)  # (B, H, W) each
    return {
        "labels": labels,
        "confidence": g.op("Sigmoid" if plan.rule is DecisionRule.PATH_SUM else "Exp", [best], output="confidence"),
        "hierarchy": _at_pixels(g, nodes, labels, size, output="hierarchy"),
        "scores": scores,
    }


class _Tree:
    """The step's tree as graph constants, for values in level order (``DecodePlan.levels``: the
    depth-1 nodes, then the depth-2 nodes, …) along axis 1 of (B, C, h, w) maps."""

    def __init__(self, g: GraphBuilder, plan: DecodePlan) -> None:
        self.g = g
        self.sizes = [len(nodes) for nodes, _ in plan.levels]
        self.parents = [g.const(f"parents{d}", parents) for d, (_, parents) in enumerate(plan.levels[1:], 2)]
        self.candidates = g.const("candidate_positions", plan.candidate_positions)
        self.order = g.const("level_order", np.concatenate([nodes for nodes, _ in plan.levels]))  # node indices, level by level

    def down(self, values: str, combine) -> str:
        """Each level's values combined with its parents' results, top down: at depth 1 the values,
        below ``combine(own, parent's result)`` (a Gather of the level above along the node axis)."""
        if len(self.sizes) == 1:
            return values
        levels = [f"{self.g.prefix}/level_{len(self.g.nodes)}_{d}" for d in range(len(self.sizes))]
        self.g.nodes.append(helper.make_node("Split", [values, self.g.const("level_sizes", np.array(self.sizes, np.int64))], levels,
                                             name=f"{self.g.prefix}/Split_{len(self.g.nodes)}", axis=1))
        done = [levels[0]]
        for own, parents in zip(levels[1:], self.parents):
            done.append(combine(own, self.g.op("Gather", [done[-1], parents], axis=1)))
        return self.g.op("Concat", done, axis=1)


def _hierarchy_nodes(g: GraphBuilder, ordered: str, plan: DecodePlan, tree: _Tree) -> str:
    """(B, N, h, w) int64: per candidate c and cell, node_of[c, K_c] (−1 when K_c = 0), K_c the
    number of nodes of c's path whose path product of σ is ≥ τ, from the logits in level order.
    The products Π σ(z) and then the counts are built level by level (Sigmoid is one vectorised op
    where log σ needs a scalar Log); the node is one GatherElements of the flattened node_of table
    at c·(Dmax + 1) + K_c. Products never grow with depth (σ ≤ 1, and a float32 product by σ ≤ 1
    never rounds up), so the K_c sure nodes are the first ones of the path."""
    products = tree.down(g.op("Sigmoid", [ordered]), lambda own, parent: g.op("Mul", [own, parent]))
    sure = g.op("Cast", [g.op("GreaterOrEqual", [products, g.const("tau", np.array(plan.threshold, np.float32))])], to=TensorProto.FLOAT)
    counts = g.op("Gather", [tree.down(sure, lambda own, parent: g.op("Add", [own, parent])), tree.candidates], axis=1)
    first = g.const("row_start", (np.arange(plan.num_candidates, dtype=np.int64) * (plan.max_depth + 1)).reshape(1, -1, 1, 1))
    index = g.op("Add", [g.op("Cast", [counts], to=TensorProto.INT64), first])
    shape = g.op("Shape", [counts])
    table = g.const("node_of", plan.node_of.reshape(1, -1))
    batch = g.op("Concat", [_dim(g, shape, 0), g.const("one_i64", np.array([1], np.int64))], axis=0)
    picked = g.op("GatherElements", [g.op("Expand", [table, batch]), *_batch_rows(g, shape, index)], axis=1)
    return g.op("Reshape", [picked, shape])


def restricted_argmax(g: GraphBuilder, scores: str, size: str, candidates: int, labels: str | None = None,
                      stride: int | None = None) -> tuple[str, str]:
    """(B, N, h, w) scores, ``size`` = (H, W) int64 -> (label (B, H, W) int64, named ``labels``, and
    its bilinear score (B, H, W)): ``quad_restricted_max`` in standard ops.

    At the output stride, ``quad_slots`` gives each quad's 7 slots (its pooled means round otherwise
    than the trainer's corner sums, so the top 3 can differ where two candidates tie); only those
    reach full resolution, by ``_general_blend``, or by ``_periodic_blend`` when ``stride`` is given: for a
    static export whose input is exactly stride × its score map (the caller knows both sizes; a
    dynamic graph cannot choose per run without an If, whose subgraph onnxruntime runs about 1 ms
    slower than the same nodes inline at 256×512)."""
    padded, _, slots = quad_slots(g, scores, candidates)
    if stride is None:
        return _general_blend(g, padded, slots, size, labels)
    return _periodic_blend(g, padded, slots, size, stride, labels)


def _periodic_blend(g: GraphBuilder, padded: str, slots: str, size: str, stride: int, labels: str | None = None) -> tuple[str, str]:
    """``restricted_argmax`` when H = S·h and W = S·w (S = ``stride``, even): with those sizes
    ``source_quads`` gives pixel y the quad row q = ⌊(y + S/2)/S⌋ and the weight f_t = (t + 0.5)/S,
    t = (y + S/2) mod S (exact in float32), and the same along x. So on a grid of (h + 1)·S ×
    (w + 1)·S pixels, quad (q, r) covering the S × S block at (q·S, r·S), the blends are broadcasts:
    per slot, each quad's [left, right] pair times the (2, S) weights (one small MatMul) gives its
    S columns, and top + (bottom − top)·f the S rows. ArgMax over the slots, then the crop by S/2 on
    each side gives the (H, W) maps; the label is one GatherElements of the slot's candidate. No
    per-pixel Gather and no (2(w + 1), W) blend matrix; the MatMul rounds a·(1 − f) + b·f, so
    labels can differ from the trainer's where two candidates tie to within that rounding."""
    half = stride // 2
    weights = ((np.arange(stride) + 0.5) / stride).astype(np.float32)
    last = g.const("last", np.array([-1], np.int64))
    axes = g.const("axes", np.array([2, 3], np.int64))
    values = _corner_values(g, padded, slots)  # tl, tr, bl, br: (B, K, h + 1, w + 1) each
    columns = g.const("column_weights", np.stack([1.0 - weights, weights]))  # (2, S)
    row_of_pixels = g.const("row_of_pixels", np.array([0, 0, 0, 1, -1], np.int64))  # (B, K, h + 1, 1, (w + 1)·S)

    def across(left: str, right: str) -> str:
        pair = g.op("Concat", [g.op("Unsqueeze", [left, last]), g.op("Unsqueeze", [right, last])], axis=-1)  # (B, K, h + 1, w + 1, 2)
        return g.op("Reshape", [g.op("MatMul", [pair, columns]), row_of_pixels])

    top, bottom = across(values[0], values[1]), across(values[2], values[3])
    rise = g.op("Sub", [bottom, top])
    blended = g.op("Add", [top, g.op("Mul", [rise, g.const("row_weights", weights.reshape(stride, 1))])])  # (B, K, h + 1, S, (w + 1)·S)
    pixels_wide = g.op("Slice", [g.op("Shape", [top]), g.const("d4", np.array([4], np.int64)), g.const("d5", np.array([5], np.int64))])
    grid = g.op("Concat", [g.const("grid_head", np.array([0, 0, -1], np.int64)), pixels_wide], axis=0)
    blended = g.op("Reshape", [blended, grid])  # (B, K, (h + 1)·S, (w + 1)·S)
    slot = g.op("ArgMax", [blended], axis=1, keepdims=1)  # (B, 1, (h + 1)·S, (w + 1)·S)
    best = g.op("GatherElements", [blended, slot], axis=1)
    start = g.const("crop_start", np.array([half, half], np.int64))
    end = g.op("Add", [size, start])
    slot, best = (g.op("Slice", [x, start, end, axes]) for x in (slot, best))  # (B, 1, H, W)
    zero, unit = g.const("zero_q", np.array(0, np.int64)), g.const("one_q", np.array(1, np.int64))
    shift, period = g.const("half_stride", np.array(half, np.int64)), g.const("stride_q", np.array(stride, np.int64))
    rows, cols = (g.op("Div", [g.op("Add", [g.op("Range", [zero, g.op("Squeeze", [_dim(g, size, axis)]), unit]), shift]), period])
                  for axis in (0, 1))  # (H,) and (W,): each pixel's quad row and column
    shape = g.op("Shape", [slots])  # (B, K, h + 1, w + 1)
    plane = g.op("Concat", [_dim(g, shape, 0), _dim(g, size, 0), _dim(g, size, 1)], axis=0)  # (B, H, W)
    label = _slot_candidates(g, slots, slot, rows, cols, plane, labels)
    return label, g.op("Reshape", [best, plane])


def _general_blend(g: GraphBuilder, padded: str, slots: str, size: str, labels: str | None = None) -> tuple[str, str]:
    """``restricted_argmax`` at any sizes, from the edge-padded scores and the quads' slots: two
    GatherElements on the flattened padded scores read the slots' 4 corner scores as [tl | tr] and
    [bl | br]. Then the horizontal blend at (h + 1, W) of each as one MatMul (``_column_blend``),
    the vertical difference at the quads' rows, a row Gather and the vertical blend at (H, W),
    ArgMax over the 7 slots, and one GatherElements of the slot's candidate. The MatMul rounds
    otherwise than the trainer's a + (b − a)·f (in the last bit), so labels can differ from
    ``quad_restricted_max`` where two candidates tie to within that rounding."""
    quads = g.op("Shape", [slots])
    (rows, row_weight), (cols, col_weight) = (_source_quads(g, _dim(g, quads, axis), _dim(g, size, axis - 2)) for axis in (2, 3))
    quad_rows = _dim(g, quads, 2)
    blend = _column_blend(g, cols, col_weight, _dim(g, quads, 3))
    pairs = g.op("Concat", [g.const("minus1", np.array([-1], np.int64)), g.op("Mul", [_dim(g, quads, 3), g.const("two_i", np.array([2], np.int64))])], axis=0)
    rows_at_w = g.op("Concat", [_dim(g, quads, 0), _dim(g, quads, 1), quad_rows, _dim(g, size, 1)], axis=0)  # (B, K, h + 1, W)
    top, bottom = (g.op("Reshape", [g.op("MatMul", [g.op("Reshape", [pair, pairs]), blend]), rows_at_w])  # one (B·K·(h + 1), W) product each
                   for pair in _corner_pairs(g, padded, slots, quads))
    rise = g.op("Sub", [bottom, top])
    row_weight = g.op("Unsqueeze", [row_weight, g.const("last", np.array([1], np.int64))])  # (H, 1)
    blended = g.op("Add", [g.op("Gather", [top, rows], axis=2), g.op("Mul", [g.op("Gather", [rise, rows], axis=2), row_weight])])  # (B, K, H, W)
    slot = g.op("ArgMax", [blended], axis=1, keepdims=1)  # (B, 1, H, W)
    plane = g.op("Concat", [_dim(g, quads, 0), _dim(g, size, 0), _dim(g, size, 1)], axis=0)  # (B, H, W)
    best = g.op("Reshape", [g.op("GatherElements", [blended, slot], axis=1), plane])  # cheaper than ReduceMax over the slots
    return _slot_candidates(g, slots, slot, rows, cols, plane, labels), best


def _corner_values(g: GraphBuilder, padded: str, slots: str) -> list[str]:
    """The slots' scores at their quad's tl, tr, bl, br cell (B, K, h + 1, w + 1) each: one
    GatherElements of the slots on each corner view of the padded scores."""
    return [g.op("GatherElements", [corner, slots], axis=1) for corner in _corners(g, padded)]


def quad_slots(g: GraphBuilder, scores: str, candidates: int) -> tuple[str, list[str], str]:
    """(B, N, h, w) scores -> (the edge-padded scores (B, N, h + 2, w + 2), the best candidate of each
    quad's tl, tr, bl, br cell (4 × (B, 1, h + 1, w + 1) int64), the quads' 7 slots (B, K, h + 1, w + 1):
    those 4 and the 3 best by the quad mean)."""
    edge = g.const("pads", np.array([0, 0, 1, 1, 0, 0, 1, 1], np.int64))
    padded = g.op("Pad", [scores, edge], mode="edge")  # (B, N, h + 2, w + 2)
    mean = g.op("AveragePool", [padded], kernel_shape=[2, 2], strides=[1, 1])  # (B, N, h + 1, w + 1): the quads' means
    top_indices = f"{g.prefix}/top_by_mean"  # TopK's second output; GraphBuilder.op makes one output
    # along the last, contiguous axis: onnxruntime's TopK across the channel axis is about 2× slower than Transpose + TopK
    g.nodes.append(helper.make_node("TopK", [g.op("Transpose", [mean], perm=[0, 2, 3, 1]),
                                             g.const("k", np.array([min(QUAD_SLOTS_BY_MEAN, candidates)], np.int64))],
                                    [f"{g.prefix}/top_by_mean_values", top_indices], name=f"{g.prefix}/TopK", axis=3))
    by_mean = g.op("Transpose", [top_indices], perm=[0, 3, 1, 2])  # (B, 3, h + 1, w + 1)
    cell_best = g.op("Pad", [g.op("ArgMax", [scores], axis=1, keepdims=1), edge], mode="edge")  # (B, 1, h + 2, w + 2)
    corners = list(_corners(g, cell_best))  # tl, tr, bl, br: (B, 1, h + 1, w + 1)
    slots = g.op("Concat", [*corners, by_mean], axis=1)  # (B, K, h + 1, w + 1)
    return padded, corners, slots


def _corners(g: GraphBuilder, padded: str) -> Iterator[str]:
    """The tl, tr, bl, br views (B, C, h + 1, w + 1) of an edge-padded (B, C, h + 2, w + 2) map: the
    4 cells of each quad, as Slices (each appended when the caller takes it)."""
    axes = g.const("axes", np.array([2, 3], np.int64))
    for a in (0, 1):
        for b in (0, 1):
            yield g.op("Slice", [padded, g.const(f"start{a}{b}", np.array([a, b], np.int64)),
                                 g.const(f"end{a}{b}", np.array([END if a else -1, END if b else -1], np.int64)), axes])


def _corner_pairs(g: GraphBuilder, padded: str, slots: str, quads: str) -> tuple[str, str]:
    """The slots' scores at their quad's corners, [tl | tr] and [bl | br], each (B, K, h + 1, 2(w + 1)):
    block b of row a holds padded[slots[k, i, j], i + a, j + b]; one GatherElements each on the
    flattened (B, N·(h + 2)·(w + 2)) padded scores."""
    one = g.const("one_i", np.array([1], np.int64))
    zero, unit = g.const("zero_q", np.array(0, np.int64)), g.const("one_q", np.array(1, np.int64))
    padded_w = g.op("Add", [_dim(g, quads, 3), one])  # w + 2
    columns, rows = (g.op("Range", [zero, g.op("Squeeze", [_dim(g, quads, axis)]), unit]) for axis in (3, 2))
    cell = g.op("Add", [g.op("Unsqueeze", [g.op("Mul", [rows, padded_w]), g.const("ax1", np.array([1], np.int64))]),
                        g.op("Concat", [columns, g.op("Add", [columns, one])], axis=0)])  # (h + 1, 2(w + 1)): the top corners' cells
    first = g.op("Mul", [slots, g.op("Mul", [g.op("Add", [_dim(g, quads, 2), one]), padded_w])])  # each slot's plane in the flattened scores
    top = g.op("Add", [g.op("Concat", [first, first], axis=3), cell])
    bottom = g.op("Add", [top, padded_w])  # one row down
    flat = _batch_rows(g, quads, padded, top, bottom)
    shape = g.op("Shape", [top])
    return tuple(g.op("Reshape", [g.op("GatherElements", [flat[0], index], axis=1), shape]) for index in flat[1:])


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


def _slot_candidates(g: GraphBuilder, slots: str, slot: str, rows: str, cols: str, plane: str, output: str | None = None) -> str:
    """(B, H, W) int64 (``plane``): slots[b, slot, rows[y], cols[x]] for the (B, 1, H, W) ``slot``,
    one GatherElements on the flattened slots (cheaper than gathering all 7 slot maps to full
    resolution first)."""
    shape = g.op("Shape", [slots])  # (B, K, h + 1, w + 1)
    quads_w = _dim(g, shape, 3)
    cell_of_pixel = g.op("Add", [g.op("Mul", [g.op("Unsqueeze", [rows, g.const("ax1", np.array([1], np.int64))]), quads_w]), cols])  # (H, W)
    index = g.op("Add", [g.op("Mul", [slot, g.op("Mul", [_dim(g, shape, 2), quads_w])]), cell_of_pixel])  # (B, 1, H, W)
    picked = g.op("GatherElements", _batch_rows(g, shape, slots, index), axis=1)
    return g.op("Reshape", [picked, plane], output=output)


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


def _at_pixels(g: GraphBuilder, table: str, labels: str, size: str, output: str | None = None) -> str:
    """(B, H, W) int64: table[b, labels, cell(y, x)] of a (B, N, h, w) int64 table, with cell =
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
    index = g.op("Add", [g.op("Mul", [labels, g.op("Mul", [h, w])]), cell])  # (B, H, W) into the (N·h·w) table
    picked = g.op("GatherElements", _batch_rows(g, low, table, index), axis=1)  # (B, H·W)
    return g.op("Reshape", [picked, g.op("Shape", [labels])], output=output)


def _batch_rows(g: GraphBuilder, shape: str, *tensors: str) -> list[str]:
    """Each of ``tensors`` reshaped to (B, −1), B the first entry of ``shape``."""
    rows = g.op("Concat", [_dim(g, shape, 0), g.const("minus1", np.array([-1], np.int64))], axis=0)
    return [g.op("Reshape", [x, rows]) for x in tensors]


def _output_size(g: GraphBuilder, image: str, static_size: tuple[int, int] | None) -> str:
    """(2,) int64 (H, W): the image's height and width (constants for a static export)."""
    if static_size is not None:
        return g.const("hw", np.array(static_size, np.int64))
    return g.op("Slice", [g.op("Shape", [image]), g.const("h1", np.array([1], np.int64)), g.const("h3", np.array([3], np.int64))])
