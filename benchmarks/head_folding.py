"""Benchmark: the folded hyperbolic head against a per-class Möbius-addition head.

Both compute the Poincaré MLR logits of a (1, 64, 32, 64) embedding (the 256x512 output stride)
for K classes in PyTorch eager, float32, 2 threads: the folded head is one 1x1 convolution plus
elementwise terms (``poincare.mlr_logits``); the per-class heads build w_k = (−p_k) ⊕ x with the
literal Möbius addition, either class by class in a loop or for all classes at once as one
broadcast (B, K, D, H, W) tensor, as naive implementations do. Time: interleaved rounds,
medians. Peak memory: the growth of the maximum resident set of a fresh process running one
variant (over a process that only builds its inputs). Target: >= 20x faster at about 36 nodes.

    .venv/bin/python benchmarks/head_folding.py --json runs/bench/head_folding.json --plot runs/bench/head_folding.png
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import subprocess
import sys
import time
from pathlib import Path

import torch

from topics.trainer import poincare

SIZES = (8, 20, 36, 70, 150)
DIM, HEIGHT, WIDTH, CURVATURE = 64, 32, 64, 2.0


def inputs(classes: int):
    g = torch.Generator().manual_seed(classes)
    f = poincare.clip_features(torch.randn(1, DIM, HEIGHT, WIDTH, generator=g), 1.0)
    p = poincare.project(torch.randn(classes, DIM, generator=g) * 0.05, c=CURVATURE)
    a = torch.randn(classes, DIM, generator=g)
    return f, p, a


def folded(f, p, a):
    return poincare.mlr_logits(f, p, a, c=CURVATURE)


def broadcast(f, p, a):
    """The literal formula for all classes at once: w = (−p) ⊕ x built as a (B, K, D, H, W) tensor."""
    x = poincare.expmap0(f, c=CURVATURE, dim=1)[:, None]  # (B, 1, D, H, W)
    w = poincare.mobius_add(-p[None, :, :, None, None], x, c=CURVATURE, dim=2)
    a_norm = a.norm(dim=1)
    wa = (w * (a / a_norm[:, None])[None, :, :, None, None]).sum(dim=2)
    ww = (w * w).sum(dim=2)
    sqrt_c = math.sqrt(CURVATURE)
    return 2 * a_norm[None, :, None, None] / sqrt_c * torch.asinh(2 * sqrt_c * wa / (1 - CURVATURE * ww))


def per_class(f, p, a):
    """ζ_k = 2‖a_k‖/√c · asinh(2√c⟨w_k, â_k⟩ / (1 − c‖w_k‖²)), w_k = (−p_k) ⊕ expmap0(f), class by class."""
    x = poincare.expmap0(f, c=CURVATURE, dim=1)
    sqrt_c = math.sqrt(CURVATURE)
    out = []
    for k in range(p.shape[0]):
        w = poincare.mobius_add(-p[k][None, :, None, None], x, c=CURVATURE, dim=1)
        a_norm = a[k].norm()
        wa = (w * (a[k] / a_norm)[None, :, None, None]).sum(dim=1)
        ww = (w * w).sum(dim=1)
        out.append(2 * a_norm / sqrt_c * torch.asinh(2 * sqrt_c * wa / (1 - CURVATURE * ww)))
    return torch.stack(out, dim=1)


def _status_kb(field: str) -> int:
    line = next(l for l in Path("/proc/self/status").read_text().splitlines() if l.startswith(field + ":"))
    return int(line.split()[1])


def peak_memory_mb(variant: str, classes: int) -> float:
    """Peak resident memory (MB) a fresh process adds while running ``variant`` once: the kernel's
    peak-RSS counter is reset after the inputs are built (``/proc/self/clear_refs``)."""
    code = (
        "import sys, torch\n"
        f"sys.path.insert(0, {str(Path(__file__).parent)!r})\n"
        "import head_folding as h\n"
        "torch.set_num_threads(2)\n"
        f"f, p, a = h.inputs({classes})\n"
        "open('/proc/self/clear_refs', 'w').write('5')\n"
        "base = h._status_kb('VmRSS')\n"
        "with torch.inference_mode():\n"
        f"    out = h.{variant}(f, p, a)\n"
        "print((h._status_kb('VmHWM') - base) / 1024)\n"
    )
    return float(subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True).stdout.strip())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--json", type=Path)
    parser.add_argument("--plot", type=Path)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    rows = {}
    with torch.inference_mode():
        for classes in SIZES:
            f, p, a = inputs(classes)
            torch.testing.assert_close(folded(f, p, a), per_class(f, p, a), atol=1e-3, rtol=1e-3)
            torch.testing.assert_close(folded(f, p, a), broadcast(f, p, a), atol=1e-3, rtol=1e-3)
            times = {"folded": [], "per_class": [], "broadcast": []}
            for variant in times:
                globals()[variant](f, p, a)
            # No settle pause (unlike topics.timing): a pause lets torch's threads sleep and the
            # wake-up then dominates a 1 ms kernel (measured: folded head 1.25 -> 2.15 ms at 36 classes).
            for _ in range(args.rounds):
                for variant in times:
                    start = time.perf_counter()
                    for _ in range(args.runs):
                        globals()[variant](f, p, a)
                    times[variant].append((time.perf_counter() - start) / args.runs * 1000)
            med = {v: statistics.median(t) for v, t in times.items()}
            rows[classes] = {f"{v}_ms": med[v] for v in med} | {f"{v}_peak_mb": peak_memory_mb(v, classes) for v in med}
            rows[classes] |= {"speedup_vs_loop": med["per_class"] / med["folded"], "speedup_vs_broadcast": med["broadcast"] / med["folded"]}
    print(f"{'classes':>8}{'folded ms':>11}{'loop ms':>9}{'bcast ms':>10}{'x loop':>8}{'x bcast':>9}{'folded MB':>11}{'loop MB':>9}{'bcast MB':>10}")
    for classes, r in rows.items():
        print(f"{classes:>8}{r['folded_ms']:>11.2f}{r['per_class_ms']:>9.2f}{r['broadcast_ms']:>10.2f}{r['speedup_vs_loop']:>8.1f}"
              f"{r['speedup_vs_broadcast']:>9.1f}{r['folded_peak_mb']:>11.1f}{r['per_class_peak_mb']:>9.1f}{r['broadcast_peak_mb']:>10.1f}")
    print("target: >= 20x at about 36 nodes")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"threads": args.threads, "embedding": [1, DIM, HEIGHT, WIDTH], "rows": rows}, indent=1))
    if args.plot:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(6.4, 3.6))
        ax.plot(list(rows), [r["folded_ms"] for r in rows.values()], marker="o", label="folded (one 1x1 conv)")
        ax.plot(list(rows), [r["per_class_ms"] for r in rows.values()], marker="o", label="Möbius addition, class by class")
        ax.plot(list(rows), [r["broadcast_ms"] for r in rows.values()], marker="o", label="Möbius addition, all classes broadcast")
        ax.set_xlabel("classes (taxonomy nodes)")
        ax.set_ylabel("median time (ms)")
        ax.set_yscale("log")
        ax.set_title("hyperbolic head on a 32x64 embedding, PyTorch CPU")
        ax.legend()
        fig.tight_layout()
        fig.savefig(args.plot, dpi=110)


if __name__ == "__main__":
    main()
