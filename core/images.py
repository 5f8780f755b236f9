"""Reading images and label maps with clear errors and a size limit.

Images decode with OpenCV into RGB uint8 (grayscale is replicated, alpha dropped, 16-bit scaled
to 8-bit). Label maps decode with Pillow so that palette PNGs (Mapillary) yield their indices, never
colours. Sizes are read from the file header before decoding, so an oversized image or a
decompression bomb is refused without allocating its pixels.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import cv2
import numpy as np
from PIL import Image

from topics.errors import DataError

MAX_PIXELS = 64_000_000
"""Largest image we decode (e.g. 8000x8000); Mapillary's largest images have about 24 MP."""


def image_size(path: str | Path) -> tuple[int, int]:
    """(height, width) from the file header; ``DataError`` if it is no image or too large."""
    path = Path(path)
    _check_file(path)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", Image.DecompressionBombWarning)
            with Image.open(path) as img:
                width, height = img.size
    except (Image.DecompressionBombError, Image.DecompressionBombWarning):
        raise DataError(f"{path}: image is too large to decode safely (limit {MAX_PIXELS:,} pixels)") from None
    except (OSError, ValueError, SyntaxError) as exc:
        raise DataError(f"{path}: not a readable image ({_short(exc)})") from None
    if width * height > MAX_PIXELS:
        raise DataError(f"{path}: image is {width}x{height}, above the limit of {MAX_PIXELS:,} pixels")
    if width < 1 or height < 1:
        raise DataError(f"{path}: image has no pixels ({width}x{height})")
    return height, width


def read_image(path: str | Path) -> np.ndarray:
    """Decode an image file into (H, W, 3) uint8 RGB."""
    path = Path(path)
    image_size(path)
    data = np.fromfile(path, dtype=np.uint8)  # works for any file name; cv2.imread does not
    undecodable = DataError(f"{path}: cannot decode image (corrupt, truncated or unsupported format)")
    if data[:8].tobytes() == PNG_SIGNATURE and not _png_is_intact(path):
        raise undecodable  # checked first: libpng would print its own error line to stderr
    image = cv2.imdecode(data, cv2.IMREAD_UNCHANGED)
    if image is None:
        raise undecodable
    return to_rgb8(image, path)


PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def _png_is_intact(path: Path) -> bool:
    """Pillow's structural check of a PNG: every chunk's CRC and the file's end are present."""
    try:
        with Image.open(path) as img:
            img.verify()
    except (OSError, ValueError, SyntaxError):
        return False
    return True


def to_rgb8(image: np.ndarray, path: str | Path = "<array>") -> np.ndarray:
    """Normalise a decoded OpenCV array (gray, BGR, BGRA; 8 or 16 bit) to RGB uint8."""
    if image.dtype == np.uint16:
        image = (image.astype(np.uint32) * 255 + 32767) // 65535
        image = image.astype(np.uint8)
    elif image.dtype != np.uint8:
        raise DataError(f"{path}: unsupported pixel type {image.dtype}; expected 8- or 16-bit images")
    if image.ndim == 2:
        return cv2.cvtColor(image, cv2.COLOR_GRAY2RGB)
    channels = image.shape[2]
    if channels == 1:
        return cv2.cvtColor(image[:, :, 0], cv2.COLOR_GRAY2RGB)
    if channels == 3:
        return cv2.cvtColor(image, cv2.COLOR_BGR2RGB)
    if channels == 4:
        return cv2.cvtColor(image, cv2.COLOR_BGRA2RGB)
    raise DataError(f"{path}: unsupported image with {channels} channels")


def read_label(path: str | Path) -> np.ndarray:
    """Decode a single-channel label PNG (grayscale ids or palette indices) into (H, W) uint8."""
    path = Path(path)
    image_size(path)
    try:
        with Image.open(path) as img:
            if img.mode not in ("L", "P"):
                raise DataError(
                    f"{path}: label map has mode {img.mode!r}; expected an 8-bit single-channel or palette PNG of label ids"
                )
            label = np.array(img)
    except DataError:
        raise
    except (OSError, ValueError, SyntaxError) as exc:
        raise DataError(f"{path}: cannot decode label map (corrupt or truncated: {_short(exc)})") from None
    return label


def _check_file(path: Path) -> None:
    if not path.is_file():
        raise DataError(f"{path}: no such file")
    if path.stat().st_size == 0:
        raise DataError(f"{path}: file is empty (0 bytes)")


def _short(exc: BaseException) -> str:
    return str(exc).splitlines()[0][:160] if str(exc) else type(exc).__name__
