"""The readable table of ``topics-bench``."""

from __future__ import annotations

from topics.runtime.profile import STAGE_LABELS


def format_bench(report: dict) -> str:
    steady = report["steady_ms"]
    batch, height, width, _ = report["input"]
    lines = [
        f"{report['model']}: input {batch}x{height}x{width}, {report['threads']} threads, {report['classes']} classes, {report['nodes']} nodes",
        f"  session creation   {report['session_ms']:9.1f} ms",
        f"  first run          {report['first_run_ms']:9.1f} ms",
        f"  steady state       p50 {steady['p50']:.1f} ms   p90 {steady['p90']:.1f} ms   p99 {steady['p99']:.1f} ms   ({steady['count']} runs)",
        f"  throughput         {report['throughput_images_per_s']:9.1f} images/s",
    ]
    profile = report.get("profile")
    if profile:
        total = max(profile["kernel_ms"], 1e-9)
        lines.append(f"  profile (mean kernel time per run over {profile['profiled_runs']} runs, {total:.1f} ms):")
        for stage, ms in profile["per_stage_ms"].items():
            lines.append(f"    {STAGE_LABELS.get(stage, stage):28s}{ms:8.2f} ms {100 * ms / total:6.1f} %")
        lines.append("  per op type:")
        for op, ms in list(profile["per_op_type_ms"].items())[:10]:
            lines.append(f"    {op:28s}{ms:8.2f} ms {100 * ms / total:6.1f} %")
    return "\n".join(lines)


def format_comparison(reports: list[dict]) -> str:
    """One row per model: size, memory, latency and, where measured, mIoU."""
    scored = any("metrics" in r for r in reports)
    width = max(len(r["model"]) for r in reports) + 2
    header = f"{'model':<{width}}{'MB':>7}{'mem MB':>8}{'p50 ms':>8}{'p90 ms':>8}{'img/s':>8}"
    header += f"{'mIoU all':>10}{'base':>8}{'novel':>8}" if scored else ""
    rows = [header]
    for r in reports:
        row = (f"{r['model']:<{width}}{r['size_mb']:7.1f}{r['memory_mb']:8.0f}{r['steady_ms']['p50']:8.1f}{r['steady_ms']['p90']:8.1f}"
               f"{r['throughput_images_per_s']:8.1f}")
        if scored:
            m = r.get("metrics", {})
            row += "".join(f"{_fmt(m.get(key)):>{w}}" for key, w in (("miou_all", 10), ("miou_base", 8), ("miou_novel", 8)))
        rows.append(row)
    return "\n".join(rows)


def _fmt(value) -> str:
    return "-" if value is None else f"{value:.2f}"
