"""The radix argsort (uvtool.radix) against numpy's stable argsort."""

import numpy as np
import pytest

from uvtool.radix import stable_argsort


@pytest.mark.parametrize("kind", ["normal", "few values", "specials", "part and angle", "tiny to huge"])
def test_stable_argsort_is_numpys_stable_argsort(kind):
    """Ties (many), signed zeros (equal, so in index order), infinities, subnormals and
    magnitudes from 1e-300 to 1e300, against np.argsort(kind="stable"): the same permutation."""
    rng = np.random.default_rng(len(kind))
    for n in (0, 1, 2, 17, 1000, 70_000):
        if kind == "normal":
            k = rng.normal(size=n)
        elif kind == "few values":
            k = rng.integers(-5, 5, n).astype(float)
        elif kind == "specials":
            k = rng.choice([0.0, -0.0, np.inf, -np.inf, 5e-324, -5e-324, 1.0, -1.0], n)
        elif kind == "part and angle":
            k = rng.integers(0, 50, n) * 256.0 + rng.integers(0, 360, n) * 0.5
        else:
            k = rng.choice([-1.0, 1.0], n) * np.abs(rng.normal(size=n)) * 10.0 ** rng.integers(-300, 300, n)
        got = stable_argsort(k)
        assert got.dtype == np.int64
        np.testing.assert_array_equal(got, np.argsort(k, kind="stable"))


def test_stable_argsort_with_nans_is_numpys():
    k = np.array([3.0, np.nan, -1.0, -np.nan, 3.0, 0.0])
    np.testing.assert_array_equal(stable_argsort(k), np.argsort(k, kind="stable"))
