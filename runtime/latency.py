"""Latency statistics: percentiles of a list of milliseconds."""

from __future__ import annotations

import numpy as np


def latency_summary(milliseconds: list[float]) -> dict[str, float | int]:
    """count, mean, p50, p90, p99, min and max (empty input: count 0 only)."""
    if not milliseconds:
        return {"count": 0}
    values = np.asarray(milliseconds, dtype=np.float64)
    return {
        "count": int(values.size),
        "mean": float(values.mean()),
        "p50": float(np.percentile(values, 50)),
        "p90": float(np.percentile(values, 90)),
        "p99": float(np.percentile(values, 99)),
        "min": float(values.min()),
        "max": float(values.max()),
    }
