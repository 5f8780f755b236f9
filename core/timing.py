"""Interleaved latency measurement shared by the exporter's INT8 report and the benchmarks."""

from __future__ import annotations

import time
from collections.abc import Callable

SETTLE_SECONDS = 0.05
"""Pause before each timed block: onnxruntime's worker threads spin for a while after a run, and
on 2 cores they slow whichever variant runs next (measured: FP32 28.1 -> 24.1 ms, INT8 20.0 ->
16.1 ms when two sessions alternate)."""


def interleaved_times(calls: dict[str, Callable[[], object]], rounds: int, runs: int,
                      warmup: int = 2) -> dict[str, list[float]]:
    """Milliseconds per call, one value per round: every variant runs ``warmup`` times, then the
    variants take turns, ``runs`` calls per turn, for ``rounds`` rounds."""
    for call in calls.values():
        for _ in range(warmup):
            call()
    times: dict[str, list[float]] = {name: [] for name in calls}
    for _ in range(rounds):
        for name, call in calls.items():
            time.sleep(SETTLE_SECONDS)
            start = time.perf_counter()
            for _ in range(runs):
                call()
            times[name].append((time.perf_counter() - start) / runs * 1000)
    return times
