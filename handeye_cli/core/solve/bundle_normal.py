"""``inv(J^T J)`` of the corner bundle through its block-arrow structure (docs/noise-estimation.md).

The bundle's parameters are a few global ones (X, Y, rig, systematic: ``g`` of them) and, per frame,
local ones (the robot correction and the per-view pose corrections) that no row of another frame
sees. ``N = J^T J`` is then block-arrow shaped: a dense ``g x g`` corner, a dense ``g x L`` border
and a block-diagonal ``L x L`` rest. Its inverse follows from the Schur complement
``S = N_gg - sum_b N_gb inv(N_bb) N_bg``:

    cov_gg = inv(S),  cov_gb = -cov_gg W_b,  cov_bb = inv(N_bb) + W_b^T cov_gg W_b,
    W_b = N_gb inv(N_bb),

at ``O(n b^3 + g^3)`` instead of the ``O((g + L)^3)`` of a dense inverse (a 200-pose session has
~2400 parameters). Only the entries on the arrow pattern are formed (blocks of different frames
are not); that is all the covariance report and the variance components' redundancies
``n_g - sum(cov * J_g^T J_g)`` read, since ``J_g^T J_g`` has no entry between two frames.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from handeye_cli.errors import UnsolvableError

#: ``J^T J`` whose smallest eigenvalue is below this fraction of the largest is singular.
SINGULAR_RTOL = 1e-14

SINGULAR_MESSAGE = (
    "bundle: J^T J is singular; a direction of X or Y is unobservable "
    "(4-DOF: give the height; rig: every camera must see the board)"
)


def arrow_inverse(J: Any, n_global: int, blocks: Sequence[np.ndarray]) -> Any:
    """``inv(J^T J)`` on the block-arrow pattern, as a scipy CSR matrix.

    Parameters
    ----------
    J : scipy sparse matrix, shape (m, n)
        Jacobian; columns ``[0, n_global)`` global, the rest in ``blocks``.
    n_global : int
        Number of global columns (the first ones).
    blocks : sequence of ndarray of int
        Column indices (``>= n_global``) of each local block; together every local column once.

    Returns
    -------
    scipy.sparse.csr_matrix, shape (n, n)
        The inverse's entries on the pattern (global rows and columns, and each block's own square);
        zero elsewhere.

    Raises
    ------
    UnsolvableError
        ``J^T J`` singular (smallest eigenvalue of the Schur complement or of a block below
        ``SINGULAR_RTOL`` times the largest).
    """
    from scipy.sparse import coo_matrix, csr_matrix

    J = csr_matrix(J)
    n = J.shape[1]
    g = n_global
    N = (J.T @ J).tocsr()
    Ngg = N[:g, :g].toarray()
    NgL = N[:g, g:].toarray()
    N_LL = N[g:, g:].tocsr()
    S = Ngg.copy()
    inv_blocks, W_blocks = [], []
    largest = float(np.max(np.abs(N.diagonal()))) if n else 0.0
    blocks = [np.asarray(idx, dtype=int) for idx in blocks if len(idx)]
    for idx in blocks:
        loc = idx - g
        Nbb = N_LL[loc][:, loc].toarray()
        eig = np.linalg.eigvalsh(Nbb)
        if not eig[0] > SINGULAR_RTOL * max(largest, eig[-1]):
            raise UnsolvableError(SINGULAR_MESSAGE)
        inv_b = np.linalg.inv(Nbb)
        W = NgL[:, loc] @ inv_b
        S -= W @ NgL[:, loc].T
        inv_blocks.append(inv_b)
        W_blocks.append(W)
    eig = np.linalg.eigvalsh(S)
    if not eig[0] > SINGULAR_RTOL * max(largest, eig[-1]):
        raise UnsolvableError(SINGULAR_MESSAGE)
    cov_gg = np.linalg.inv(S)
    cov_gg = 0.5 * (cov_gg + cov_gg.T)
    rows, cols, vals = [], [], []
    gi = np.arange(g)
    rows.append(np.repeat(gi, g))
    cols.append(np.tile(gi, g))
    vals.append(cov_gg.ravel())
    for idx, inv_b, W in zip(blocks, inv_blocks, W_blocks, strict=True):
        idx = np.asarray(idx)
        cov_gb = -cov_gg @ W  # (g, b)
        cov_bb = inv_b + W.T @ cov_gg @ W
        rows += [np.repeat(gi, idx.size), np.repeat(idx, g), np.repeat(idx, idx.size)]
        cols += [np.tile(idx, g), np.tile(gi, idx.size), np.tile(idx, idx.size)]
        vals += [cov_gb.ravel(), cov_gb.T.ravel(), cov_bb.ravel()]
    return coo_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n)
    ).tocsr()
