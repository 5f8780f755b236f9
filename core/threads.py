"""Thread counts: ``--threads 0`` means every physical core (hyper-threads share a core's units)."""

from __future__ import annotations

import os
from pathlib import Path

from topics.errors import ConfigError


def physical_cores() -> int:
    """Physical cores this process may use: distinct (package, core) pairs in /proc/cpuinfo among
    the allowed CPUs; the allowed CPU count where that file is unavailable."""
    allowed = os.sched_getaffinity(0) if hasattr(os, "sched_getaffinity") else set(range(os.cpu_count() or 1))
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        return max(1, len(allowed))
    cores, processor, package = set(), None, "0"
    for line in text.splitlines() + [""]:
        key, _, value = (part.strip() for part in line.partition(":"))
        if key == "processor":
            processor = int(value)
        elif key == "physical id":
            package = value
        elif key == "core id" and processor in allowed:
            cores.add((package, value))
    return max(1, len(cores) or len(allowed))


def resolve_threads(threads: int, option: str = "--threads") -> int:
    """``threads`` itself, or every physical core for 0; negative counts are a ``ConfigError``."""
    if threads < 0:
        raise ConfigError(f"{option} must be >= 0 (0: all physical cores), got {threads}")
    return threads or physical_cores()
