"""Linearised refits (handeye_cli.core.influence) against the refinement itself, re-run on each subset."""

from __future__ import annotations

import numpy as np
import pytest

from handeye_cli.core import influence as inf
from handeye_cli.core import se3
from handeye_cli.core.chain import cam_T_target
from handeye_cli.core.solve.refine import refine
from handeye_cli.core.solve.vertical import VerticalConstraint
from handeye_cli.model import Configuration

EIH, E2H = Configuration.eye_in_hand, Configuration.eye_to_hand
CAM_DEG, CAM_MM, ROBOT_DEG, ROBOT_MM = 0.05, 0.3, 0.02, 0.2
HEIGHT = {"source": "target_height_m", "height_m": 0.04, "sigma_m": 5e-4}


def _scene(rng, configuration, n, noise, dof=6):
    """Poses with camera and robot noise of the stated sigmas (times ``noise``); truth X, Y."""
    if dof == 6:
        X = se3.make_T(se3.random_rotation(rng), rng.normal(0, 0.1, 3))
        Y = se3.make_T(se3.random_rotation(rng), rng.normal(0, 0.5, 3))
        P = np.stack([se3.make_T(se3.random_rotation(rng), rng.normal(0, 0.3, 3)) for _ in range(n)])
    else:  # 4-DOF eye-to-hand: yaw only, the board 4 cm above the TCP along base z
        X = se3.make_T(se3.random_rotation(rng), [0.6, 0.1, 0.5])
        Y = se3.make_T(se3.random_rotation(rng), [0.02, -0.01, HEIGHT["height_m"]])
        P = np.stack(
            [
                se3.make_T(se3.Rz(rng.uniform(-np.pi, np.pi)), rng.normal([0.3, 0.0, 0.1], 0.1))
                for _ in range(n)
            ]
        )
    P_true = P.copy()
    if noise:
        w = np.zeros((n, 6))
        w[:, 3:] = rng.normal(0, ROBOT_MM / 1e3 * noise, (n, 3))
        if dof == 6:
            w[:, :3] = rng.normal(0, np.radians(ROBOT_DEG) * noise, (n, 3))
        else:
            w[:, 2] = rng.normal(0, np.radians(ROBOT_DEG) * noise, n)
        P = inf.perturb_left(P_true, w)  # reported = true moved by the robot's error
    C = cam_T_target(configuration, X, Y, P_true)
    if noise:
        e = np.concatenate(
            [rng.normal(0, np.radians(CAM_DEG) * noise, (n, 3)), rng.normal(0, CAM_MM / 1e3 * noise, (n, 3))],
            1,
        )
        C = C @ se3.exp_se3(e)
    return X, Y, P, C


def _refine(P, C, configuration, X0, Y0, dof):
    extra = {}
    if dof == 4:
        extra = {
            "constraint": VerticalConstraint(target_height_m=HEIGHT["height_m"], sigma_m=HEIGHT["sigma_m"])
        }
    return refine(
        P, C, configuration, X0, Y0, cam_sigma_deg=CAM_DEG, cam_sigma_mm=CAM_MM,
        robot_sigma_deg=ROBOT_DEG, robot_sigma_mm=ROBOT_MM, dof=dof, **extra,
    )  # fmt: skip


def _blocks(P, C, configuration, X, Y, dof, weights=None):
    fn, rows = inf.pose_pair_residuals(C, configuration, CAM_DEG, CAM_MM)
    prior = inf.height_prior(**HEIGHT, base_T_flange0=P[0]) if dof == 4 else None
    sigma = inf.robot_sigma(ROBOT_MM, ROBOT_DEG, dof)
    return inf.pose_blocks(fn, rows, X, Y, P, sigma, dof=dof, prior_fn=prior, weights=weights)


def _distance(A, B):
    return np.rad2deg(se3.rotation_distance(A[:3, :3], B[:3, :3])), 1e3 * se3.translation_distance(A, B)


def test_noise_free_poses_at_the_truth_give_zero_steps_for_every_subset():
    rng = np.random.default_rng(3)
    X, Y, P, C = _scene(rng, EIH, 8, noise=0.0)
    blocks = _blocks(P, C, EIH, X, Y, 6)
    assert np.abs(blocks.gradient).max() < 1e-6  # whitened units: numerically zero
    train = ~np.eye(8, dtype=bool)
    steps, ok = inf.subset_steps(blocks, train)
    assert ok.all() and np.abs(steps).max() < 1e-12


@pytest.mark.parametrize(("configuration", "dof"), [(EIH, 6), (E2H, 6), (E2H, 4)])
def test_leave_one_out_steps_match_the_refinement_re_run_without_each_pose(configuration, dof):
    rng = np.random.default_rng(7)
    n = 10
    X_true, Y_true, P, C = _scene(rng, configuration, n, noise=1.0, dof=dof)
    full = _refine(P, C, configuration, X_true, Y_true, dof)
    blocks = _blocks(P, C, configuration, full.X, full.Y, dof)
    train = ~np.eye(n, dtype=bool)
    steps, ok = inf.subset_steps(blocks, train)
    assert ok.all()
    moved, errors = [], []
    for i in range(4):  # four of the folds: each re-run is a whole refinement
        keep = train[i]
        exact = _refine(P[keep], C[keep], configuration, full.X, full.Y, dof)
        X_lin, Y_lin = inf.apply_step(full.X, full.Y, steps[i])
        moved.append(_distance(exact.X, full.X))
        errors.append(max(_distance(X_lin, exact.X), _distance(Y_lin, exact.Y)))
    moved, errors = np.array(moved), np.array(errors)
    # the folds move X by about its sigma (hundredths of a degree, tenths of a mm); the one-step refit
    # lands within 0.5 % of that move of the re-run refinement (measured: at most 0.042 %)
    assert moved[:, 0].max() > 1e-3 and moved[:, 1].max() > 1e-2
    assert (errors[:, 0] <= 0.005 * moved[:, 0].max()).all(), (errors, moved)
    assert (errors[:, 1] <= 0.005 * moved[:, 1].max()).all(), (errors, moved)


def test_steps_from_a_perturbed_start_lead_to_the_subsets_optimum_not_back_to_the_start():
    rng = np.random.default_rng(5)
    X_true, Y_true, P, C = _scene(rng, EIH, 10, noise=1.0)
    full = _refine(P, C, EIH, X_true, Y_true, 6)
    X_bad = inf.perturb_left(full.X, [np.radians(0.3), 0, 0, 0.002, 0, 0])
    blocks = _blocks(P, C, EIH, X_bad, full.Y, 6)
    everything = np.ones((1, 10), dtype=bool)
    step, _ = inf.subset_steps(blocks, everything)
    X1, _ = inf.apply_step(X_bad, full.Y, step[0])
    rot, trans = _distance(X1, full.X)
    assert rot < 0.01 * 0.3 and trans < 0.01 * 2.0  # one step from 0.3 deg / 2 mm off: within 1 %
    assert inf.step_size_sigma(blocks, step[0]) > 10  # and the step says how far off the start was


def test_a_subset_that_cannot_see_every_direction_is_singular():
    rng = np.random.default_rng(2)
    X, Y, P, C = _scene(rng, EIH, 6, noise=1.0)
    blocks = _blocks(P, C, EIH, X, Y, 6)
    train = np.zeros((2, 6), dtype=bool)
    train[0, :1] = True  # one pose: X and Y not separable
    train[1] = True
    steps, ok = inf.subset_steps(blocks, train)
    assert ok.tolist() == [False, True] and np.isnan(steps[0]).all() and np.isfinite(steps[1]).all()


def test_robot_correction_layout_matches_the_refinements():
    xi4 = np.array([[1.0, 2.0, 3.0, 0.5]])  # [d_x, d_y, d_z, yaw]
    np.testing.assert_array_equal(inf.robot_correction(xi4, 4), [[0.0, 0.0, 0.5, 1.0, 2.0, 3.0]])
    np.testing.assert_allclose(
        inf.robot_sigma(0.2, 0.02, 4), [2e-4, 2e-4, 2e-4, np.radians(0.02)], rtol=1e-15
    )


def _pair_blocks(P, C, configuration, X, Y, dof, loss="linear"):
    """The blocks of the pose-pair refinement from its own analytic Jacobian (what `evaluate` uses)."""
    from handeye_cli.core.solve.refine import F_SCALE, linearise, robust_weights

    constraint = VerticalConstraint(target_height_m=HEIGHT["height_m"], sigma_m=HEIGHT["sigma_m"])
    constraint, source = (constraint, "target_height_m") if dof == 4 else (None, None)
    lin = linearise(P, se3.invert_T(C), configuration, X, Y, dof, constraint, source)
    cam = np.diag(np.repeat([np.radians(CAM_DEG), CAM_MM / 1e3], 3) ** 2)
    robot = np.diag(inf.robot_sigma(ROBOT_MM, ROBOT_DEG, dof) ** 2)
    S = inf.pair_covariance(lin.J_P, np.broadcast_to(cam, (len(P), 6, 6)), robot)
    w, _ = robust_weights(inf.whitened(lin.e, S), loss, F_SCALE)
    return inf.pair_blocks(lin.e, lin.J, S, w, lin.height, lin.height_grad)


def test_pair_blocks_of_noise_free_poses_at_the_truth_give_zero_steps():
    rng = np.random.default_rng(3)
    X, Y, P, C = _scene(rng, EIH, 8, noise=0.0)
    blocks = _pair_blocks(P, C, EIH, X, Y, 6)
    steps, ok = inf.subset_steps(blocks, ~np.eye(8, dtype=bool))
    assert ok.all() and np.abs(steps).max() < 1e-9


@pytest.mark.parametrize(("configuration", "dof"), [(EIH, 6), (E2H, 6), (E2H, 4)])
def test_pair_blocks_leave_one_out_matches_the_refinement_re_run(configuration, dof):
    rng = np.random.default_rng(7)
    n = 10
    X_true, Y_true, P, C = _scene(rng, configuration, n, noise=1.0, dof=dof)
    full = _refine(P, C, configuration, X_true, Y_true, dof)
    blocks = _pair_blocks(P, C, configuration, full.X, full.Y, dof)
    # at the refinement's optimum the gradient over all poses vanishes: the blocks are its model
    assert inf.step_size_sigma(blocks, inf.subset_steps(blocks, np.ones((1, n), bool))[0][0]) < 1e-3
    train = ~np.eye(n, dtype=bool)
    steps, ok = inf.subset_steps(blocks, train)
    assert ok.all()
    moved, errors = [], []
    for i in range(4):
        exact = _refine(P[train[i]], C[train[i]], configuration, full.X, full.Y, dof)
        X_lin, Y_lin = inf.apply_step(full.X, full.Y, steps[i])
        moved.append(_distance(exact.X, full.X))
        errors.append(max(_distance(X_lin, exact.X), _distance(Y_lin, exact.Y)))
    moved, errors = np.array(moved), np.array(errors)
    assert moved[:, 0].max() > 1e-3 and moved[:, 1].max() > 1e-2
    # one Gauss-Newton step of the profile likelihood: within 0.5 % of the fold's move of the re-run
    # (measured: at most 0.08 %, each fold's own move)
    assert (errors[:, 0] <= 0.005 * moved[:, 0].max()).all(), (errors, moved)
    assert (errors[:, 1] <= 0.005 * moved[:, 1].max()).all(), (errors, moved)


def test_a_pose_weighted_out_of_its_robot_prior_says_nothing_of_theta():
    """pose_blocks' weights (the corner bundle's robust weight per frame, held in the cross-validation):
    weight 1 is the unweighted block; 0 frees the pose's robot correction, which then absorbs its
    residual, so its information vanishes; in between, information only shrinks."""
    rng = np.random.default_rng(5)
    X, Y, P, C = _scene(rng, EIH, 8, noise=1.0)
    plain = _blocks(P, C, EIH, X, Y, 6)
    w = np.ones(8)
    np.testing.assert_allclose(_blocks(P, C, EIH, X, Y, 6, w).information, plain.information, rtol=1e-12)
    w[2], w[5] = 0.0, 0.5
    weighted = _blocks(P, C, EIH, X, Y, 6, w).information
    scale = np.abs(plain.information[2]).max()
    assert np.abs(weighted[2]).max() < 1e-6 * scale
    np.testing.assert_allclose(weighted[[0, 1, 3, 4, 6, 7]], plain.information[[0, 1, 3, 4, 6, 7]], rtol=1e-9)
    shrunk = np.linalg.eigvalsh(plain.information[5] - weighted[5])
    assert shrunk.min() > -1e-6 * scale and shrunk.max() > 1e-3 * scale  # finite-difference Jacobians
