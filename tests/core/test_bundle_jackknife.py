"""The corner bundle's covariance from a jackknife over frames (core/solve/bundle_jackknife.py, issue 10 item 5).

Sessions from the simulator (``tests/core/test_bundle.py``'s scenarios: 7 x 6 chessboard, 0.3 px
corners), NEES of the 12 parameters of X and Y against the truth, over seeds.
"""

from __future__ import annotations

import numpy as np
import pytest

from handeye_cli.convert import scenario_from_dict
from handeye_cli.core.simulate import observe_corners, reported_pose_at, simulate_session
from handeye_cli.core.solve.bundle import bundle_adjust
from handeye_cli.core.solve.bundle_jackknife import dominating, frame_blocks, frame_jackknife, left_delta
from handeye_cli.errors import InputError, UnsolvableError
from tests import real_data
from tests.core.test_bundle import CASES, left_error, record
from tests.scenarios import BOARDS, CAMERAS, scenario_doc

PRIOR = {"robot_sigma_mm": 0.2, "robot_sigma_deg": 0.02}


def _nees(r, sc) -> tuple[float, float]:
    """NEES / 12 of X and Y under the model's covariance and under the reported one."""
    e = np.concatenate([left_error(r.X, sc.X), left_error(r.Y, sc.Y)])
    return (
        float(e @ np.linalg.solve(r.covariance_model[:12, :12], e)) / 12,
        float(e @ np.linalg.solve(r.covariance[:12, :12], e)) / 12,
    )


def test_dominating_is_the_larger_of_the_two_in_every_direction():
    rng = np.random.default_rng(0)
    A = rng.normal(size=(12, 12))
    model = A @ A.T + 12 * np.eye(12)
    d = rng.normal(size=(7, 12)) @ np.diag(np.r_[np.full(3, 10.0), np.full(9, 0.1)])  # 7 folds' moves
    jack = d.T @ d
    M, lam = dominating(model, jack)
    C = M @ model @ M.T
    # C - model and C - jack are positive semi-definite; lam are the whitened jackknife's eigenvalues
    assert np.linalg.eigvalsh(C - model).min() > -1e-9 * np.abs(C).max()
    assert np.linalg.eigvalsh(C - jack).min() > -1e-9 * np.abs(C).max()
    L_inv = np.linalg.inv(np.linalg.cholesky(model))
    assert np.allclose(np.sort(lam), np.linalg.eigvalsh(L_inv @ jack @ L_inv.T))
    assert np.sum(lam > 1e-9) <= 7  # the folds span at most 7 directions; the model holds the rest
    # a jackknife smaller than the model everywhere leaves the model as it is
    M, _ = dominating(model, 0.1 * model)
    assert np.allclose(M, np.eye(12), atol=1e-12)


def test_frame_blocks_and_the_refits_they_drive():
    seen = np.array([True, False, True, True, True, True, True, True])
    blocks = frame_blocks(seen, 3)
    assert [list(b) for b in blocks] == [[0, 2, 3], [4, 5], [6, 7]]
    # a refit that moves X by the block's first frame index (mm along x): the spread of those moves
    X, Y = np.eye(4), np.eye(4)

    def refit(keep):
        gone = sorted(set(range(8)) - set(keep.tolist()))
        moved = np.eye(4)
        moved[0, 3] = 1e-3 * gone[0]
        return moved, Y

    jk = frame_jackknife(refit, seen, X, Y, 1e-6 * np.eye(12), blocks=3)
    moves = np.array([0.0, 4.0, 6.0]) * 1e-3
    expected = 2 / 3 * np.sum((moves - moves.mean()) ** 2)
    assert jk.folds == 3 and jk.covariance[3, 3] == pytest.approx(expected, rel=1e-12)
    assert np.count_nonzero(jk.covariance) == 1
    assert left_delta(np.eye(4), np.eye(4)) == pytest.approx(np.zeros(6))


def test_too_few_frames_or_a_fold_that_cannot_be_solved_keeps_the_model_and_says_why():
    def refit(keep):
        raise UnsolvableError("singular")

    few = frame_jackknife(refit, np.ones(3, bool), np.eye(4), np.eye(4), np.eye(12))
    assert few.covariance is None and "too few" in few.reason
    failed = frame_jackknife(refit, np.ones(8, bool), np.eye(4), np.eye(4), np.eye(12))
    assert failed.covariance is None and "cannot be solved" in failed.reason and "singular" in failed.reason


def test_noise_free_session_keeps_the_exact_answer_and_the_models_covariance():
    rec = record(
        "eye_in_hand_6dof", 3, errors={"corner_noise_px": 0.0, "robot_noise_mm": 0.0, "robot_noise_deg": 0.0}
    )
    r = rec.bundle(corner_sigma_px=None, estimate_noise=True, covariance="model_or_jackknife", **PRIOR)
    assert np.max(np.abs(left_error(r.X, rec.scenario.X))) < 1e-9
    assert r.jackknife is not None and r.jackknife.folds == 10
    assert np.allclose(r.covariance, r.covariance_model, rtol=1e-9, atol=0.0)
    assert (
        r.diagnostics["covariance"] == "model_or_jackknife" and "10 folds" in r.diagnostics["covariance_from"]
    )
    with pytest.raises(InputError, match="covariance"):
        rec.bundle(covariance="sandwich")


def _burst(case: str, seed: int, repeats: int = 3, n_poses: int = 10, factor: float = 5.0):
    """``repeats`` images at every robot pose (a burst): they share the robot's error, which the model takes
    as independent per frame. Robot truly ``factor`` x the stated 0.2 mm / 0.02 deg."""
    configuration, robot_type = CASES[case]
    errors = {"corner_noise_px": 0.3, "robot_noise_mm": 0.2 * factor, "robot_noise_deg": 0.02 * factor}
    doc = scenario_doc(
        configuration,
        robot_type,
        robot={"n_poses": n_poses},
        cameras=CAMERAS[:1],
        board=BOARDS["chessboard"],
        errors=errors,
    )
    sc = scenario_from_dict(doc, "test")
    rng = np.random.default_rng(seed)
    session = simulate_session(sc, rng)
    P, obs = [], []
    for f in session.frames:
        reported = reported_pose_at(session, f.stamp_ns)
        for _ in range(repeats):
            P.append(reported)
            obs.append([observe_corners(session, f, cam, rng) for cam in sc.cameras])
    return sc, np.stack(P), obs


def _burst_nees(seeds) -> tuple[list[float], list[float]]:
    old, new = [], []
    for seed in seeds:
        sc, P, obs = _burst("eye_in_hand_6dof", seed)
        r = bundle_adjust(
            P,
            obs,
            sc.cameras,
            sc.board.object_points(),
            sc.configuration,
            estimate_noise=True,
            covariance="model_or_jackknife",
            **PRIOR,
        )
        a, b = _nees(r, sc)
        old.append(a)
        new.append(b)
    return old, new


def test_errors_shared_by_frames_make_the_model_overconfident_and_the_jackknife_does_not():
    """3 images per robot pose, 10 poses (30 frames, the jackknife's 10 blocks of 3), 3 seeds.

    Measured with the exact refits (seeds 0 to 2): NEES / 12 of the model's covariance 3.45, 3.13, 3.06; of
    the reported one 1.92, 1.18, 2.11. About 3 CPU s a seed then; the linearised folds (the default) pass
    the same bounds.
    """
    old, new = _burst_nees(range(3))
    assert np.mean(old) > 2.0
    assert 0.4 < np.mean(new) < 2.5 and np.mean(new) < 0.7 * np.mean(old)


@pytest.mark.slow
def test_errors_shared_by_frames_over_20_seeds():
    """20 seeds: mean NEES / 12 measured 4.05 with the model's covariance, 2.29 with the reported one (exact refits).

    The jackknife halves the overconfidence but does not remove it. Its 10 folds estimate each variance with
    9 degrees of freedom, which alone lifts the mean NEES by 9 / 7 = 1.29 where the estimate is unbiased
    (docs/noise-estimation.md#honest-uncertainty-the-frame-jackknife).
    """
    old, new = _burst_nees(range(20))
    assert np.mean(old) > 3.0
    assert 0.5 < np.mean(new) < 2.6 and np.mean(new) < 0.7 * np.mean(old)


def _prior_off_nees(case: str, factor: float, seeds) -> list[float]:
    out = []
    for seed in seeds:
        errors = {"corner_noise_px": 0.3, "robot_noise_mm": 0.2 * factor, "robot_noise_deg": 0.02 * factor}
        rec = record(case, seed, errors=errors)
        r = rec.bundle(corner_sigma_px=None, estimate_noise=True, covariance="model_or_jackknife", **PRIOR)
        out.append(_nees(r, rec.scenario)[1])
    return out


@pytest.mark.parametrize("factor", [5.0, 0.2])
def test_the_reported_covariance_with_the_robot_5x_off_the_prior(factor):
    """The CLI's covariance (model or jackknife) on tests/core/test_solve_variance.py's sessions, 2 seeds.

    Measured with the exact refits (5x worse, seeds 0 to 5): NEES / 12 1.20, 0.47, 2.68, 0.62, 0.58, 1.00
    (model's 1.49, 0.55, 3.27, 0.87, 0.72, 1.50): the jackknife costs little where the model holds. Linearised
    (the default, seeds 0 and 1): 1.20 and 0.47.
    """
    nees = _prior_off_nees("eye_in_hand_6dof", factor, [0, 1])
    assert 0.3 < np.mean(nees) < 2.5


@pytest.mark.slow
@pytest.mark.parametrize("case", ["eye_in_hand_6dof", "eye_to_hand_4dof"])
@pytest.mark.parametrize("factor", [5.0, 0.2])
def test_the_reported_covariance_over_20_seeds_with_the_robot_5x_off_the_prior(case, factor):
    nees = _prior_off_nees(case, factor, range(20))
    assert 0.5 < np.mean(nees) < 2.0


def _whitened(cov_model: np.ndarray, cov: np.ndarray) -> np.ndarray:
    L_inv = np.linalg.inv(np.linalg.cholesky(cov_model[:12, :12]))
    return L_inv @ cov @ L_inv.T


#: The linearised folds' jackknife against the exact refits': each axis' sigma and the mean variance ratio
#: within this factor (measured on the sessions below: 1.00 to 1.01; ViSP 1.005 and 0.97 in the 3D sigmas).
LINEARISED_FACTOR = 1.15


@pytest.mark.parametrize(("case", "factor"), [("eye_in_hand_6dof", 5.0), ("eye_to_hand_4dof", 0.2)])
def test_linearised_folds_agree_with_the_exact_refits(case, factor):
    """Robot 5x worse (6-DOF eye-in-hand) and 5x better (4-DOF eye-to-hand) than stated, noise estimated.

    Measured (seed 0): per-axis sigma ratio linearised / exact 1.00 (6-DOF and 4-DOF); whitened eigenvalues
    4.49, 3.16, 2.56 against 4.48, 3.16, 2.55 (6-DOF). CPU 0.28 s against 0.84 s (6-DOF).
    """
    errors = {"corner_noise_px": 0.3, "robot_noise_mm": 0.2 * factor, "robot_noise_deg": 0.02 * factor}
    rec = record(case, 0, errors=errors)
    kw = {"corner_sigma_px": None, "estimate_noise": True, **PRIOR}
    lin = rec.bundle(covariance="model_or_jackknife", **kw)
    exact = rec.bundle(covariance="model_or_exact_jackknife", **kw)
    assert lin.jackknife.refits == "linearised" and exact.jackknife.refits == "exact"
    assert "linearised refits" in lin.diagnostics["covariance_from"]
    np.testing.assert_allclose(lin.X, exact.X, atol=1e-12)
    cl, ce = lin.jackknife.covariance, exact.jackknife.covariance
    sd_l, sd_e = np.sqrt(np.diag(cl)), np.sqrt(np.diag(ce))
    seen = sd_e > 1e-3 * sd_e.max()  # the 4-DOF height direction: neither fold moves it
    ratio = sd_l[seen] / sd_e[seen]
    assert np.all((1 / LINEARISED_FACTOR < ratio) & (ratio < LINEARISED_FACTOR)), ratio
    k_l = np.trace(_whitened(lin.covariance_model, cl)) / 12
    whitened_exact = _whitened(exact.covariance_model, ce)
    k_e = np.trace(whitened_exact) / 12
    # the jackknife sees more than the model along some direction: the comparison is not of two small ones
    assert np.linalg.eigvalsh(whitened_exact).max() > 2.0
    assert 1 / LINEARISED_FACTOR < k_l / k_e < LINEARISED_FACTOR
    # the reported covariance follows
    s_l, s_e = np.sqrt(np.diag(lin.covariance[:12, :12])), np.sqrt(np.diag(exact.covariance[:12, :12]))
    assert np.all(np.abs(s_l / s_e - 1) < LINEARISED_FACTOR - 1)


@pytest.fixture(scope="module")
def visp_pose_set(tmp_path_factory):
    """ViSP's 8 frames through `detect` and `filter` with defaults (as `make validate` runs them)."""
    from handeye_cli.io.artefact import read_artefact
    from handeye_cli.stages.batch import invoke

    folder = real_data.require("visp-eye-in-hand-2022")
    work = tmp_path_factory.mktemp("visp")
    board = work / "board.yaml"
    board.write_text("type: chessboard\nsquares_x: 10\nsquares_y: 7\nsquare_mm: 26.2\n")
    detections, poses = work / "detections.yaml", work / "poses.yaml"
    code, msg = invoke(
        [
            "detect",
            str(folder),
            "--board",
            str(board),
            "--configuration",
            "eye_in_hand",
            "-o",
            str(detections),
        ]
    )
    assert code == 0, msg
    code, msg = invoke(["filter", str(detections), "-o", str(poses)])
    assert code == 0, msg
    return read_artefact(poses, "poseset"), str(poses)


def test_visp_linearised_folds_agree_with_the_exact_refits(visp_pose_set):
    """ViSP: the folds' own noise re-estimate is what makes its jackknife 7x the model's
    (docs/noise-estimation.md#honest-uncertainty-the-frame-jackknife); the linearised folds keep it.

    Measured: 3D sigma of flange_T_cam 4.11 mm / 0.452 deg linearised, 4.09 mm / 0.468 deg exact
    (the model's 0.53 mm / 0.077 deg); CPU 0.34 s against 1.51 s.
    """
    from handeye_cli.io.views import PoseSet
    from handeye_cli.stages import solve as solve_stage

    doc, source = visp_pose_set
    sigma = {}
    for covariance in ("model", "model_or_jackknife", "model_or_exact_jackknife"):
        options = solve_stage.SolveOptions(covariance=covariance)
        calib = solve_stage.run(PoseSet.from_doc(doc, source), options=options, provenance={}).raw
        (x,) = [t for t in calib["uncertainty"]["transforms"] if t["name"] == "flange_T_cam"]
        sigma[covariance] = (np.linalg.norm(x["trans_sigma_mm"]), np.linalg.norm(x["rot_sigma_deg"]))
    model, lin, exact = sigma["model"], sigma["model_or_jackknife"], sigma["model_or_exact_jackknife"]
    assert exact[0] > 5 * model[0]  # what the folds see and the model does not
    for a, b in zip(lin, exact, strict=True):
        assert 1 / LINEARISED_FACTOR < a / b < LINEARISED_FACTOR
