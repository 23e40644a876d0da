"""core/linalg.py: batched symmetric 3x3 inverses against LAPACK, including the
ill-conditioned blocks that fall back to it."""
import numpy as np

from threeline.core.linalg import inverse_sym3


def test_inverse_sym3_matches_lapack_and_handles_singular_blocks():
    rng = np.random.default_rng(3)
    B = rng.normal(size=(500, 3, 3))
    D = B @ B.transpose(0, 2, 1) + 1e-3 * np.eye(3)
    D[7] = np.outer([1.0, 2.0, 3.0], [1.0, 2.0, 3.0])          # rank 1: pseudo-inverse
    D[8] = np.diag([1.0, 1e-12, 1.0])                          # ill-conditioned: LAPACK
    inv = inverse_sym3(D)
    ok = np.ones(500, bool)
    ok[[7, 8]] = False
    assert np.allclose(inv[ok], np.linalg.inv(D[ok]), rtol=1e-8, atol=1e-10)
    assert np.allclose(inv[7], np.linalg.pinv(D[7]))
    assert np.allclose(inv[8] @ D[8], np.eye(3), atol=1e-6)
    assert np.allclose(inv, inv.transpose(0, 2, 1), atol=1e-8 * np.abs(inv).max())
