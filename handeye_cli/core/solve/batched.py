"""Batched linear algebra on stacks of small matrices, elementwise over the stack (numpy in, numpy out).

``np.linalg`` treats a stack of 100,000 6 x 6 matrices one LAPACK call at a time; written element by
element over the stack, each operation is one vectorised pass over every matrix at once.
"""

from __future__ import annotations

from typing import Any

import numpy as np

#: Poses inverted together by :func:`spd_inverse` (a block of 6 x 6 x 8,192 doubles stays in the cache).
_INVERSE_BLOCK = 8192


def spd_inverse(S: np.ndarray) -> np.ndarray:
    """``inv(S_i)`` of a stack of symmetric positive-definite matrices (N, k, k), by Cholesky, elementwise over
    the poses (three times faster than ``np.linalg.inv`` at k = 6, and symmetric); ``np.linalg.inv`` of the
    stack when one is not positive definite."""
    n = S.shape[0]
    out = np.empty_like(S, dtype=float)
    for start in range(0, n, _INVERSE_BLOCK):
        A = np.ascontiguousarray(np.moveaxis(S[start : start + _INVERSE_BLOCK], 0, -1))  # (k, k, block)
        inv = _cholesky_inverse(A)
        if inv is None:
            Pw = np.linalg.inv(S)
            return np.asarray(0.5 * (Pw + np.swapaxes(Pw, 1, 2)))
        out[start : start + _INVERSE_BLOCK] = np.moveaxis(inv, -1, 0)
    return out


def _cholesky_inverse(A: np.ndarray) -> np.ndarray | None:
    """``inv(A)`` of (k, k, m) matrices laid out element by element: ``S = L L^T``, ``W = inv(L)``,
    ``inv(S) = W^T W``; None when one is not positive definite."""
    k = A.shape[0]
    L: list[list[Any]] = [[None] * k for _ in range(k)]  # L[j][j] holds 1 / L_jj
    for j in range(k):
        d = A[j, j] - sum(L[j][m] * L[j][m] for m in range(j))
        if not np.all(d > 0):
            return None
        L[j][j] = 1.0 / np.sqrt(d)
        for i in range(j + 1, k):
            L[i][j] = (A[i, j] - sum(L[i][m] * L[j][m] for m in range(j))) * L[j][j]
    W: list[list[Any]] = [[None] * k for _ in range(k)]
    for i in range(k):
        W[i][i] = L[i][i]
        for j in range(i):
            W[i][j] = -L[i][i] * sum(L[i][m] * W[m][j] for m in range(j, i))
    out = np.empty_like(A)
    for i in range(k):
        for j in range(i + 1):
            out[i, j] = out[j, i] = sum(W[m][i] * W[m][j] for m in range(i, k))
    return out
