"""Large pose sets: `solve` forms a bounded set of pairs, linear in N, and stays exact."""

from __future__ import annotations

import numpy as np
import pytest

from handeye_cli.core import se3
from handeye_cli.core.solve import solve
from handeye_cli.errors import InputError


def _poses(n: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    X = se3.make_T(se3.matrix_from_rotvec([0.1, -0.2, 1.5]), [0.04, -0.06, 0.09])
    Y = se3.make_T(se3.matrix_from_rotvec([3.1, 0.0, 0.1]), [0.45, -0.14, 0.0])
    P = np.tile(np.eye(4), (n, 1, 1))
    P[:, :3, :3] = se3.matrix_from_rotvec(rng.normal(0, 0.5, (n, 3)))
    P[:, :3, 3] = rng.uniform(-0.5, 0.5, (n, 3))
    return P, np.linalg.inv(X) @ np.linalg.inv(P) @ Y, X, Y


@pytest.mark.parametrize("n", [150, 1500])
def test_many_poses_use_a_bounded_pair_set_and_stay_exact(n):
    P, C, X, Y = _poses(n)
    result = solve(P, C, "eye_in_hand")
    assert result.diagnostics["pairs"].startswith("bounded (")
    assert int(result.diagnostics["pairs"].split("(")[1].split()[0]) <= 10 * n
    assert np.degrees(se3.rotation_distance(result.X[:3, :3], X[:3, :3])) < 1e-9
    assert 1e3 * se3.translation_distance(result.X, X) < 1e-9
    assert 1e3 * se3.translation_distance(result.Y, Y) < 1e-9


def test_a_hundred_poses_still_use_every_pair():
    P, C, _, _ = _poses(100)
    assert solve(P, C, "eye_in_hand").diagnostics["pairs"] == "all"


def test_the_vectorised_checks_name_the_first_bad_pose():
    P, C, _, _ = _poses(300)
    P[137, 0, 0] = np.nan
    with pytest.raises(InputError, match=r"\[137\].*non-finite"):
        solve(P, C, "eye_in_hand")
    P, C, _, _ = _poses(300)
    C[42, :3, :3] *= 1.01
    with pytest.raises(InputError, match=r"\[42\].*not orthonormal"):
        solve(P, C, "eye_in_hand")
    P, C, _, _ = _poses(300)
    P[7, 3] = [0, 0, 0.5, 1]
    with pytest.raises(InputError, match=r"\[7\].*last row"):
        solve(P, C, "eye_in_hand")


def _noisy(n: int, seed: int = 0):
    """The bench chain with camera noise (0.05 deg, 0.5 mm) and robot noise (0.02 deg, 0.2 mm)."""
    P, C, X, Y = _poses(n, seed)
    rng = np.random.default_rng(seed + 100)
    C = C @ se3.make_T(
        se3.matrix_from_rotvec(rng.normal(0, np.radians(0.05), (n, 3))), rng.normal(0, 5e-4, (n, 3))
    )
    P = (
        se3.make_T(
            se3.matrix_from_rotvec(rng.normal(0, np.radians(0.02), (n, 3))), rng.normal(0, 2e-4, (n, 3))
        )
        @ P
    )
    return P, C, X, Y


def _refine(P, C, X0, Y0, **kw):
    from handeye_cli.core.solve.refine import refine

    defaults = dict(
        cam_sigma_deg=0.05, cam_sigma_mm=0.5, robot_sigma_deg=0.02, robot_sigma_mm=0.2, loss="huber",
        estimate_noise=True, cam_model="camera_axes", covariance="model_or_jackknife",
    )  # fmt: skip
    return refine(P, C, "eye_in_hand", X0, Y0, **{**defaults, **kw})


def test_noise_free_refinement_settles_with_the_noise_at_its_floor():
    # the camera translation sigma fell to its floor, lost its redundancy, was reset to the stated value and
    # fell again: 100 iterations (the cap) without settling; frozen at the floor, it settles in a few
    P, C, X, Y = _poses(300)
    r = _refine(P, C, X, Y, cam_sigma_deg=1e-3, cam_sigma_mm=1e-3)
    assert r.diagnostics["status"] == 1 and r.diagnostics["iterations"] < 20, r.diagnostics["iterations"]
    assert np.degrees(se3.rotation_distance(r.X[:3, :3], X[:3, :3])) < 1e-9
    assert 1e3 * se3.translation_distance(r.X, X) < 1e-9


def test_a_large_set_refines_from_a_subsample_to_the_all_pose_optimum(monkeypatch):
    import handeye_cli.core.solve.refine as refine_module

    P, C, X, Y = _noisy(1200)
    start = solve(P, C, "eye_in_hand")
    every = _refine(P, C, start.X, start.Y)
    assert every.diagnostics["start"] == "all poses"
    monkeypatch.setattr(refine_module, "SUBSAMPLE_POSES", 300)
    sampled = _refine(P, C, start.X, start.Y)
    assert sampled.diagnostics["start"] == "300 evenly spaced poses, then 1200"
    sd = np.sqrt(np.diag(every.covariance))
    d = np.concatenate(
        [
            se3.rotvec_from_matrix(sampled.X[:3, :3] @ every.X[:3, :3].T), sampled.X[:3, 3] - every.X[:3, 3],
            se3.rotvec_from_matrix(sampled.Y[:3, :3] @ every.Y[:3, :3].T), sampled.Y[:3, 3] - every.Y[:3, 3],
        ]
    )  # fmt: skip
    assert np.max(np.abs(d) / sd) < 0.05, np.abs(d) / sd  # the same optimum, to a twentieth of its sigma
    assert np.allclose(np.sqrt(np.diag(sampled.covariance)), sd, rtol=0.05)
    # each noise sigma within two of its own sigmas (1 / sqrt(2 r)): a few full steps leave the linearly
    # converging variance components short of their fixed point (measured: robot_rad 5.9 %, 1.7 of its sigma)
    for g, v in every.noise.sigmas.items():
        assert abs(sampled.noise.sigmas[g] / v - 1) < 2 / np.sqrt(2 * every.noise.redundancy[g]), g
    # and near the truth: within 4 sigma
    assert np.degrees(se3.rotation_distance(sampled.X[:3, :3], X[:3, :3])) < 4 * np.degrees(sd[:3].max())


def test_the_sandwich_agrees_with_the_jackknife_on_a_large_set_and_is_used_there():
    from handeye_cli.core.solve import refine as R

    P, C, X, Y = _noisy(1500, seed=3)
    r = _refine(P, C, X, Y)
    assert r.diagnostics["covariance_check"] == "sandwich"  # above SANDWICH_MIN_POSES
    assert 0.6 < r.diagnostics["jackknife_factor"] < 1.6  # the model holds: its own covariance fits
    lin = R.linearise(P, se3.invert_T(C), R.Configuration("eye_in_hand"), r.X, r.Y, 6)
    Q = R._components(lin, None, "camera_axes", 6, C[:, :3, :3])
    Pw = np.linalg.inv(R._covariance(Q, r.noise.sigmas))
    w = r.weights
    jack = R.jackknife_covariance(lin, Pw, w, R.JACKKNIFE_BLOCKS)
    sand = R.sandwich_covariance(lin, Pw, w, R.JACKKNIFE_BLOCKS)
    ratio = R.jackknife_factor(jack, sand)
    assert abs(ratio - 1.0) < 0.15, ratio  # first order the same: inv(N - N_b) = inv(N) (1 + O(1/G))
    assert np.allclose(r.diagnostics["covariance_jackknife"], sand, rtol=1e-6, atol=0)
    small = _refine(*_noisy(20, seed=3)[:2], X, Y)
    assert small.diagnostics["covariance_check"] == "jackknife"


def test_the_convention_check_of_a_large_set_reads_a_sample_and_still_finds_the_mistake():
    from handeye_cli.core.filter import conventions, diagnose_conventions

    P, C, _, _ = _noisy(3 * conventions.SAMPLE_FRAMES)
    assert diagnose_conventions(P, C, "eye_in_hand").ok
    wrong = diagnose_conventions(se3.invert_T(P), C, "eye_in_hand")
    assert not wrong.ok and set(wrong.mistakes) & {"robot_inverted", "robot_or_camera_inverted"}
    pick = conventions._checked_sample(P, C)[2]
    outside = next(i for i in range(int(pick[600]), len(P)) if i not in set(pick))
    P[outside, 0, 0] = np.nan  # outside the sample: not read here (the solve names it)
    assert diagnose_conventions(P, C, "eye_in_hand").ok
    P[pick[500], 0, 0] = np.nan  # inside: named by its index in the whole set
    with pytest.raises(InputError, match=rf"\[{pick[500]}\].*non-finite"):
        diagnose_conventions(P, C, "eye_in_hand")


def test_motions_are_reduced_in_blocks_to_the_same_system():
    from handeye_cli.core.motions import relative_motions
    from handeye_cli.core.solve import kronecker as K

    P, C, _, _ = _noisy(3 * K.CHUNK_MOTIONS // 2)
    A, B, _ = relative_motions(
        P, C, "eye_in_hand", np.stack([np.arange(len(P) - 1), np.arange(1, len(P))], 1)
    )
    M, b = K.kronecker_system(A, B, 0.3)
    R, c = K._reduced_system(A, B, 0.3)  # two blocks of motions
    _, s_full, Vt_full = np.linalg.svd(M, full_matrices=False)
    _, s_red, Vt_red = np.linalg.svd(R, full_matrices=False)
    assert np.allclose(s_red, s_full, rtol=1e-10)
    assert np.allclose(np.abs(Vt_red @ Vt_full.T), np.eye(12), atol=1e-8)
    x_full = np.linalg.lstsq(M, b, rcond=None)[0]
    assert np.allclose(np.linalg.solve(R, c), x_full, rtol=1e-9, atol=1e-12)
