"""Crash-safe file writing: write to a temporary sibling, fsync, then rename over the target.

A reader (or a rerun after SIGKILL) therefore sees either the complete old file, the complete new
file, or no file, never a half-written one. A writer killed mid-write leaves a hidden temporary
(``.NAME.XXXX.tmp.EXT``); ``remove_stale_temporaries`` clears those before the next run writes.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path


@contextlib.contextmanager
def atomic_path(target: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path next to ``target``; on success it is renamed onto ``target``.

    The temporary file keeps the target's suffix so that writers which pick a format from the
    extension (OpenCV, PIL, onnx) still work. On any exception the temporary file is removed.
    """
    target = Path(target)
    fd, tmp_name = tempfile.mkstemp(dir=target.parent, prefix=f".{target.stem}.", suffix=f"{TEMPORARY_MARK}{target.suffix}")
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        yield tmp
        with open(tmp, "rb+") as handle:
            os.fsync(handle.fileno())
        os.chmod(tmp, 0o644)  # mkstemp creates 0600; published files are world-readable
        os.replace(tmp, target)
    finally:
        tmp.unlink(missing_ok=True)


TEMPORARY_MARK = ".tmp"


def remove_stale_temporaries(directory: str | os.PathLike[str], stem: str | None = None) -> list[Path]:
    """Delete temporaries that a killed writer left in ``directory`` (all, or those of ``stem``).

    Call before writing into a folder that no other process writes to at the same time.
    """
    directory = Path(directory)
    if not directory.is_dir():
        return []
    pattern = f".{stem}.*{TEMPORARY_MARK}*" if stem else f".*{TEMPORARY_MARK}*"
    removed = [p for p in directory.glob(pattern) if p.is_file()]
    for path in removed:
        path.unlink(missing_ok=True)
    return removed


def atomic_write_bytes(target: str | os.PathLike[str], data: bytes) -> None:
    """Write ``data`` to ``target`` atomically."""
    with atomic_path(target) as tmp:
        tmp.write_bytes(data)


def atomic_write_text(target: str | os.PathLike[str], text: str) -> None:
    """Write UTF-8 ``text`` to ``target`` atomically."""
    atomic_write_bytes(target, text.encode("utf-8"))
