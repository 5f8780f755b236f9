"""``infer_folder``: a model over every image of a folder, with outputs and a JSON summary.

Files that cannot be read as images (corrupt, truncated, not an image, too large) are listed in
the summary with the reason and skipped; they never stop the batch.
"""

from __future__ import annotations

import json
import logging
from collections.abc import Callable
from pathlib import Path


from topics.errors import DataError
from topics.files import atomic_write_text, remove_stale_temporaries
from topics.images import read_image
from topics.runtime.latency import latency_summary
from topics.runtime.outputs import safe_stem
from topics.runtime.segmenter import Result, Segmenter

log = logging.getLogger(__name__)


def list_inputs(path: Path, recursive: bool = False) -> list[Path]:
    """The files to process: ``path`` itself, or the files in the folder (and, with ``recursive``,
    its subfolders), sorted by path."""
    if path.is_file():
        return [path]
    if not path.is_dir():
        raise DataError(f"{path}: no such image or folder")
    found = path.rglob("*") if recursive else path.iterdir()
    files = sorted((p for p in found if p.is_file()), key=lambda p: str(p.relative_to(path)))
    if not files:
        raise DataError(f"{path}: the folder holds no files")
    return files


def image_record(name: str, outputs: dict, result: Result, segmenter: Segmenter) -> dict:
    """Per-image summary: size, latency (total and per stage), classes with pixel share,
    confidence, fallback share."""
    fallback = result.hierarchy != segmenter.model.class_nodes[result.labels]
    return {
        "file": name,
        "outputs": outputs,
        "size": list(result.labels.shape),
        "latency_ms": result.seconds * 1000,
        "stages_ms": {stage: seconds * 1000 for stage, seconds in result.timings.items()},
        "classes": result.present(),
        "mean_confidence": float(result.confidence.mean()),
        "fallback_share": float(fallback.mean()),
    }


def infer_folder(inputs: Path, model: Segmenter, out: Path, batch: int = 1,
                 on_progress: Callable[[int], None] | None = None, recursive: bool = False) -> dict:
    """Run ``model`` on every image under ``inputs``; write outputs and ``out/summary.json``."""
    files = list_inputs(inputs, recursive)
    out.mkdir(parents=True, exist_ok=True)
    remove_stale_temporaries(out)
    taken: set[str] = {"summary"}
    records, skipped, pending = [], [], []
    for path in files:
        try:
            pending.append((path, read_image(path)))
        except DataError as exc:
            skipped.append({"file": path.name, "reason": str(exc)})
            log.warning("skipped %s", exc)
            if on_progress:
                on_progress(1)
            continue
        if len(pending) == batch:
            records += _flush(pending, model, out, taken, on_progress)
            pending = []
    records += _flush(pending, model, out, taken, on_progress)
    summary = {
        "model": str(model.model.path),
        "threads": model.model.session.get_session_options().intra_op_num_threads,
        "images": records,
        "skipped": skipped,
        "latency_ms": latency_summary([r["latency_ms"] for r in records]),
    }
    atomic_write_text(out / "summary.json", json.dumps(summary, indent=1))
    return summary


def _flush(pending, model: Segmenter, out: Path, taken: set[str], on_progress) -> list[dict]:
    if not pending:
        return []
    results = model([image for _, image in pending])
    records = []
    for (path, _), result in zip(pending, results):
        outputs = result.save(out, safe_stem(path, taken))
        records.append(image_record(path.name, outputs, result, model))
        if on_progress:
            on_progress(1)
    return records
