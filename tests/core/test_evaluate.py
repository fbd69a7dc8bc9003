"""Accuracy measures of handeye_cli.core.evaluate, pinned on noise-free and known-noise data."""

from __future__ import annotations

import numpy as np
import pytest

from handeye_cli.core import evaluate as ev
from handeye_cli.core import se3
from handeye_cli.core.camera import CameraModel
from handeye_cli.core.solve import loop_residuals
from handeye_cli.errors import InputError
from handeye_cli.model import Configuration

E2H, EIH = Configuration.eye_to_hand, Configuration.eye_in_hand


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(11)


def _random_T(rng: np.random.Generator, scale_m: float = 0.3) -> np.ndarray:
    return se3.make_T(se3.random_rotation(rng), rng.normal(0.0, scale_m, 3))


def _scene(rng: np.random.Generator, configuration: Configuration, n: int = 8):
    """Noise-free poses: eye-in-hand P X C = Y, eye-to-hand P Y = X C."""
    X, Y = _random_T(rng, 0.1), _random_T(rng, 0.5)
    P = np.stack([_random_T(rng) for _ in range(n)])
    if configuration is EIH:
        C = se3.invert_T(X) @ se3.invert_T(P) @ Y
    else:
        C = se3.invert_T(X) @ P @ Y
    return X, Y, P, C


@pytest.mark.parametrize("configuration", [*Configuration])
def test_chain_reproduces_the_board_pose_and_closes_the_loop(rng, configuration):
    X, Y, P, C = _scene(rng, configuration)
    np.testing.assert_allclose(ev.chain_cam_T_target(X, Y, P, configuration), C, atol=1e-12)
    rot, trans = loop_residuals(X, Y, P, C, configuration)
    assert rot.max() < 1e-9 and trans.max() < 1e-9


def test_reprojection_errors_are_the_pixel_offsets_and_skip_points_behind():
    K = np.array([[500.0, 0, 320], [0, 500, 240], [0, 0, 1]])
    cam = CameraModel(
        camera_id="cam0", width_px=640, height_px=480, K=K, dist=np.zeros(0), distortion_model="none"
    )
    pts = np.array([[0.0, 0.0, 0.0], [0.05, 0.02, 0.0], [0.0, 0.0, -2.0]])
    T = se3.make_T(np.eye(3), [0.0, 0.0, 1.0])  # the third point lands at z = -1, behind
    uv = cam.project(se3.apply_T(T, pts))
    offsets = np.array([[3.0, 4.0], [0.0, -1.5], [0.0, 0.0]])
    e = ev.reprojection_errors(cam, T, pts, uv + offsets)
    np.testing.assert_allclose(e, [5.0, 1.5], atol=1e-12)


def test_repeat_positioning_eye_in_hand_is_the_spread_of_the_robot_noise(rng):
    X, Y, P, C = _scene(rng, EIH, n=10)
    p = np.array([0.1, 0.05, 0.0])
    exact = ev.repeat_positioning(X, P, C, EIH, p)
    assert exact.frame == "base" and exact.rms_mm < 1e-9
    np.testing.assert_allclose(exact.positions_m, np.tile(se3.apply_T(Y, p[None])[0], (10, 1)), atol=1e-12)
    # a reported position error d_i moves the prediction P_i X C_i p by d_i, in base
    d = rng.normal(0.0, 1e-3, (10, 3))
    P_noisy = P.copy()
    P_noisy[:, :3, 3] += d
    r = ev.repeat_positioning(X, P_noisy, C, EIH, p)
    expected = 1e3 * np.linalg.norm(d - d.mean(axis=0), axis=-1)
    np.testing.assert_allclose(r.deviation_mm, expected, atol=1e-9)
    assert r.rms_mm == pytest.approx(np.sqrt(np.mean(expected**2)))
    assert r.max_mm == pytest.approx(expected.max())


def test_repeat_positioning_eye_to_hand_is_fixed_in_the_flange_and_sees_a_wrong_x(rng):
    X, Y, P, C = _scene(rng, E2H, n=10)
    p = np.array([0.02, -0.03, 0.0])
    exact = ev.repeat_positioning(X, P, C, E2H, p)
    assert exact.frame == "flange" and exact.rms_mm < 1e-9
    np.testing.assert_allclose(exact.positions_m[0], se3.apply_T(Y, p[None])[0], atol=1e-12)
    shifted = X.copy()
    shifted[:3, 3] += [0.005, 0.0, 0.0]
    assert ev.repeat_positioning(shifted, P, C, E2H, p).rms_mm > 1.0  # 5 mm seen from rotated flanges


def test_transform_error_splits_tilt_yaw_horizontal_and_vertical(rng):
    T0 = _random_T(rng)
    yawed = se3.make_T(se3.Rz(np.deg2rad(0.7)) @ T0[:3, :3], T0[:3, 3] + [0.003, 0.004, 0.012])
    e = ev.transform_error(yawed, T0, vertical_split=True)
    assert e["rot_deg"] == pytest.approx(0.7, abs=1e-9)
    assert e["rot_yaw_deg"] == pytest.approx(0.7, abs=1e-9) and e["rot_tilt_deg"] == pytest.approx(
        0, abs=1e-9
    )
    assert e["trans_mm"] == pytest.approx(13.0) and e["trans_horizontal_mm"] == pytest.approx(5.0)
    assert e["trans_vertical_mm"] == pytest.approx(12.0)
    tilted = se3.make_T(se3.Rx(np.deg2rad(-0.4)) @ T0[:3, :3], T0[:3, 3] - [0.0, 0.0, 0.002])
    e = ev.transform_error(tilted, T0, vertical_split=True)
    assert e["rot_tilt_deg"] == pytest.approx(0.4, abs=1e-9) and e["rot_yaw_deg"] == pytest.approx(
        0, abs=1e-9
    )
    assert e["trans_vertical_mm"] == pytest.approx(-2.0) and e["trans_horizontal_mm"] == pytest.approx(0.0)
    assert set(ev.transform_error(tilted, T0)) == {"rot_deg", "trans_mm"}
    # a tiny rotation is not floored by an arccos of the trace (docs/errors.md#rotation-error)
    tiny = se3.make_T(se3.matrix_from_rotvec([1e-9, 0.0, 0.0]) @ T0[:3, :3], T0[:3, 3])
    assert ev.transform_error(tiny, T0)["rot_deg"] == pytest.approx(np.rad2deg(1e-9), rel=1e-6)


def test_robust_z_uses_median_and_scaled_mad_with_a_floor():
    z = ev.robust_z(np.array([1.0, 2.0, 3.0, 4.0, 100.0]), floor=1e-9)
    # median 3, MAD 1 -> scale 1.4826
    np.testing.assert_allclose(z, (np.array([1, 2, 3, 4, 100]) - 3) / 1.4826)
    np.testing.assert_allclose(ev.robust_z(np.full(4, 2.0), floor=0.5), 0.0)


def test_held_out_z_names_the_pose_that_spoils_every_other_fold():
    # leave-one-out with pose 3 bad: every fold but its own fits badly (train RMS 20),
    # its own fits well (train RMS 0.4) and misses pose 3 by far
    n = 10
    held = np.full(n, 15.0) * np.linspace(0.7, 1.3, n)
    train = np.full(n, 20.0)
    held[3], train[3] = 50.0, 0.4
    z = ev.held_out_z(held, held, train, train)
    assert np.argmax(z) == 3 and z[3] > 10 and np.all(np.delete(z, 3) < ev.OUTLIER_Z)
    # noise-free data: errors near zero give no outlier and no division by zero
    assert np.all(np.abs(ev.held_out_z(*(np.full(n, 1e-12),) * 4)) < 1e-6)


def test_folds_partition_the_poses_and_refuse_too_few_to_solve(rng):
    loo = ev.fold_indices(6, "loo", None, rng)
    assert [f.tolist() for f in loo] == [[i] for i in range(6)]
    folds = ev.fold_indices(11, "kfold", 3, np.random.default_rng(0))
    assert sorted(np.concatenate(folds).tolist()) == list(range(11))
    assert sorted(len(f) for f in folds) == [3, 4, 4]
    again = ev.fold_indices(11, "kfold", 3, np.random.default_rng(0))
    assert all(np.array_equal(a, b) for a, b in zip(folds, again, strict=True))
    with pytest.raises(InputError, match="leave 2 to solve on"):
        ev.fold_indices(3, "loo", None, rng)
    with pytest.raises(InputError, match="only 5 poses"):
        ev.fold_indices(5, "kfold", 6, rng)


@pytest.mark.parametrize(
    ("spec", "expected"),
    [("loo", ("loo", None)), ("kfold:5", ("kfold", 5)), ("None", ("none", None)), ("Auto", ("auto", None))],
)
def test_parse_cv(spec, expected):
    assert ev.parse_cv(spec) == expected


@pytest.mark.parametrize("spec", ["kfold", "kfold:1", "kfold:x", "lolo"])
def test_parse_cv_refuses_other_spellings(spec):
    with pytest.raises(InputError, match="expected auto, loo, kfold:K"):
        ev.parse_cv(spec)


def test_subset_sizes_cover_small_sets_and_thin_out_large_ones():
    assert ev.subset_sizes(2) == []
    assert ev.subset_sizes(12) == list(range(3, 13))
    sizes = ev.subset_sizes(200)
    assert sizes[0] == 3 and sizes[-1] == 200 and len(sizes) <= 12 and sizes == sorted(set(sizes))
