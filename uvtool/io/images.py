"""Reading texture images into :class:`uvtool.mesh.Image` (encoded bytes)."""

from __future__ import annotations

import dataclasses
import io
import os

from ..errors import MeshReadError
from ..mesh import Image, pillow_limit_off
from ..files import read_bytes

__all__ = ["sniff_mime", "image_from_bytes", "read_image", "encode_png", "strip_colour_profile"]

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
JPEG_MAGIC = b"\xff\xd8\xff"


def sniff_mime(data: bytes) -> str | None:
    """``image/png`` or ``image/jpeg`` from the magic bytes, else None."""
    if data.startswith(PNG_MAGIC):
        return "image/png"
    if data.startswith(JPEG_MAGIC):
        return "image/jpeg"
    return None


MAX_PIXELS = 16384 * 16384


def image_from_bytes(data: bytes, name: str, source: str | None = None, max_pixels: int = MAX_PIXELS) -> Image:
    """Wrap encoded image bytes; formats other than PNG/JPEG are re-encoded as PNG.

    Raises
    ------
    MeshReadError
        If Pillow cannot decode the bytes, or the image has more than
        ``max_pixels`` pixels (read from the header, before any decoding, so a
        decompression bomb costs nothing).
    """
    mime = sniff_mime(data)
    where = source or name
    try:
        from PIL import Image as PILImage

        with pillow_limit_off(), PILImage.open(io.BytesIO(data)) as im:
            w, h = im.size
            if w * h > max_pixels:
                raise MeshReadError(
                    f"{where}: image is {w}x{h}, over the limit of {max_pixels} pixels "
                    "(raise the pixel limit if you trust the file)"
                )
            im.verify()
        if mime is None:
            with pillow_limit_off(), PILImage.open(io.BytesIO(data)) as im:
                buf = io.BytesIO()
                im.save(buf, format="PNG")
            data, mime = buf.getvalue(), "image/png"
    except MeshReadError:
        raise
    except Exception as exc:  # Pillow raises many types for bad data (DecompressionBombError too)
        raise MeshReadError(f"{where}: not a readable image ({exc})") from None
    return Image(data=data, mime_type=mime, name=name, source=source)


def read_image(path: str, max_pixels: int = MAX_PIXELS) -> Image:
    """Read an image file. Raises MeshReadError naming the file if it is missing, bad or too large."""
    data = read_bytes(path, "image")
    stem = os.path.splitext(os.path.basename(path))[0]
    return image_from_bytes(data, name=stem, source=os.path.abspath(path), max_pixels=max_pixels)


# PNG chunks that declare a colour space other than glTF's sRGB; the Khronos
# validator warns about them (IMAGE_FEATURES_UNSUPPORTED).
_PNG_COLOUR_CHUNKS = {b"iCCP", b"gAMA", b"cHRM"}


def strip_colour_profile(image: Image) -> Image:
    """The image without embedded colour-space declarations (PNG iCCP/gAMA/cHRM
    chunks, JPEG APP2 ICC profiles), copied losslessly: glTF defines
    base-colour images as sRGB."""
    data = image.data
    if image.mime_type == "image/png" and data.startswith(PNG_MAGIC):
        out, pos = [PNG_MAGIC], 8
        while pos + 8 <= len(data):
            length = int.from_bytes(data[pos : pos + 4], "big")
            kind = data[pos + 4 : pos + 8]
            end = pos + 12 + length
            if kind not in _PNG_COLOUR_CHUNKS:
                out.append(data[pos:end])
            pos = end
        stripped = b"".join(out)
    elif image.mime_type == "image/jpeg" and data.startswith(JPEG_MAGIC):
        out, pos = [data[:2]], 2
        while pos + 4 <= len(data) and data[pos] == 0xFF:
            marker = data[pos + 1]
            if marker == 0xDA:  # start of scan: the rest is entropy-coded data
                break
            length = int.from_bytes(data[pos + 2 : pos + 4], "big")
            segment = data[pos : pos + 2 + length]
            if not (marker == 0xE2 and segment[4:16] == b"ICC_PROFILE\x00"):
                out.append(segment)
            pos += 2 + length
        out.append(data[pos:])
        stripped = b"".join(out)
    else:
        return image
    return image if stripped == data else dataclasses.replace(image, data=stripped)


def encode_png(pixels) -> bytes:
    """PNG bytes of an (h, w, c) uint8 image (row 0 at the top)."""
    from PIL import Image as PILImage

    buf = io.BytesIO()
    PILImage.fromarray(pixels).save(buf, format="PNG")
    return buf.getvalue()
