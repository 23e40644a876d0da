"""core/blas_threads: the BLAS thread cap holds inside the block, is restored after it
(also when the block raises, and only by the last of nested blocks), and leaves
numpy's batched solves unchanged."""
from __future__ import annotations

import numpy as np
import pytest

from threeline.core.blas_threads import blas_threads, current_blas_threads


def _solve():
    rng = np.random.default_rng(1)
    A = rng.normal(size=(2000, 3, 3))
    N = A @ A.transpose(0, 2, 1) + np.eye(3)
    return np.linalg.solve(N, rng.normal(size=(2000, 3, 1)))


def test_cap_holds_inside_and_is_restored():
    before = current_blas_threads()
    if before is None:
        pytest.skip("no OpenBLAS loaded in this process (the cap is a no-op)")
    reference = _solve()
    with blas_threads(1):
        assert current_blas_threads() == 1
        with blas_threads(1):
            assert current_blas_threads() == 1
        assert current_blas_threads() == 1          # the inner block does not restore
        assert np.allclose(_solve(), reference, rtol=1e-12)
    assert current_blas_threads() == before
    with pytest.raises(RuntimeError):
        with blas_threads(1):
            raise RuntimeError("boom")
    assert current_blas_threads() == before
