"""Reading and writing files: the one place that maps OS errors to messages a
user can act on, confines the files an asset references to its folder, bounds
what is read, and writes atomically without clobbering inputs or devices.

Inside :func:`guarding_inputs` (every CLI command runs inside it) every file
read is remembered, and no output may replace one of them (``analyze -o
INPUT``, ``bake -o`` onto the mesh's own texture, an ``.mtl`` another input
reads). Library calls outside it may write over what they read, as a user
editing a file in place expects.
"""

from __future__ import annotations

import contextlib
import os
import re
import stat
import tempfile

from .errors import MeshReadError, MeshWriteError

__all__ = ["MAX_FILE_BYTES", "read_bytes", "resolve_reference", "atomic_write", "write_pieces", "pieces", "nbytes",
           "guarding_inputs", "was_read", "TEMP_SUFFIX"]

MAX_FILE_BYTES = 4 << 30  # no single file (mesh, buffer, image, MTL) larger than 4 GiB is read
TEMP_SUFFIX = ".uvtool-tmp"  # temporary files beside an output: ".NAME.XXXXXX.uvtool-tmp"

_READ: set[str] | None = None  # inside guarding_inputs(): realpaths of the files read so far
_SCHEME = re.compile(r"^([A-Za-z][A-Za-z0-9+.-]+):")


@contextlib.contextmanager
def guarding_inputs():
    """Within this block, outputs may not replace any file read in it."""
    global _READ
    outer, _READ = _READ, set()
    try:
        yield
    finally:
        _READ = outer


def was_read(path: str) -> bool:
    """Whether ``path`` (any spelling of it) was read inside the current :func:`guarding_inputs` block."""
    return _READ is not None and os.path.realpath(path) in _READ


def read_bytes(path: str, what: str = "file", limit: int = MAX_FILE_BYTES) -> bytes:
    """The bytes of the regular file ``path``, at most ``limit`` of them.

    Raises
    ------
    MeshReadError
        Naming the file and the problem: missing, a directory, a device or FIFO
        (never read without bound), larger than ``limit``, no permission.
    """
    try:
        with open(path, "rb") as fh:
            info = os.fstat(fh.fileno())
            if stat.S_ISDIR(info.st_mode):
                raise MeshReadError(f"{path}: is a directory, not a {what}")
            if not stat.S_ISREG(info.st_mode):
                raise MeshReadError(f"{path}: is not a regular file (a device or pipe); uvtool reads only files")
            if info.st_size > limit:
                raise MeshReadError(f"{path}: {info.st_size} bytes, more than the {limit}-byte limit for a {what}")
            # read(n) allocates n bytes up front: ask for the file's size (+1 to see it grow), not the limit
            data = fh.read(min(limit, info.st_size) + 1)
    except IsADirectoryError:
        raise MeshReadError(f"{path}: is a directory, not a {what}") from None
    except OSError as exc:
        raise MeshReadError(f"{path}: cannot read {what} ({exc.strerror})") from None
    if len(data) > limit:
        raise MeshReadError(f"{path}: more than the {limit}-byte limit for a {what}")
    if _READ is not None:
        _READ.add(os.path.realpath(path))
    return data


def resolve_reference(base_dir: str, ref: str, what: str, owner: str, allow_dirs=()) -> str:
    """The path of a file an asset references (a glTF buffer or image, an OBJ
    ``mtllib`` or ``map_Kd``), confined to the asset's folder.

    Parameters
    ----------
    base_dir : str
        The folder of the referencing file.
    ref : str
        The reference as written (already URL-decoded for glTF).
    what, owner : str
        For messages: what it is, and the file that references it.
    allow_dirs : iterable of str
        Further folders references may point into.

    Raises
    ------
    MeshReadError
        For a URI scheme (``file:``, ``http:``; nothing is ever fetched), or a
        path that leaves the asset's folder and every allowed one, after
        resolving ``..`` and symbolic links (absolute paths included).
    """
    scheme = _SCHEME.match(ref)
    if scheme:
        raise MeshReadError(f"{owner}: {what} '{ref}' is a {scheme.group(1)}: URI; uvtool reads only files beside "
                            "the asset and data: URIs, and never fetches anything")
    path = os.path.realpath(os.path.join(base_dir, ref))
    roots = [os.path.realpath(base_dir), *(os.path.realpath(d) for d in allow_dirs)]
    if not any(path == r or path.startswith(r.rstrip(os.sep) + os.sep) for r in roots):
        raise MeshReadError(f"{owner}: {what} '{ref}' is outside the asset's folder {roots[0]} (resolved to {path}); "
                            "widen it with --allow-dir if you trust the file")
    return path


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write(path: str, data: bytes | list) -> None:
    """Write ``data`` (bytes, or a list of bytes-like pieces written one after another) to
    ``path`` so that it appears whole or not at all.

    A regular file is written as a temporary file beside it (``.NAME.XXXXXX.uvtool-tmp``,
    removed on any failure) and renamed over it, with the mode an ordinary write
    gives (0666 less the umask). A device or FIFO (``/dev/null``, a pipe) is
    written in place, never replaced. A file uvtool read in this process is
    never overwritten.

    Raises
    ------
    MeshWriteError
        For an input, a directory, a missing folder, or a failed write.
    """
    if was_read(path):
        raise MeshWriteError(f"{path}: refusing to overwrite an input (a file this command reads)")
    try:
        info = os.stat(path)
    except FileNotFoundError:
        info = None
    except OSError as exc:
        raise MeshWriteError(f"{path}: cannot write ({exc.strerror})") from None
    if info is not None and stat.S_ISDIR(info.st_mode):
        raise MeshWriteError(f"{path}: is a directory")
    if info is not None and not stat.S_ISREG(info.st_mode):
        try:
            with open(path, "wb") as fh:
                write_pieces(fh, data)
        except OSError as exc:
            raise MeshWriteError(f"{path}: cannot write ({exc.strerror})") from None
        return
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise MeshWriteError(f"{path}: folder {folder} does not exist")
    try:
        fd, tmp = tempfile.mkstemp(dir=folder, prefix="." + os.path.basename(path) + ".", suffix=TEMP_SUFFIX)
    except OSError as exc:
        raise MeshWriteError(f"{path}: cannot write ({exc.strerror})") from None
    try:
        with os.fdopen(fd, "wb") as fh:
            write_pieces(fh, data)
            os.fchmod(fh.fileno(), 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException as exc:
        if os.path.exists(tmp):
            os.unlink(tmp)
        if isinstance(exc, OSError):
            raise MeshWriteError(f"{path}: cannot write ({exc.strerror})") from None
        raise


def pieces(data) -> list:
    """``data`` (bytes-like, or a list of bytes-like pieces) as a list of pieces."""
    return data if isinstance(data, list) else [data]


def nbytes(data) -> int:
    """The length in bytes of ``data`` (bytes-like, or a list of bytes-like pieces)."""
    return sum(memoryview(p).nbytes for p in pieces(data))


def write_pieces(fh, data: bytes | list) -> None:
    """Write ``data`` (bytes, or a list of bytes-like pieces, one after another) to the binary file ``fh``."""
    for part in pieces(data):
        fh.write(part)
