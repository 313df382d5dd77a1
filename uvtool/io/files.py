"""Reading and writing files: the one place that maps OS errors to messages a
user can act on, and writes atomically."""

from __future__ import annotations

import os
import tempfile

from ..errors import MeshReadError

__all__ = ["read_bytes", "atomic_write"]


def read_bytes(path: str, what: str = "file") -> bytes:
    """The bytes of ``path``.

    Raises
    ------
    MeshReadError
        Naming the file and the problem (missing, a directory, no permission).
    """
    try:
        with open(path, "rb") as fh:
            return fh.read()
    except IsADirectoryError:
        raise MeshReadError(f"{path}: is a directory, not a {what}") from None
    except OSError as exc:
        raise MeshReadError(f"{path}: cannot read {what} ({exc.strerror})") from None


def atomic_write(path: str, data: bytes) -> None:
    """Write ``data`` to a temporary file beside ``path``, then rename it into place."""
    folder = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(dir=folder, prefix="." + os.path.basename(path) + ".", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
