"""Reading onnxruntime's profile (Chrome trace JSON): kernel time per op type and per stage.

Stages come from the exported node names: ``preprocess/``, ``backbone/``, ``decoder/``,
``head/`` (hyperbolic head), ``hierarchy/`` (candidate scores and hierarchy nodes) and ``output/`` (the restricted
upsampling + argmax and the per-pixel maps). Nodes onnxruntime creates by fusing keep one original name;
anything unnamed counts as ``other``.
"""

from __future__ import annotations

import json
from collections import defaultdict
from pathlib import Path

STAGES = ("preprocess", "backbone", "decoder", "head", "hierarchy", "output")
STAGE_LABELS = {
    "preprocess": "preprocessing",
    "backbone": "backbone",
    "decoder": "decoder (ASPP + embedding)",
    "head": "hyperbolic head",
    "hierarchy": "hierarchy",
    "output": "upsample + argmax",
}


def stage_of(node_name: str) -> str:
    prefix = node_name.split("/", 1)[0]
    return prefix if prefix in STAGES else "other"


def node_kernel_ms(path: str | Path, skip_runs: int = 1) -> tuple[dict[str, tuple[str, float]], int]:
    """(node name -> (op type, mean kernel milliseconds per run), runs counted) from a profile file.

    The first ``skip_runs`` session runs (warm-up) are left out, using the ``model_run`` events
    that bracket each run.
    """
    events = json.loads(Path(path).read_text(encoding="utf-8"))
    windows = sorted((e["ts"], e["ts"] + e["dur"]) for e in events if e.get("cat") == "Session" and e.get("name") == "model_run")
    start = windows[skip_runs - 1][1] if 0 < skip_runs <= len(windows) else 0
    runs = max(1, len(windows) - skip_runs)
    totals: dict[str, list] = {}
    for event in events:
        if event.get("cat") != "Node" or not event.get("name", "").endswith("_kernel_time") or event.get("ts", 0) < start:
            continue
        entry = totals.setdefault(event["name"][: -len("_kernel_time")], [event.get("args", {}).get("op_name", "?"), 0.0])
        entry[1] += float(event.get("dur", 0)) / 1000.0 / runs
    return {name: (op, ms) for name, (op, ms) in totals.items()}, runs


def parse_profile(path: str | Path, skip_runs: int = 1) -> dict:
    """Mean kernel milliseconds per run, by op type and by stage, from a profile file
    (``node_kernel_ms`` summed)."""
    nodes, runs = node_kernel_ms(path, skip_runs)
    by_op: dict[str, float] = defaultdict(float)
    by_stage: dict[str, float] = defaultdict(float)
    for name, (op, ms) in nodes.items():
        by_op[op] += ms
        by_stage[stage_of(name)] += ms
    return {
        "per_op_type_ms": dict(sorted(by_op.items(), key=lambda kv: -kv[1])),
        "per_stage_ms": {stage: by_stage.get(stage, 0.0) for stage in (*STAGES, "other") if stage in by_stage or stage != "other"},
        "kernel_ms": sum(by_op.values()),
        "profiled_runs": runs,
    }
