"""``benchmark_model``: how fast an exported model runs, measured the way latency should be.

Session creation and the first run are timed apart from the steady state; after ``warmup`` untimed
runs, ``runs`` timed runs give p50/p90/p99 and throughput. Each report also gives the model's
size on disk and the resident memory its session and runs added to the process. A second session with onnxruntime's
profiler gives kernel time per op type and per stage (profiling slows a run down, so its timings
are reported separately from the steady state).
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

import numpy as np

from topics.runtime.latency import latency_summary
from topics.runtime.model import SegmentationModel
from topics.runtime.profile import parse_profile


def benchmark_model(path: Path, threads: int = 2, runs: int = 20, warmup: int = 3, size: tuple[int, int] | None = None,
                    batch: int = 1, profile_runs: int = 5) -> dict:
    """Timing report of ``path`` on random uint8 images of ``size`` (default: static size or 256x512)."""
    resident_before = resident_mb()
    start = time.perf_counter()
    model = SegmentationModel(path, threads)
    session_ms = (time.perf_counter() - start) * 1000
    height, width = size or model.static_size or (256, 512)
    if model.static_size:
        height, width = model.static_size
    images = np.random.default_rng(0).integers(0, 256, (batch, height, width, 3), dtype=np.uint8)
    first_ms = model.run(images)[3] * 1000
    for _ in range(warmup):
        model.run(images)
    steady = [model.run(images)[3] * 1000 for _ in range(runs)]
    stats = latency_summary(steady)
    report = {
        "model": str(path), "threads": threads, "input": [batch, height, width, 3], "runs": runs, "warmup": warmup,
        "session_ms": session_ms, "first_run_ms": first_ms, "steady_ms": stats,
        "throughput_images_per_s": batch * 1000.0 / stats["p50"], "load_average": list(os.getloadavg()),
        "classes": len(model.metadata.classes), "nodes": len(model.metadata.nodes),
        "size_mb": path.stat().st_size / 2**20, "memory_mb": resident_mb() - resident_before,
    }
    if profile_runs:
        report["profile"] = _profile(path, threads, images, profile_runs)
    return report


def resident_mb(field: str = "VmRSS") -> float:
    """This process's resident memory in MiB from /proc/self/status (``VmHWM``: its peak, which
    starts afresh at exec); 0 where unavailable."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith(field + ":"):
                return int(line.split()[1]) / 1024
    except OSError:
        pass
    return 0.0


def environment() -> dict:
    """What a latency figure depends on: onnxruntime, the CPU, its cores, the load."""
    import platform

    import onnxruntime

    from topics.threads import physical_cores

    cpu = platform.processor() or "unknown"
    try:
        cpu = next(line.split(":", 1)[1].strip() for line in Path("/proc/cpuinfo").read_text().splitlines() if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    return {"onnxruntime": onnxruntime.__version__, "cpu": cpu, "physical_cores": physical_cores(),
            "python": platform.python_version(), "load_average": list(os.getloadavg())}


def _profile(path: Path, threads: int, images: np.ndarray, runs: int) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        model = SegmentationModel(path, threads, profile_prefix=str(Path(tmp) / "profile"))
        for _ in range(runs + 1):  # the first run is a warm-up, left out by parse_profile
            model.run(images)
        return parse_profile(model.session.end_profiling(), skip_runs=1)
