"""Sizes and the memory limit: ``--max-memory`` for every command (the group's
option) and for batch workers. Light on purpose: ``uvtool --help`` imports it."""

from __future__ import annotations

import contextlib
import os
import re

import click

__all__ = ["parse_size", "size_option", "memory_share", "memory_limit", "format_size"]

_UNITS = " KMGT"


def parse_size(text: str) -> int:
    """``"4G"``, ``"512M"``, ``"1.5GB"``, ``"800000"`` -> bytes.

    Raises
    ------
    ValueError
        For anything else.
    """
    m = re.fullmatch(r"\s*(\d+(?:\.\d*)?)\s*([kKmMgGtT]?)i?[bB]?\s*", text)
    if not m:
        raise ValueError("give a size such as 4G, 512M or 1.5GB")
    return int(float(m.group(1)) * 1024 ** _UNITS.index(m.group(2).upper() or " "))


def size_option(ctx, param, value):
    """click callback: a size or None."""
    if value is None:
        return None
    try:
        return parse_size(value)
    except ValueError as exc:
        raise click.BadParameter(str(exc)) from None


def format_size(n: int) -> str:
    """Bytes as a short size: 1536 MiB -> ``1.5G``."""
    for k in range(len(_UNITS) - 1, -1, -1):
        if n >= 1024 ** k or k == 0:
            return f"{n / 1024 ** k:.3g}{_UNITS[k].strip()}"
    return str(n)


def memory_share(parts: int = 1, fraction: float = 0.75) -> int | None:
    """``fraction`` of physical memory divided among ``parts`` (None if unknown)."""
    try:
        return int(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") * fraction / max(parts, 1))
    except (ValueError, OSError, AttributeError):
        return None


@contextlib.contextmanager
def memory_limit(limit: int | None):
    """Cap this process's data segment (heap and private mappings, where numpy's
    arrays live: Linux's RLIMIT_DATA) at ``limit`` bytes while the block runs, so
    an allocation beyond it raises MemoryError instead of swapping the machine
    or waking the OOM killer; the previous limit is restored after (the CLI also
    runs in-process, under tests and the batch workers)."""
    try:
        import resource
    except ImportError:  # not on this platform
        yield
        return
    if limit is None:
        yield
        return
    soft, hard = resource.getrlimit(resource.RLIMIT_DATA)
    cap = limit if hard == resource.RLIM_INFINITY else min(limit, hard)
    try:
        resource.setrlimit(resource.RLIMIT_DATA, (cap, hard))
    except (ValueError, OSError):
        yield
        return
    try:
        yield
    finally:
        resource.setrlimit(resource.RLIMIT_DATA, (soft, hard))
