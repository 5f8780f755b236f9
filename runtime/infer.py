"""``infer_sources``: a model over images, folders, videos and cameras, with outputs and a JSON summary.

Images: NAME_labels.png, NAME_color.png, NAME_overlay.jpg, NAME_hierarchy.png and
NAME_confidence.png (see ``topics.runtime.outputs``), where NAME is the image's path
inside its folder input (``--recursive`` mirrors subfolders in OUT) or its stem. Videos and
cameras: NAME_overlay.mp4 (the overlay of every segmented frame) and NAME/frameNNNNNN_labels.png
per segmented frame. Files that cannot be read (corrupt, truncated, not an image, too large) are
listed in the summary with the reason and skipped; they never stop the run.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import cv2

from topics.errors import DataError
from topics.files import atomic_path, atomic_write_text, remove_stale_temporaries
from topics.images import read_image
from topics.runtime.latency import latency_summary
from topics.runtime.outputs import OutputNames, write_label_ids
from topics.runtime.segmenter import Result, Segmenter
from topics.runtime.sources import ImageSource, Sources, VideoSource, printable, read_frames

Progress = Callable[[int], None]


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


def infer_sources(sources: Sources, model: Segmenter, out: Path, batch: int = 1, on_progress: Progress | None = None,
                  every: int = 1, max_frames: int | None = None, legend: bool = False) -> dict:
    """Run ``model`` on every source; write the outputs and ``out/summary.json``."""
    if out.exists() and not out.is_dir():
        raise DataError(f"{out}: --out is a file; give a folder (it is created if missing)")
    out.mkdir(parents=True, exist_ok=True)
    remove_stale_temporaries(out)
    names = OutputNames(out)
    records, skipped, pending = [], [], []
    for source in sources.images:
        try:
            pending.append((source, read_image(source.path)))
        except DataError as exc:
            skipped.append({"file": source.text, "reason": printable(str(exc))})
            if on_progress:
                on_progress(1)
            continue
        if len(pending) == batch:
            records += _flush(pending, model, names, on_progress, legend)
            pending = []
    records += _flush(pending, model, names, on_progress, legend)
    videos = []
    for video in sources.videos:
        try:
            videos.append(_segment_video(video, model, names, every, max_frames, on_progress))
        except DataError as exc:
            skipped.append({"file": video.text, "reason": printable(str(exc))})
    frame_latency = [f["latency_ms"] for v in videos for f in v["frames"]]
    summary = {
        "model": str(model.model.path),
        "threads": model.model.session.get_session_options().intra_op_num_threads,
        "images": records,
        "videos": videos,
        "skipped": skipped,
        "ignored": [printable(str(p)) for p in sources.ignored],
        "latency_ms": latency_summary([r["latency_ms"] for r in records] + frame_latency),
    }
    atomic_write_text(out / "summary.json", json.dumps(summary, indent=1, ensure_ascii=False))
    return summary


def _flush(pending: list[tuple[ImageSource, object]], model: Segmenter, names: OutputNames, on_progress: Progress | None,
           legend: bool) -> list[dict]:
    if not pending:
        return []
    results = model([image for _, image in pending])
    records = []
    for (source, _), result in zip(pending, results):
        folder, stem = names.claim(source.name)
        outputs = result.save(folder, stem, legend)
        relative = folder.relative_to(names.root)
        records.append(image_record(source.text, {k: str(relative / v) for k, v in outputs.items()}, result, model))
        if on_progress:
            on_progress(1)
    return records


def _segment_video(video: VideoSource, model: Segmenter, names: OutputNames, every: int, max_frames: int | None,
                   on_progress: Progress | None) -> dict:
    """Segment every ``every``-th frame: an overlay video and one label map per segmented frame."""
    folder, stem = names.claim(video.name)
    frame_folder = folder / stem
    frame_folder.mkdir(exist_ok=True)
    target = folder / f"{stem}_overlay.mp4"
    capture = video.open()
    fps = (capture.get(cv2.CAP_PROP_FPS) or 25.0) / every
    records, writer = [], None
    with atomic_path(target) as tmp:
        try:
            for index, frame in read_frames(capture, every, max_frames):
                result = model(frame, bgr=True)
                if writer is None:
                    height, width = frame.shape[:2]
                    writer = cv2.VideoWriter(str(tmp), cv2.VideoWriter_fourcc(*"mp4v"), fps, (width, height))
                writer.write(cv2.cvtColor(result.overlay(), cv2.COLOR_RGB2BGR))
                labels = f"frame{index:06d}_labels.png"
                write_label_ids(frame_folder / labels, result.label_ids)
                records.append({"frame": index, **image_record(labels, {"labels": f"{stem}/{labels}"}, result, model)})
                if on_progress:
                    on_progress(1)
        finally:
            capture.release()
            if writer is not None:
                writer.release()
        if not records:
            raise DataError(f"{video.text}: no frame could be read")
    relative = folder.relative_to(names.root)
    return {"file": video.text, "fps": fps,
            "outputs": {"video": str(relative / target.name), "frames": str(relative / stem)}, "frames": records}
