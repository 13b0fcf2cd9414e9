"""Pixels -> image bytes (PNG, JPEG or raw RGB), with Pillow, outside the GL thread.

The GL read-back gives RGBA rows bottom-up (GL's window origin is the
bottom-left); Pillow's raw decoder takes them in that order directly
(``orientation -1``), so there is no separate flip. Four bytes a pixel
rather than three because that is llvmpipe's own layout: reading RGBA is
about 4x faster than RGB (0.05 against 0.2 ms at 640x480), and libjpeg-turbo
encodes RGBX faster than RGB too (see bench/render.py). The alpha byte is
ignored ("RGBX").

PNGs are written here rather than by Pillow (:func:`png_bytes`): every row with
PNG's filter "none" and one zlib call at level 1. These flat-shaded frames are
long runs of one colour, which deflate takes as well unfiltered; Pillow tries
each filter on each row, which made up most of a still's encode time (a
1312x986 still: 25 -> 16 ms, 112 -> 107 kB; ``bench/render.py``). The bytes are
a function of the pixels alone (fixed level, no timestamps or other metadata),
so the same frame on the same machine always gives the same bytes (the
contract asks for it).

A large still (half a megapixel or more: a lecture window's) is deflated in two
halves at once, one on a helper thread (zlib lets go of the GIL), as pigz does:
the first half's deflate stream ends on a byte boundary (a sync flush), the
second's with the final block, and the zlib trailer's Adler-32 is combined from
the two halves'. It is one valid zlib stream, about as small (the second half
starts without the first's 32 kB of history), and the split is by row count
alone, so the bytes stay a function of the pixels (``bench/render.py --still``).
"""

from __future__ import annotations

import io
import struct
import zlib
from concurrent.futures import ThreadPoolExecutor
from functools import lru_cache

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from ..assets import STATIC_DIR

#: zlib level of PNGs: 1 is several times faster than the default 6 and only
#: slightly larger on these flat-shaded frames; fixed, so the bytes are too.
PNG_COMPRESS_LEVEL = 1
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
#: JPEG chroma subsampling 4:2:0 (Pillow's "2"): the fastest, and plenty for a moving view.
JPEG_SUBSAMPLING = 2
FORMATS = ("png", "jpeg", "rgb")
MEDIA_TYPES = {"png": "image/png", "jpeg": "image/jpeg", "rgb": "application/octet-stream"}


#: Bytes per pixel of the read-back buffers.
BYTES_PER_PIXEL = 4


def image_from_gl(buffer, width: int, height: int) -> Image.Image:
    """A top-down "RGBX" Pillow image from bottom-up RGBA rows (one copy, done in C)."""
    return Image.frombuffer("RGBX", (width, height), buffer, "raw", "RGBX", 0, -1)


def _chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))


#: Images of at least this many pixels are deflated in two halves at once.
PNG_SPLIT_PIXELS = 500_000
#: The thread that deflates a large PNG's first half (one: the second is the caller's).
_png_helper = ThreadPoolExecutor(max_workers=1, thread_name_prefix="quatlab-png")


def _rows(rgb: np.ndarray) -> np.ndarray:
    """PNG's rows of ``rgb``: a filter byte ("none") and the row's RGB bytes."""
    height, width, _ = rgb.shape
    rows = np.empty((height, 1 + 3 * width), np.uint8)
    rows[:, 0] = 0  # filter type "none" on every row
    pixels = rows[:, 1:].reshape(height, width, 3)
    for channel in range(3):  # one channel at a time: twice as fast as all three at once
        pixels[:, :, channel] = rgb[:, :, channel]
    return rows


def _deflate_half(rgb: np.ndarray, final: bool) -> tuple[bytes, int, int]:
    """One half of a split PNG's rows as raw deflate: (stream, Adler-32, length)."""
    rows = _rows(rgb)
    deflate = zlib.compressobj(PNG_COMPRESS_LEVEL, zlib.DEFLATED, -15)  # raw: no header
    stream = deflate.compress(rows) + deflate.flush(zlib.Z_FINISH if final else zlib.Z_SYNC_FLUSH)
    return stream, zlib.adler32(rows), rows.nbytes


def adler32_combine(first: int, second: int, second_length: int) -> int:
    """The Adler-32 of two byte strings one after the other, from each one's (zlib's
    ``adler32_combine``): the sums of the second part start from the first's."""
    low = ((first & 0xFFFF) + (second & 0xFFFF) - 1) % 65521
    high = ((first >> 16) + (second >> 16) + second_length * ((first & 0xFFFF) - 1)) % 65521
    return (high << 16) | low


def png_bytes(rgb: np.ndarray) -> bytes:
    """An 8-bit RGB PNG of ``rgb``, top-down rows of shape ``(height, width, 3)`` (any
    strides: the copy into PNG's rows flips or drops channels for free)."""
    height, width, _ = rgb.shape
    if width * height >= PNG_SPLIT_PIXELS and height >= 2:
        half = height // 2
        first = _png_helper.submit(_deflate_half, rgb[:half], False)
        stream2, adler2, length2 = _deflate_half(rgb[half:], True)
        stream1, adler1, _ = first.result()
        # zlib's header for deflate with a 32 kB window at level 1 (as zlib.compress writes
        # it), the two streams, then the Adler-32 of all the rows.
        adler = adler32_combine(adler1, adler2, length2)
        idat = b"".join((b"\x78\x01", stream1, stream2, struct.pack(">I", adler)))
    else:
        idat = zlib.compress(_rows(rgb), PNG_COMPRESS_LEVEL)
    header = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)  # 8 bits, RGB, no interlace
    return (PNG_SIGNATURE + _chunk(b"IHDR", header)
            + _chunk(b"IDAT", idat) + _chunk(b"IEND", b""))


def encode_image(im: Image.Image, fmt: str = "png", quality: int = 85) -> bytes:
    """``im`` as PNG, JPEG (``quality`` 1..100) or raw top-down RGB bytes (``"rgb"``)."""
    if fmt == "rgb":
        return im.convert("RGB").tobytes()
    if fmt == "png":
        return png_bytes(np.asarray(im.convert("RGB")))
    out = io.BytesIO()
    if fmt == "jpeg":
        im.save(out, "JPEG", quality=int(quality), subsampling=JPEG_SUBSAMPLING, optimize=False)
    else:
        raise ValueError(f"unknown image format {fmt!r}; one of {FORMATS}")
    return out.getvalue()


def encode(buffer, width: int, height: int, fmt: str = "png", quality: int = 85, labels=()) -> bytes:
    """Bottom-up RGBA ``buffer`` -> image bytes, with optional text ``labels``
    ``[(x, y, text, max_width)]`` (top-left pixel coordinates) drawn on first."""
    if fmt == "png" and not labels:  # straight from GL's rows: bottom-up RGBA
        return png_bytes(np.frombuffer(buffer, np.uint8).reshape(height, width, BYTES_PER_PIXEL)[::-1, :, :3])
    im = image_from_gl(buffer, width, height)
    if labels:
        im = im.convert("RGB")
        draw_labels(im, labels)
    return encode_image(im, fmt, quality)


#: The labels' font: DejaVu Sans, vendored with the pages (static/vendor/fonts/, its licence
#: beside it) and found through the installed package, never the checkout. Pillow's default
#: font has no Greek: "θ = 60°" came out as an empty box (tofu) in the lesson pictures.
LABEL_FONT = STATIC_DIR / "vendor" / "fonts" / "DejaVuSans.ttf"


@lru_cache(maxsize=16)
def _font(size: int) -> ImageFont.FreeTypeFont:
    return ImageFont.truetype(str(LABEL_FONT), size)


def draw_labels(im: Image.Image, labels) -> None:
    """Draw each ``(x, y, text, max_width)`` in dark text on a light box, so it reads on any
    panel; one font size for all, shrunk (down to 7 px) until every text fits its ``max_width``."""
    draw = ImageDraw.Draw(im)
    size = max(7, min(15, im.height // 12))
    font = _font(size)
    while size > 7 and any(draw.multiline_textbbox((x, y), text, font=font)[2] - x > max_width
                           for x, y, text, max_width in labels):
        size -= 1
        font = _font(size)
    for x, y, text, _ in labels:
        box = draw.multiline_textbbox((x, y), text, font=font)
        draw.rectangle((box[0] - 2, box[1] - 1, box[2] + 2, box[3] + 1), fill=(255, 255, 255))
        draw.multiline_text((x, y), text, fill=(20, 20, 30), font=font)
