"""KTX2 (Basis Universal) encoding of a mip chain, for KHR_texture_basisu.

uvtool builds the chain itself (linear-light colour, renormalised normals)
and hands every level to the encoder, so the stored mips are the ones the
report describes. The encoder is the optional dependency ``alktx2`` (Python
bindings of Binomial's basisu; ``pip install 'uvtool[ktx2]'``): the
alternatives on PyPI either need libktx built from source (``pyktx``) or only
transcode (``opengl-basisu``).

Codecs: ETC1S (small, lossy; colour) and UASTC (near-lossless; normal and
data maps, where ETC1S's shared endpoints bend vectors visibly).
"""

from __future__ import annotations

import numpy as np

from ..errors import UVToolError

__all__ = ["available", "encode_mips"]


def available() -> bool:
    try:
        import alktx2  # noqa: F401
    except ImportError:
        return False
    return True


def encode_mips(levels: list[np.ndarray], kind: str) -> tuple[bytes, str]:
    """Encode (h, w, 3) uint8 levels (level 0 first, row 0 at the top) as KTX2.

    ``kind`` ``colour`` is stored as sRGB with ETC1S; ``normal``/``data`` as
    linear with UASTC. Returns the KTX2 bytes and the codec name.

    Raises
    ------
    UVToolError
        If the encoder is not installed.
    """
    try:
        import alktx2
    except ImportError:
        raise UVToolError("KTX2 mipmaps need the optional encoder: pip install 'uvtool[ktx2]'") from None
    codec = "etc1s" if kind == "colour" else "uastc"
    raw = []
    for level in levels:
        rgba = np.concatenate([level, np.full(level.shape[:2] + (1,), 255, np.uint8)], axis=2)
        raw.append((np.ascontiguousarray(rgba).tobytes(), level.shape[1], level.shape[0]))
    srgb = kind == "colour"
    data = alktx2.encode_raw_mips_to_ktx2(raw, has_alpha=False, codec=codec, quality=80 if srgb else 100,
                                          srgb=srgb, linear=not srgb, check_for_alpha=False)
    return data, codec
