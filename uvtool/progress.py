"""Progress of long library calls, reported through a callback the caller supplies.

A stage never prints; it calls ``progress(stage, done, total)`` where ``stage``
names the work ("parametrising charts"), ``done`` counts units finished and
``total`` is their number (None while unknown). :func:`null_progress` ignores it.
"""

from __future__ import annotations

from collections.abc import Callable

__all__ = ["Progress", "null_progress"]

Progress = Callable[[str, int, "int | None"], None]


def null_progress(stage: str, done: int, total: int | None) -> None:
    """The callback that reports nothing."""
