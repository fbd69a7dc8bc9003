"""The corner bundle's per-frame, per-camera block sums (core/solve/bundle_linear.py).

The variance components' redundancies from the blocks are held to the sparse products of
``variance.group_redundancy`` (to 1e-9), and a linearised fold to a Gauss-Newton step formed from the
sparse Jacobian of the rows kept, in five configurations (rig, view errors, 4-DOF height, systematic).
"""

from __future__ import annotations

import numpy as np
import pytest

from handeye_cli.core.chain import perturb
from handeye_cli.core.solve.bundle_jacobian import linearise
from handeye_cli.core.solve.bundle_linear import block_sums, linearised_refit, redundancies, sigmas_of
from handeye_cli.core.solve.bundle_lm import arrow_covariance
from handeye_cli.core.solve.variance import group_redundancy
from tests.core.test_bundle_jacobian import CONFIGURATIONS, _captured_problem


def _weighted(problem) -> np.ndarray:
    """Frame weights with one frame down-weighted and one dropped (the robust loss's outcome)."""
    w = np.ones(problem.n)
    w[1], w[3] = 0.4, 0.0
    problem.frame_weight = w
    return w


@pytest.mark.parametrize("name", sorted(CONFIGURATIONS))
def test_block_redundancies_equal_the_sparse_products(monkeypatch, name):
    problem, x0, sigmas, _, _ = _captured_problem(monkeypatch, name)
    w = _weighted(problem)
    rng = np.random.default_rng(1)
    x = x0 + 1e-4 * rng.normal(size=x0.size)  # away from the start: the residuals are not 0
    lin = linearise(problem, x, sigmas, "linear", 1.0)
    J = lin.sparse()
    ref = group_redundancy(J, arrow_covariance(problem, J), problem.groups(), problem.row_weights_for(w))
    ours = redundancies(block_sums(lin, w))
    assert set(ours) == set(ref)
    for g in ref:
        assert ours[g] == pytest.approx(ref[g], rel=1e-9, abs=1e-9), g
    if problem.dof == 6:  # they add up to the degrees of freedom, less the dropped frame's prior rows
        assert sum(ours.values()) == pytest.approx(problem.n_res - problem.n_par - problem.k_dof, abs=1e-6)


@pytest.mark.parametrize(
    "name", ["eye_to_hand_4dof", "stereo_rig_view_errors", "4dof_view_errors_systematic"]
)
def test_a_linearised_fold_is_the_gauss_newton_step_on_the_rows_kept(monkeypatch, name):
    """Fixed sigmas: the fold's X and Y are those of ``-pinv(J_kept) r_kept`` from the sparse Jacobian."""
    problem, x0, sigmas, _, _ = _captured_problem(monkeypatch, name)
    w = _weighted(problem)
    lin = linearise(problem, x0, sigmas, "linear", 1.0)
    J, r = lin.sparse().toarray(), lin.r
    left_out = [0, 2]
    keep = np.setdiff1d(np.arange(problem.n), left_out)
    rows = np.ones(problem.n_res, bool)
    for k, d in enumerate(problem.data):
        rows[problem.corner_rows[k]] &= ~np.isin(np.repeat(d.frame, 2), left_out)
    prior = problem.i_prior + problem.k_dof * np.asarray(left_out)[:, None] + np.arange(problem.k_dof)
    rows[prior.ravel()] = False
    for k, frames in enumerate(problem.view_frames):  # the left-out frames' view priors
        for j, f in enumerate(frames):
            if f in left_out and problem.n_views:
                v = problem.view_start[k] + j
                rows[problem.i_vprior + 6 * v : problem.i_vprior + 6 * v + 6] = False
    Jk = J[rows]
    cols = np.flatnonzero(np.any(Jk != 0, axis=0))  # the left-out frames' own parameters drop out
    step = np.zeros(problem.n_par)
    step[cols] = -np.linalg.lstsq(Jk[:, cols], r[rows], rcond=None)[0]
    X, Y = linearised_refit(block_sums(lin, w), x0, sigmas_of(problem, sigmas), keep, estimate_noise=False)
    np.testing.assert_allclose(X, perturb(problem.X0, (x0 + step)[:6]), atol=1e-10)
    np.testing.assert_allclose(Y, perturb(problem.Y0, (x0 + step)[6:12]), atol=1e-10)
    assert np.max(np.abs(step[:12])) > 1e-6  # leaving the frames out moved X and Y


def test_a_linearised_fold_re_estimates_the_noise(monkeypatch):
    """Nothing left out, fixed sigmas: the full problem's own Gauss-Newton step; a fold that re-estimates
    its noise (from the start's sigmas, which the data do not fit) lands elsewhere than one that does not."""
    problem, x0, sigmas, _, _ = _captured_problem(monkeypatch, "eye_in_hand_6dof")
    w = np.ones(problem.n)
    lin = linearise(problem, x0, sigmas, "linear", 1.0)
    sums = block_sums(lin, w)
    sig = sigmas_of(problem, sigmas)
    everything = np.arange(problem.n)
    X, Y = linearised_refit(sums, x0, sig, everything, estimate_noise=False)
    g = -np.linalg.lstsq(lin.sparse().toarray(), lin.r, rcond=None)[0]  # the full problem's own GN step
    np.testing.assert_allclose(X, perturb(problem.X0, (x0 + g)[:6]), atol=1e-10)
    keep = everything[2:]
    fixed = linearised_refit(sums, x0, sig, keep, estimate_noise=False)
    free = linearised_refit(sums, x0, sig, keep, estimate_noise=True)
    assert not np.allclose(fixed[0], free[0], atol=1e-9)  # the sigmas moved, and X with them
