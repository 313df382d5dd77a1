"""One BLAS thread for uvtool's own work.

uvtool's dense linear algebra is small (Delaunay barycentric transforms, 2x2
and 3x3 systems, a chart's principal axes), so threaded BLAS gains it nothing,
and OpenBLAS's spinning threads cost it many times over whenever other work
keeps the cores busy: scipy's ``Delaunay.transform`` for 1,000 points took
0.005 s alone and 1.6-15 s beside one busy process, which made an ``unwrap
auto`` of 327k faces take 76 s instead of 7.6 s. The CLI sets
``OPENBLAS_NUM_THREADS=1`` before numpy loads (uvtool.cli.main); library calls
of the stages that use BLAS go through :func:`one_blas_thread`, which limits
the BLAS libraries numpy and scipy load for the call's duration (threadpoolctl,
0.6 ms; a library loaded later would escape it, hence scipy's is loaded first).
"""

from __future__ import annotations

import functools

__all__ = ["one_blas_thread"]


def one_blas_thread(fn):
    """Run ``fn`` with the process's BLAS limited to one thread (restored after)."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        import scipy.linalg  # noqa: F401 (scipy's own OpenBLAS: loaded now, so the limit reaches it too)
        from threadpoolctl import threadpool_limits

        with threadpool_limits(limits=1, user_api="blas"):
            return fn(*args, **kwargs)

    return wrapper
