"""The corner bundle's analytic Jacobian and its Levenberg-Marquardt solver (docs/bundle-speed.md).

Every derivative is held to central differences of the residual it differentiates (the bundle's own
``Problem.residuals``, ``CameraModel.project``, ``robust_residual``); the solver to scipy's
``least_squares`` on the same problem, from a start away from the answer.
"""

from __future__ import annotations

import numpy as np
import pytest

import handeye_cli.core.solve.bundle as bundle_module
from handeye_cli.core import se3
from handeye_cli.core.camera import CameraModel
from handeye_cli.core.solve.bundle_jacobian import (
    left_jacobian,
    linearise,
    projection_jacobian,
    robust_derivative,
)
from handeye_cli.core.solve.bundle_lm import arrow_covariance, levenberg_marquardt
from handeye_cli.core.solve.bundle_normal import arrow_inverse
from handeye_cli.core.solve.bundle_problem import minimise_scipy
from handeye_cli.core.solve.variance import robust_residual
from tests.core.test_bundle import CAMERAS, record

LOSSES = ("linear", "huber", "soft_l1", "cauchy")
#: Richardson-extrapolated central differences: truncation O(h^4), round-off ~eps/h, both below 1e-8
#: relative at these steps (measured: 1e-10 to 1e-9 on the linear loss).
JAC_RTOL = 1e-6

CONFIGURATIONS = {
    "eye_in_hand_6dof": ("eye_in_hand_6dof", {}, None),
    "eye_to_hand_4dof": ("eye_to_hand_4dof", {}, None),
    "stereo_rig_view_errors": (
        "eye_in_hand_6dof",
        {"view_errors": True, "estimate_rig": True},
        CAMERAS[:2],
    ),
    "4dof_view_errors_systematic": (
        "eye_to_hand_4dof",
        {"view_errors": True, "systematic": "scale+yaw_scale"},
        None,
    ),
    "stereo_affine": ("eye_in_hand_6dof", {"systematic": "affine"}, CAMERAS[:2]),
}


def _captured_problem(monkeypatch, name: str):
    """The bundle's Problem, start and sigmas, as ``bundle_adjust`` hands them to its first solve."""
    case, kwargs, cameras = CONFIGURATIONS[name]
    rec = record(case, 0, cameras=cameras)
    seen = {}
    real = bundle_module.minimise

    def spy(problem, x0, sigmas, loss, f_scale, sparsity, distance_m):
        seen.setdefault("args", (problem, x0, sigmas, sparsity, distance_m))
        return real(problem, x0, sigmas, loss, f_scale, sparsity, distance_m)

    monkeypatch.setattr(bundle_module, "minimise", spy)
    rec.bundle(**kwargs)
    problem, x0, sigmas, sparsity, distance_m = seen["args"]
    return problem, x0, tuple(np.asarray(s, dtype=float) for s in sigmas), sparsity, distance_m


def _central_jacobian(f, p: np.ndarray, steps: np.ndarray) -> np.ndarray:
    """Central differences with one Richardson step: ``(4 D(h / 2) - D(h)) / 3``, truncation O(h^4)."""
    cols = []
    for j in range(p.size):
        d = []
        for h in (steps[j], 0.5 * steps[j]):
            e = np.zeros(p.size)
            e[j] = h
            d.append((f(p + e) - f(p - e)) / (2 * h))
        cols.append((4 * d[1] - d[0]) / 3)
    return np.stack(cols, axis=1)


@pytest.mark.parametrize("name", sorted(CONFIGURATIONS))
def test_analytic_jacobian_matches_central_differences(monkeypatch, name):
    problem, x0, sigmas, sparsity, distance_m = _captured_problem(monkeypatch, name)
    rng = np.random.default_rng(7)
    scale = problem.x_scale(distance_m, sigmas[1], sigmas[2])
    # away from the start: every perturbation non-zero, so J_l(w) != I and the view corrections turn
    p = x0 + 0.3 * scale * rng.normal(size=x0.size)
    # some frames down-weighted: their prior rows carry sqrt(w)
    problem.frame_weight = rng.uniform(0.2, 1.0, problem.n)
    # the chain under the plain loss, and under a smooth robust one (each loss's own derivative is
    # held to differences in test_robust_derivative_matches_central_differences)
    for loss in ("linear", "cauchy"):

        def f(q, loss=loss):
            return robust_residual(problem.residuals(q, *sigmas), loss, 1.0)

        lin = linearise(problem, p, sigmas, loss, 1.0)
        np.testing.assert_allclose(lin.r, f(p), rtol=1e-12, atol=1e-12)
        J = lin.sparse().toarray()
        J_num = _central_jacobian(f, p, 1e-3 * scale)
        err = np.max(np.abs(J - J_num), axis=0) / np.max(np.abs(J_num), axis=0)
        assert np.all(err < JAC_RTOL), (loss, int(err.argmax()), float(err.max()))
        # the analytic entries lie on the bundle's sparsity pattern
        assert not np.any(J[sparsity.toarray() == 0])
    problem.frame_weight = np.ones(problem.n)


@pytest.mark.parametrize("model", ["plumb_bob", "rational_polynomial", "thin_prism", "equidistant", "none"])
def test_projection_jacobian_matches_central_differences(model):
    dist = {
        "plumb_bob": [-0.12, 0.09, 2e-4, 4e-4, -0.02],
        "rational_polynomial": [-0.1, 0.05, 1e-4, -2e-4, 0.01, 0.02, -0.01, 0.005],
        "thin_prism": [-0.1, 0.05, 1e-4, -2e-4, 0.01, 0.02, -0.01, 0.005, 1e-3, -2e-3, 5e-4, 1e-3],
        "equidistant": [0.05, -0.01, 0.002, -0.0005],
        "none": [],
    }[model]
    cam = CameraModel(
        camera_id="cam0",
        width_px=1280,
        height_px=960,
        K=np.array([[1000.0, 0, 640.0], [0, 990.0, 480.0], [0, 0, 1]]),
        dist=np.array(dist),
        distortion_model=model,
    )
    rng = np.random.default_rng(3)
    q = np.column_stack([rng.uniform(-0.3, 0.3, 50), rng.uniform(-0.2, 0.2, 50), rng.uniform(0.4, 1.5, 50)])
    q[0] = [0.0, 0.0, 0.8]  # on the optical axis
    uv, D = projection_jacobian(cam, q)
    np.testing.assert_allclose(uv, cam.project(q), rtol=0, atol=1e-9)
    h = 1e-6
    for a in range(3):
        e = np.zeros(3)
        e[a] = h
        num = (cam.project(q + e) - cam.project(q - e)) / (2 * h)
        np.testing.assert_allclose(D[:, :, a], num, rtol=1e-6, atol=1e-3)  # px/m; entries ~1e3


def test_left_jacobian_is_the_first_order_of_exp():
    rng = np.random.default_rng(5)
    for w in [rng.normal(size=3), 1e-7 * rng.normal(size=3), np.array([0.0, 0.0, 3.0]), np.zeros(3)]:
        e = 1e-7 * rng.normal(size=3)
        left = se3.matrix_from_rotvec(w + e) @ se3.matrix_from_rotvec(w).T
        np.testing.assert_allclose(se3.rotvec_from_matrix(left), left_jacobian(w) @ e, rtol=1e-5, atol=1e-17)


def test_robust_derivative_matches_central_differences():
    r = np.linspace(-8, 8, 160)
    # away from huber's bend (its second derivative jumps there) and from 0, where soft_l1's
    # 2 (sqrt(1 + z) - 1) loses its digits to cancellation at z ~ h^2
    r = r[(np.abs(np.abs(r) - 1.5) > 1e-3) & (np.abs(r) > 1e-2)]
    h = 1e-6
    for loss in LOSSES:
        num = (robust_residual(r + h, loss, 1.5) - robust_residual(r - h, loss, 1.5)) / (2 * h)
        np.testing.assert_allclose(robust_derivative(r, loss, 1.5), num, rtol=1e-7, atol=1e-9)
        # every loss is the identity to first order at 0
        np.testing.assert_allclose(
            robust_derivative(np.array([0.0, 1e-9, -1e-9]), loss, 1.5), 1.0, rtol=1e-12
        )


@pytest.mark.parametrize(
    "name", ["eye_in_hand_6dof", "stereo_rig_view_errors", "4dof_view_errors_systematic"]
)
def test_levenberg_marquardt_reaches_scipys_minimum_from_a_start_away_from_it(monkeypatch, name):
    problem, x0, sigmas, sparsity, distance_m = _captured_problem(monkeypatch, name)
    rng = np.random.default_rng(11)
    x_scale = problem.x_scale(distance_m, sigmas[1], sigmas[2])
    # 20 mm and ~1 deg (at the board's distance) off in X and Y, the robot corrections at 5 sigma
    start = x0 + 20.0 * x_scale * rng.normal(size=x0.size)
    start[problem.i_rob :] = x0[problem.i_rob :] + 5.0 * x_scale[problem.i_rob :] * rng.normal(
        size=x0.size - problem.i_rob
    )
    ours = levenberg_marquardt(problem, start, sigmas, "huber", 3.0, x_scale)
    ref = minimise_scipy(problem, start, sigmas, "huber", 3.0, sparsity, distance_m)
    assert ours.status > 0 and ref.status > 0
    assert ours.cost <= ref.cost * (1 + 1e-9)
    assert abs(ours.cost - ref.cost) < 1e-7 * ref.cost
    cov = arrow_covariance(problem, ours.jac)  # from the solver's own blocks of J^T J
    ref_cov = arrow_inverse(ours.jac, problem.i_rob, problem.local_blocks())
    assert abs(cov - ref_cov).max() < 1e-9 * abs(ref_cov).max()
    sd = np.sqrt(cov.diagonal()[: problem.i_rob])
    # the same minimum: global parameters within a thousandth of their sigma
    assert np.max(np.abs(ours.x[: problem.i_rob] - ref.x[: problem.i_rob]) / sd) < 1e-3
    assert np.max(np.abs(ours.x - x0)) > 0  # it moved from the start
    assert np.max(np.abs(start[:12] - ref.x[:12]) / sd[:12]) > 10  # and the start was far
    np.testing.assert_allclose(ours.fun, robust_residual(problem.residuals(ours.x, *sigmas), "huber", 3.0))


@pytest.mark.parametrize("name", ["eye_to_hand_4dof", "stereo_rig_view_errors"])
def test_arrow_covariance_equals_arrow_inverse(monkeypatch, name):
    problem, x0, sigmas, _, _ = _captured_problem(monkeypatch, name)
    J = linearise(problem, x0, sigmas, "linear", 1.0).sparse()
    ours = arrow_covariance(problem, J)
    ref = arrow_inverse(J, problem.i_rob, problem.local_blocks())
    assert (ours != 0).sum() == (ref != 0).sum()
    scale = np.sqrt(np.outer(ref.diagonal(), ref.diagonal()))
    diff = (ours - ref).tocoo()
    assert np.max(np.abs(diff.data) / scale[diff.row, diff.col], initial=0.0) < 1e-9
    # and it is the dense inverse on its pattern
    dense = np.linalg.inv((J.T @ J).toarray())
    c = ours.tocoo()
    np.testing.assert_allclose(c.data, dense[c.row, c.col], rtol=0, atol=1e-9 * np.max(np.abs(dense)))
