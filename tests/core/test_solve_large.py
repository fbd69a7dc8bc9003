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


@pytest.mark.parametrize("configuration", ["eye_in_hand", "eye_to_hand"])
def test_one_pair_a_frame_takes_the_candidate_that_rotates_most(configuration):
    """The single-pick scoring (past 50,000 frames, or ``per_frame=1``) ranks candidates by the angle of
    their motion from one quaternion dot product: each frame's pair turns at least as far as any of its
    power-of-two-stride candidates, motions beyond MAX_GOOD_ANGLE_DEG ranked below (the axis loses its sign)."""
    from handeye_cli.core.filter.pairs import MAX_GOOD_ANGLE_DEG, MIN_AXIS_WEIGHT, motion_pairs

    n = 600
    P, _, _, _ = _poses(n, seed=4)
    pairs = motion_pairs(P, configuration, per_frame=1)
    R = P[:, :3, :3]

    def quality(i, j):  # the motion's rotation as docs/frames.md has it, by its matrix
        M = R[j].T @ R[i] if configuration == "eye_in_hand" else R[j] @ R[i].T
        angle = float(se3.rotation_angle(M))
        return np.sin(angle / 2) * (1.0 if angle <= np.radians(MAX_GOOD_ANGLE_DEG) else MIN_AXIS_WEIGHT)

    partners: dict[int, list[int]] = {}
    for i, j in pairs.tolist():
        partners.setdefault(i, []).append(j)
        partners.setdefault(j, []).append(i)
    assert len(partners) == n and len(pairs) <= n  # every frame in a pair, one pick each
    strides = 2 ** np.arange(int(np.floor(np.log2(n - 1))) + 1)
    for i in range(n):
        best = max(quality(i, j) for j in partners[i])
        assert best >= max(quality(i, (i + s) % n) for s in strides) - 1e-12


def test_the_batched_spd_inverse_is_numpys_and_falls_back_when_not_positive_definite():
    from handeye_cli.core.solve.batched import _INVERSE_BLOCK, spd_inverse

    rng = np.random.default_rng(5)
    B = rng.normal(size=(_INVERSE_BLOCK + 37, 6, 9))  # two blocks, the second partial
    S = B @ np.swapaxes(B, 1, 2)
    S[:, :3] *= 1e-4  # rad^2 beside m^2, as a residual's covariance is scaled
    S[:, :, :3] *= 1e-4
    inv = spd_inverse(S)
    ref = np.linalg.inv(S)
    scale = np.abs(ref).max(axis=(1, 2))[:, None, None]
    assert np.max(np.abs(inv - ref) / scale) < 1e-10
    assert np.array_equal(inv, np.swapaxes(inv, 1, 2))  # symmetric by construction
    S[-1] = np.diag([1.0, 1.0, 1.0, 1.0, 1.0, -1.0])  # not positive definite: numpy's inverse of every one
    inv = spd_inverse(S)
    assert np.allclose(inv[-1], np.diag([1.0, 1.0, 1.0, 1.0, 1.0, -1.0]))
    assert np.max(np.abs(inv[:-1] - ref[:-1]) / scale[:-1]) < 1e-10


@pytest.mark.parametrize("configuration", ["eye_in_hand", "eye_to_hand"])
def test_the_jacobians_are_the_residuals_derivatives(configuration):
    from handeye_cli.core.chain import perturb
    from handeye_cli.core.names import Configuration
    from handeye_cli.core.solve import refine_model as M

    P, C, X, Y = _noisy(200, seed=6)
    X = se3.make_T(X[:3, :3], X[:3, 3] + [0.01, -0.02, 0.03])  # away from the optimum: residuals of size
    C_inv, cfg = se3.invert_T(C), Configuration(configuration)
    lin = M.linearise(P, C_inv, cfg, X, Y, 6)
    d = np.array([1e-7, -2e-7, 1.5e-7, 1e-7, 2e-7, -1e-7])
    moved = {
        "X": M.residual_poses(C_inv, cfg, perturb(X, d), Y, P)[1] - lin.e,
        "Y": M.residual_poses(C_inv, cfg, X, perturb(Y, d), P)[1] - lin.e,
        "P": M.residual_poses(C_inv, cfg, X, Y, np.stack([perturb(T, d) for T in P]))[1] - lin.e,
    }
    predicted = {"X": lin.J[:, :, :6] @ d, "Y": lin.J[:, :, 6:] @ d, "P": lin.J_P @ d}
    for key, change in moved.items():
        assert np.max(np.abs(change)) > 1e-8  # the move is seen
        assert np.max(np.abs(change - predicted[key])) < 1e-11, key  # to second order in the move


@pytest.mark.parametrize(("cam_model", "dof", "robust"), [("camera_axes", 6, True), ("isotropic", 4, False)])
def test_the_factored_component_terms_are_the_dense_ones(cam_model, dof, robust):
    from handeye_cli.core.names import Configuration
    from handeye_cli.core.solve import refine as R
    from handeye_cli.core.solve import refine_model as M

    P, C, X, Y = _noisy(400, seed=7)
    lin = M.linearise(P, se3.invert_T(C), Configuration("eye_in_hand"), X, Y, 6)
    if dof == 4:  # the 4-DOF robot correction columns [d_x, d_y, d_z, yaw]
        lin = M.Linearised(e=lin.e, J=lin.J, J_P=lin.J_P[..., [3, 4, 5, 2]], height=None, height_grad=None)
    theta = R._given(False, cam_model, 0.05, 0.5, 0.02, 0.2)
    theta = {g: v * (1.5 if "roll" in g or "depth" in g else 1.0) for g, v in theta.items()}  # unequal axes
    S = M.residual_covariance(lin, None, cam_model, dof, C[:, :3, :3], theta)
    Q = M._components(lin, None, cam_model, dof, C[:, :3, :3])
    assert np.allclose(S, R._covariance(Q, theta), rtol=1e-12, atol=1e-12 * np.abs(S).max())
    assert np.max(np.abs(S - np.swapaxes(S, 1, 2))) < 1e-14 * np.abs(S).max()  # to round-off
    Pw = M.spd_inverse(S)
    w = np.random.default_rng(8).uniform(0.2, 1.0, len(P)) if robust else np.ones(len(P))
    products = M.weighted_products(lin, Pw, w)
    N, _ = M.normal_equations(lin, Pw, w, products)
    N_inv = np.linalg.inv(N)
    dense = M.component_terms(
        lin, M._components(lin, None, cam_model, dof, C[:, :3, :3]), theta, Pw, w, N_inv
    )
    factored = M.component_terms_factored(
        lin, None, cam_model, dof, C[:, :3, :3], theta, Pw, w, N_inv, products
    )
    assert list(factored) == list(dense)
    for g, terms in dense.items():
        assert np.allclose(factored[g], terms, rtol=1e-10, atol=0), g
        assert 0 < terms[2] < terms[1]  # a redundancy below its rows' worth: the test is not vacuous


def test_a_noise_free_large_set_takes_one_pass_per_step(monkeypatch):
    """At a noise-free optimum the cost changes by round-off only: a step below STEP_RTOL of its sigma is
    taken, not damped and tried again (5 passes over the 100,000 poses, before), and the settled set's
    covariance reuses the last Jacobians: two residual passes over every pose in all."""
    from handeye_cli.core.solve import refine as R
    from handeye_cli.core.solve import refine_model as M

    n = R.SUBSAMPLE_POSES + 500
    P, C, X, Y = _poses(n, seed=9)
    calls = []
    original = R.residual_poses

    def counted(C_inv, configuration, X_, Y_, P_):
        calls.append(len(P_))
        return original(C_inv, configuration, X_, Y_, P_)

    monkeypatch.setattr(R, "residual_poses", counted)  # the steps'
    monkeypatch.setattr(M, "residual_poses", counted)  # the linearisations'
    r = _refine(P, C, X, Y, cam_sigma_deg=1e-3, cam_sigma_mm=1e-3)
    assert r.diagnostics["status"] == 1
    assert 1e3 * se3.translation_distance(r.X, X) < 1e-9 and 1e3 * se3.translation_distance(r.Y, Y) < 1e-9
    assert calls.count(n) == 2, calls  # the first linearisation and the one step


def test_a_tables_pose_set_view_is_the_decoded_frames_bit_for_bit(tmp_path):
    """`solve` takes a table's view from the arrays its frames were written from: the same numbers as
    decoding the frames (PoseSet.from_doc), every bit; any other document is decoded as before."""
    from handeye_cli.io import posepairs_frames as frames_module
    from handeye_cli.io.posepairs import CSV_QUAT_COLUMNS, read_poses
    from handeye_cli.io.views import PoseSet

    P, C, _, _ = _noisy(500, seed=10)
    rows = np.column_stack([0.1 * np.arange(500), P[:, :3, 3], se3.quat_xyzw_from_matrix(P[:, :3, :3]),
                            C[:, :3, 3], se3.quat_xyzw_from_matrix(C[:, :3, :3])])  # fmt: skip
    path = tmp_path / "pairs.csv"
    np.savetxt(path, rows, delimiter=",", fmt="%.17g", header=",".join(CSV_QUAT_COLUMNS), comments="")
    doc = read_poses(path, provenance={}, configuration="eye_in_hand")
    view = frames_module.pose_set_view(doc, str(path))
    decoded = PoseSet.from_doc(doc, str(path))
    assert frames_module._DECODED == []  # taken by the view: a second view decodes the frames
    for key in ("base_T_flange", "cam_T_target"):
        assert np.array_equal(getattr(view, key), getattr(decoded, key))
        assert not getattr(view, key).flags.writeable
    assert view.indices == decoded.indices and view.configuration is decoded.configuration
    assert view.raw is doc and view.cov_cam_T_target is None
    assert [f["stamp_ns"] for f in doc["frames"][:3]] == [0, 100_000_000, 200_000_000]
    # a copy of the document (or any other) is decoded from its frames, not given the table's arrays
    other = read_poses(path, provenance={}, configuration="eye_in_hand")
    copy = {**other, "frames": [dict(f) for f in other["frames"]]}
    copy["frames"][0]["base_T_flange"] = {"translation_m": [1.0, 2.0, 3.0], "quat_xyzw": [0.0, 0.0, 0.0, 1.0]}
    assert np.array_equal(frames_module.pose_set_view(copy, "x").base_T_flange[0, :3, 3], [1.0, 2.0, 3.0])


def test_the_frames_built_at_once_are_the_frame_by_frame_ones(monkeypatch):
    from handeye_cli.io import pairs_formats as fmt
    from handeye_cli.io import posepairs_frames as frames_module

    P, C, _, _ = _noisy(50, seed=11)
    stamps = [1.7e9 + 0.0333 * k for k in range(50)]  # epoch seconds: nanoseconds rounded as Python does
    raw = fmt.RawPairs(kind=fmt.TABLE_CSV, robot=P, camera=C, stamps_s=stamps)
    at_once = frames_module._frames_of(raw, P, None, C, None)
    monkeypatch.setattr(frames_module, "_stamps_ns", lambda raw, n: None)
    one_by_one = frames_module._frames_of(raw, P, None, C, None)
    assert at_once == one_by_one
    assert [f["stamp_ns"] for f in at_once] == [int(round(s * 1e9)) for s in stamps]
