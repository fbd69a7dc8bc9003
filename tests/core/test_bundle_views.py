"""The corner bundle's block-arrow inverse and its optional per-view pose-error unknowns.

docs/noise-estimation.md#per-view-pose-errors. Data from the session simulator, as in
tests/core/test_bundle.py (chessboard 7 x 6 inner corners, 640 x 480 camera, 12 poses).
"""

from __future__ import annotations

import numpy as np
import pytest

from handeye_cli.core import se3
from handeye_cli.core.solve.bundle_normal import arrow_inverse
from handeye_cli.errors import UnsolvableError
from tests.core.test_bundle import NOISE_FREE, left_error, record


def _random_arrow(rng, n_global=5, sizes=(3, 4, 0, 6)):
    """A tall random Jacobian whose rows see the globals and one block each."""
    from scipy.sparse import csr_matrix

    n = n_global + sum(sizes)
    starts = n_global + np.concatenate([[0], np.cumsum(sizes)])
    rows = []
    for b, size in enumerate(sizes):
        for _ in range(3 * size + 4):
            r = np.zeros(n)
            r[:n_global] = rng.normal(size=n_global)
            r[starts[b] : starts[b + 1]] = rng.normal(size=size)
            rows.append(r)
    blocks = [np.arange(starts[b], starts[b + 1]) for b in range(len(sizes))]
    return csr_matrix(np.array(rows)), n_global, blocks


def test_arrow_inverse_matches_the_dense_inverse_on_its_pattern():
    rng = np.random.default_rng(3)
    J, g, blocks = _random_arrow(rng)
    dense = np.linalg.inv((J.T @ J).toarray())
    cov = arrow_inverse(J, g, blocks).toarray()
    mask = np.zeros_like(dense, dtype=bool)
    mask[:g, :] = mask[:, :g] = True
    for b in blocks:
        mask[np.ix_(b, b)] = True
    assert np.allclose(cov[mask], dense[mask], rtol=1e-9, atol=1e-12 * np.abs(dense).max())
    assert np.all(cov[~mask] == 0.0)  # blocks of different frames are not formed


def test_arrow_inverse_refuses_a_singular_normal_matrix():
    rng = np.random.default_rng(4)
    J, g, blocks = _random_arrow(rng)
    J = J.tolil()
    J[:, 1] = 0.0  # a global direction no row sees
    with pytest.raises(UnsolvableError, match="singular"):
        arrow_inverse(J.tocsr(), g, blocks)


@pytest.mark.parametrize("case", ["eye_in_hand_6dof", "eye_to_hand_4dof"])
def test_noise_free_with_view_errors_recovers_the_truth(case):
    """Noise-free corners and robot: the view corrections stay 0 and X, Y are exact to 1e-9."""
    rec = record(case, 5, errors=NOISE_FREE, height_noise=False)
    X_true, Y_true = rec.scenario.X, rec.scenario.Y
    start = se3.make_T(se3.matrix_from_rotvec([0.01, -0.02, 0.015]) @ X_true[:3, :3], X_true[:3, 3] + 0.003)
    r = rec.bundle(X0=start, Y0=Y_true, view_errors=True, corner_sigma_px=None, estimate_noise=True)
    assert np.max(np.abs(left_error(r.X, X_true))) < 1e-9
    assert np.max(np.abs(left_error(r.Y, Y_true))) < 1e-9
    assert {"cam_rad", "cam_m"} <= set(r.noise.sigmas)


def test_consistent_views_leave_the_answer_where_the_model_without_them_puts_it():
    """Simulated corners without per-view errors: the per-view sigma comes out far below the corners'
    own PnP sigma (its start), and X moves by a small fraction of its 1-sigma."""
    rec = record("eye_in_hand_6dof", 11)
    plain = rec.bundle(estimate_noise=True, corner_sigma_px=None)
    views = rec.bundle(estimate_noise=True, corner_sigma_px=None, view_errors=True)
    n = views.noise
    assert n.sigmas["cam_rad"] < 0.5 * n.given["cam_rad"] and n.sigmas["cam_m"] < 0.5 * n.given["cam_m"], n
    moved = left_error(views.X, plain.X)
    sd = np.sqrt(np.diag(plain.covariance)[:6])
    assert np.max(np.abs(moved) / sd) < 0.5, moved / sd
    ratio = np.sqrt(np.diag(views.covariance)[:6]) / sd
    assert np.all((ratio > 0.8) & (ratio < 1.5)), ratio


def test_injected_per_view_board_errors_are_found_by_their_variance_component():
    """Every view's corners are simulated from a board pose perturbed by 0.2 deg / 0.5 mm (in camera axes,
    about the board's origin: the model's own parametrisation): the estimated per-view sigma is of that
    size (measured 0.27 deg on this seed, from a start of 0.24 deg) and checked by the data.

    Not asserted: NEES. Measured on 2 seeds, 6-D NEES of X 16.5 and 7.8 without the view terms, 17.9 and
    5.1 with them (expected 6): see docs/noise-estimation.md#per-view-pose-errors.
    """
    rec = record("eye_in_hand_6dof", 21)
    rng = np.random.default_rng(22)
    cam = rec.scenario.cameras[0]
    obj = rec.scenario.board.object_points()
    sigma_rad, sigma_m = np.radians(0.2), 0.5e-3
    obs = []
    for row in rec.observations:
        o = dict(row[0])
        d = np.r_[sigma_rad * rng.normal(size=3), sigma_m * rng.normal(size=3)]
        C = o["cam_T_target"]
        C_err = se3.make_T(se3.matrix_from_rotvec(d[:3]) @ C[:3, :3], C[:3, 3] + d[3:])
        uv = cam.project(se3.apply_T(C_err, obj[o["point_ids"]]))
        o["corners_px"] = uv + 0.3 * rng.normal(size=uv.shape)
        obs.append([o])
    rec = type(rec)(rec.scenario, rec.base_T_flange, obs, rec.cam_T_target, rec.constraint)
    views = rec.bundle(estimate_noise=True, corner_sigma_px=None, view_errors=True)
    n = views.noise
    est_deg, est_mm = np.degrees(n.sigmas["cam_rad"]), 1e3 * n.sigmas["cam_m"]
    assert 0.08 < est_deg < 0.4 and 0.2 < est_mm < 1.0, (est_deg, est_mm, n)
    assert n.estimated["cam_rad"] and n.estimated["cam_m"], n
    assert abs(n.sigmas["corner_px.cam0"] - 0.3) < 0.03  # the corners' own noise stays apart
