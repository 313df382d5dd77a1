"""Finding the assets of a batch: files, folders (recursively), globs, ``@list.txt``
and ``-`` (paths on stdin), each with the relative path its outputs mirror."""

from __future__ import annotations

import glob
import os
import sys
import warnings
from dataclasses import dataclass

from ..errors import UVToolError, UVToolWarning
from ..io import READ_FORMATS

__all__ = ["Asset", "find_assets", "MESH_EXTENSIONS"]

MESH_EXTENSIONS = tuple("." + f for f in READ_FORMATS)


@dataclass(frozen=True)
class Asset:
    """A mesh file and the relative path (under OUTDIR) its outputs go to."""

    path: str
    rel: str


def _is_mesh(path: str) -> bool:
    return path.lower().endswith(MESH_EXTENSIONS)


def _walk(folder: str) -> list[str]:
    found = []
    for root, dirs, files in os.walk(folder, followlinks=False):
        dirs[:] = sorted(d for d in dirs if not d.startswith("."))
        found += [os.path.join(root, f) for f in sorted(files) if _is_mesh(f) and not f.startswith(".")]
    return found


def _expand(item: str) -> list[tuple[str, str]]:
    """(path, root) pairs: the outputs of ``path`` mirror ``relpath(path, root)``."""
    if os.path.isdir(item):
        found = _walk(item)
        if not found:
            warnings.warn(f"{item}: no mesh files ({', '.join(MESH_EXTENSIONS)}) in this folder",
                          UVToolWarning, stacklevel=3)
        return [(p, item) for p in found]
    if any(ch in item for ch in "*?["):
        matches = sorted(glob.glob(item, recursive=True))
        if not matches:
            raise UVToolError(f"{item}: the pattern matches no file")
        out = []
        for m in matches:
            out += _expand(m) if os.path.isdir(m) else [(m, os.path.dirname(m) or ".")] if _is_mesh(m) else []
        return out
    if not os.path.exists(item):
        raise UVToolError(f"{item}: no such file or folder")
    if not _is_mesh(item):
        raise UVToolError(f"{item}: not a mesh file (extensions: {', '.join(MESH_EXTENSIONS)})")
    return [(item, os.path.dirname(item) or ".")]


def _list_file(path: str) -> list[str]:
    try:
        with open(path) as fh:
            return [ln.strip() for ln in fh if ln.strip() and not ln.lstrip().startswith("#")]
    except OSError as exc:
        raise UVToolError(f"{path}: cannot read the list ({exc.strerror})") from None


def find_assets(inputs: list[str] | tuple[str, ...], stdin=None) -> list[Asset]:
    """Expand the batch's INPUTS into assets, in a stable order, without duplicates.

    Parameters
    ----------
    inputs : sequence of str
        Files, folders (searched recursively for every readable mesh
        extension, hidden entries skipped), glob patterns, ``@list.txt`` (one
        path a line) or ``-`` (paths on ``stdin``).

    Returns
    -------
    list of Asset
        A file named directly mirrors to its own name; one found in a folder
        to its path below that folder. Two inputs that resolve to one file
        are one asset (a warning names the duplicates); two different files
        that would mirror to the same output folder get distinct ones.

    Raises
    ------
    UVToolError
        For a missing path, a file that is not a mesh, a pattern that matches
        nothing, or when nothing is left to process.
    """
    items: list[str] = []
    for item in inputs:
        if item == "-":
            items += [ln.strip() for ln in (stdin or sys.stdin) if ln.strip()]
        elif item.startswith("@"):
            items += _list_file(item[1:])
        else:
            items.append(item)
    seen: dict[str, str] = {}
    taken: set[str] = set()
    assets, duplicates = [], []
    for item in items:
        for path, root in _expand(item):
            real = os.path.realpath(path)
            if real in seen:
                duplicates.append(path)
                continue
            seen[real] = path
            rel = os.path.normpath(os.path.relpath(path, root))
            base, k = rel, 2
            while rel in taken:  # the same relative path under two roots
                rel = f"{base}~{k}"
                k += 1
            taken.add(rel)
            assets.append(Asset(os.path.abspath(path), rel))
    if duplicates:
        shown = ", ".join(duplicates[:5]) + (f" and {len(duplicates) - 5} more" if len(duplicates) > 5 else "")
        warnings.warn(f"{len(duplicates)} input(s) name a file already in the batch, processed once: {shown}",
                      UVToolWarning, stacklevel=2)
    if not assets:
        raise UVToolError("no mesh files to process in the inputs given")
    return assets
