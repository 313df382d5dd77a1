"""The per-face table of an analysis (``uvtool analyze --per-face``), encoded as CSV or NPZ."""

from __future__ import annotations

import io

import numpy as np

__all__ = ["encode_per_face"]


def encode_per_face(columns: dict, fmt: str) -> bytes:
    """Encode per-face columns as a table.

    Parameters
    ----------
    columns : dict of str -> (m,) array
        :attr:`uvtool.metrics.Analysis.per_face`.
    fmt : {"csv", "npz"}
        CSV: a ``face`` column, then one column per name; integers and
        booleans as integers, floats with 17 significant digits (exact).
        NPZ: one compressed array per name.

    Returns
    -------
    bytes
    """
    if fmt == "npz":
        buf = io.BytesIO()
        np.savez_compressed(buf, **columns)
        return buf.getvalue()
    if fmt != "csv":
        raise ValueError(f"per-face tables are csv or npz, not {fmt!r}")
    names = list(columns)
    table = np.column_stack([np.asarray(columns[n], dtype=np.float64) for n in names])
    text = io.StringIO()
    text.write("face," + ",".join(names) + "\n")
    ints = {n for n in names if np.asarray(columns[n]).dtype.kind in "biu"}
    fmts = ["%d"] + ["%d" if n in ints else "%.17g" for n in names]
    np.savetxt(text, np.column_stack([np.arange(len(table)), table]), fmt=fmts, delimiter=",")
    return text.getvalue().encode()
