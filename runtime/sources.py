"""What ``topics-infer`` reads: image files, folders, globs, video files and cameras.

Each command-line input becomes sources: a file with an image extension is an image, one with a
video extension a video, a folder gives its image files (``recursive``: those of its subfolders
too, named by their path inside the folder so that OUT mirrors the tree), a pattern with ``*``,
``?`` or ``[`` is expanded (for shells that pass it on quoted), and an integer is a camera index.
Files in folders without an image or video extension are ignored and counted, not failures.
"""

from __future__ import annotations

import glob
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath

import cv2
import numpy as np

from topics.errors import DataError

IMAGE_SUFFIXES = frozenset({".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".webp", ".ppm", ".pgm", ".pbm"})
VIDEO_SUFFIXES = frozenset({".mp4", ".avi", ".mov", ".mkv", ".webm", ".m4v", ".mpg", ".mpeg"})


@dataclass(frozen=True)
class ImageSource:
    """An image file; ``name`` is where its outputs go inside OUT (a relative POSIX path)."""

    path: Path
    name: PurePosixPath
    shown: str  # how summaries name it: its path inside the folder input, or as given

    @property
    def text(self) -> str:
        return printable(self.shown)


def printable(text: str) -> str:
    """``text`` with bytes that are not UTF-8 (kept by Python as surrogates) as U+FFFD, for JSON."""
    return text.encode("utf-8", "surrogateescape").decode("utf-8", "replace")


@dataclass(frozen=True)
class VideoSource:
    """A video file or a camera (``camera`` is the OpenCV device index, ``path`` then None)."""

    name: PurePosixPath
    path: Path | None = None
    camera: int | None = None

    @property
    def text(self) -> str:
        """How summaries and errors name it."""
        return printable(str(self.path)) if self.path is not None else f"camera {self.camera}"

    def open(self) -> cv2.VideoCapture:
        capture = cv2.VideoCapture(str(self.path)) if self.path is not None else cv2.VideoCapture(self.camera)
        if not capture.isOpened():
            raise DataError(f"{self.text}: cannot be opened as a video")
        return capture


@dataclass
class Sources:
    images: list[ImageSource] = field(default_factory=list)
    videos: list[VideoSource] = field(default_factory=list)
    ignored: list[Path] = field(default_factory=list)


def collect_sources(inputs: list[str], recursive: bool = False) -> Sources:
    """Sources of every input, in order; ``DataError`` for an input that matches nothing."""
    found = Sources()
    for text in inputs:
        if text.isdigit():
            found.videos.append(VideoSource(PurePosixPath(f"camera{text}"), camera=int(text)))
            continue
        paths = [Path(p) for p in sorted(glob.glob(text, recursive=recursive))] if glob.has_magic(text) else [Path(text)]
        if not paths:
            raise DataError(f"{text}: the pattern matches no file")
        for path in paths:
            _add(found, path, recursive)
    if not found.images and not found.videos:
        raise DataError(f"no image or video among the inputs ({len(found.ignored)} other files ignored)")
    return found


def _add(found: Sources, path: Path, recursive: bool) -> None:
    if path.is_dir():
        listing = path.rglob("*") if recursive else path.iterdir()
        for file in sorted((p for p in listing if p.is_file()), key=lambda p: str(p.relative_to(path))):
            relative = PurePosixPath(file.relative_to(path).as_posix())
            if file.suffix.lower() in IMAGE_SUFFIXES:
                found.images.append(ImageSource(file, relative.with_suffix(""), str(relative)))
            elif file.suffix.lower() in VIDEO_SUFFIXES:
                found.videos.append(VideoSource(relative.with_suffix(""), path=file))
            else:
                found.ignored.append(file)
    elif path.is_file():
        if path.suffix.lower() in VIDEO_SUFFIXES:
            found.videos.append(VideoSource(PurePosixPath(path.stem), path=path))
        else:  # named explicitly: tried as an image whatever its extension
            found.images.append(ImageSource(path, PurePosixPath(path.stem), str(path)))
    else:
        raise DataError(f"{path}: no such image, video or folder")


def read_frames(capture: cv2.VideoCapture, every: int = 1, limit: int | None = None) -> Iterator[tuple[int, np.ndarray]]:
    """(frame index, (H, W, 3) uint8 BGR frame) for every ``every``-th frame, at most ``limit``."""
    index = taken = 0
    while limit is None or taken < limit:
        ok, frame = capture.read()
        if not ok:
            break
        if index % every == 0:
            yield index, frame
            taken += 1
        index += 1
