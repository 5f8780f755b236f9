"""onnxruntime sessions on the CPU with the settings every part of topics uses.

``threads`` intra-op threads, one inter-op thread, sequential execution, warnings and info
silenced (log severity 3: errors only) and the default graph optimisation (all levels); optionally
profiling to ``profile_prefix``*.json.
"""

from __future__ import annotations

from pathlib import Path

import onnxruntime as ort


def session_options(threads: int, profile_prefix: str | None = None) -> ort.SessionOptions:
    """The options of a topics session (see the module docstring)."""
    options = ort.SessionOptions()
    options.intra_op_num_threads = threads
    options.inter_op_num_threads = 1
    options.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
    options.log_severity_level = 3
    if profile_prefix:
        options.enable_profiling = True
        options.profile_file_prefix = profile_prefix
    return options


def cpu_session(model: str | Path | bytes, threads: int, profile_prefix: str | None = None) -> ort.InferenceSession:
    """A CPU-only session of ``model`` (a file path or a serialised ModelProto) with ``session_options``."""
    source = str(model) if isinstance(model, Path) else model
    return ort.InferenceSession(source, session_options(threads, profile_prefix), providers=["CPUExecutionProvider"])
