"""Handing freed heap memory back to the system (uvtool.heap)."""

import sys

import numpy as np
import pytest

from uvtool.heap import LARGE_FACES, _malloc_trim, release_free_memory


def _rss_mb() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * 4096 / 2**20


@pytest.mark.skipif(not sys.platform.startswith("linux") or _malloc_trim() is None, reason="glibc's malloc_trim")
def test_freed_small_arrays_go_back_to_the_system():
    """192 MB of 64 KB arrays (below malloc's mmap threshold: they live on the heap), freed
    with a live array after them so the heap cannot shrink from its top: the resident set
    keeps them until release_free_memory, which gives most of them back; below
    LARGE_FACES it does nothing."""
    pieces = [np.ones(8192) for _ in range(3000)]
    keep = np.ones(8192)  # noqa: F841 (allocated after the pieces: pins the heap's top)
    del pieces
    before = _rss_mb()
    release_free_memory(LARGE_FACES - 1)
    assert _rss_mb() > before - 50
    release_free_memory(LARGE_FACES)
    assert _rss_mb() < before - 150
