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
