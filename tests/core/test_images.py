import struct
import zlib

import cv2
import numpy as np
import pytest
from PIL import Image

from topics.errors import DataError
from topics.images import read_image, read_label


def png_header_only(width: int, height: int) -> bytes:
    """A PNG whose header declares a size but which carries almost no pixel data."""
    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)
    ihdr = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(b"\x00" * 16)) + chunk(b"IEND", b"")


def test_rgb_png_reads_back_as_rgb(tmp_path):
    rgb = np.zeros((4, 6, 3), np.uint8)
    rgb[..., 0] = 200  # red
    cv2.imwrite(str(tmp_path / "a.png"), rgb[..., ::-1])
    assert np.array_equal(read_image(tmp_path / "a.png"), rgb)


@pytest.mark.parametrize("kind", ["gray", "rgba", "16bit"])
def test_gray_rgba_and_16_bit_images_become_rgb8(tmp_path, kind):
    path = tmp_path / f"{kind}.png"
    if kind == "gray":
        cv2.imwrite(str(path), np.full((5, 7), 90, np.uint8))
    elif kind == "rgba":
        cv2.imwrite(str(path), np.full((5, 7, 4), 90, np.uint8))
    else:
        cv2.imwrite(str(path), np.full((5, 7, 3), 65535, np.uint16))
    image = read_image(path)
    assert image.shape == (5, 7, 3) and image.dtype == np.uint8
    assert image.max() == (255 if kind == "16bit" else 90)


def test_empty_truncated_and_fake_images_get_clear_errors(tmp_path):
    (tmp_path / "empty.png").write_bytes(b"")
    with pytest.raises(DataError, match=r"empty.png: file is empty \(0 bytes\)"):
        read_image(tmp_path / "empty.png")
    cv2.imwrite(str(tmp_path / "full.png"), np.random.default_rng(0).integers(0, 255, (64, 64, 3), dtype=np.uint8))
    (tmp_path / "cut.png").write_bytes((tmp_path / "full.png").read_bytes()[:300])
    with pytest.raises(DataError, match="cut.png"):
        read_image(tmp_path / "cut.png")
    (tmp_path / "notes.png").write_text("this is text, not a PNG")
    with pytest.raises(DataError, match="notes.png: not a readable image"):
        read_image(tmp_path / "notes.png")


def test_oversized_image_is_refused_from_its_header(tmp_path):
    path = tmp_path / "huge.png"
    path.write_bytes(png_header_only(20000, 20000))
    with pytest.raises(DataError, match="too large"):
        read_image(path)


def test_palette_label_yields_indices_not_colours(tmp_path):
    ids = np.array([[0, 35, 36], [123, 61, 35]], np.uint8)
    img = Image.fromarray(ids)
    img.putpalette([255, 255, 255] * 256)  # every index has the same colour
    img.save(tmp_path / "p.png")
    assert np.array_equal(read_label(tmp_path / "p.png"), ids)


def test_colour_label_map_is_refused(tmp_path):
    cv2.imwrite(str(tmp_path / "rgb.png"), np.zeros((3, 3, 3), np.uint8))
    with pytest.raises(DataError, match="expected an 8-bit single-channel or palette PNG"):
        read_label(tmp_path / "rgb.png")
