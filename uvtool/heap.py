"""Handing memory freed by one stage of a large job back to the operating system before the next.

numpy frees an array of 32 MB or more straight to the system, but smaller ones (a chart's
maps, a stage's per-chart pieces) go back to the C allocator's heap, which keeps them: at 5M
faces the resident set stayed 150 MB above what the next stage used. ``malloc_trim`` returns
the heap's free pages (5-15 ms at 5M faces)."""

from __future__ import annotations

import ctypes
import ctypes.util
import functools

__all__ = ["release_free_memory", "LARGE_FACES"]

LARGE_FACES = 200_000  # below this a stage's leftovers are small: not worth a call


@functools.cache
def _malloc_trim():
    """glibc's ``malloc_trim``, or None (another C library, or none found)."""
    for name in ("libc.so.6", None):  # glibc's usual name first: find_library runs ldconfig (a process)
        try:
            return ctypes.CDLL(name or ctypes.util.find_library("c")).malloc_trim
        except (OSError, AttributeError, TypeError):
            continue
    return None


def release_free_memory(faces: int) -> None:
    """Return the C heap's free memory to the system, for a job on ``faces`` faces of at
    least :data:`LARGE_FACES` (a no-op elsewhere and without glibc)."""
    if faces >= LARGE_FACES and (trim := _malloc_trim()) is not None:
        trim(0)
