"""The pose-pair refinement's camera noise in the camera frame and its jackknife covariance (issue 10 item 5).

Ground truth from the simulator: camera poses perturbed in the camera frame with depth and tilt noise
larger than lateral and roll noise (as PnP has it), poses independent or sharing errors in blocks of
neighbours (a stream).
"""

from __future__ import annotations

import numpy as np
import pytest

from handeye_cli.core import se3
from handeye_cli.core.solve import solve
from handeye_cli.core.solve.refine import refine
from handeye_cli.errors import InputError
from handeye_cli.model import Configuration
from tests.core.synth import make_scene

E2H, EIH = Configuration.eye_to_hand, Configuration.eye_in_hand
#: camera-frame 1-sigmas: tilt (about x, y), roll (about z) in deg; lateral (x, y), depth (z) in mm
TILT_DEG, ROLL_DEG, LATERAL_MM, DEPTH_MM = 0.2, 0.04, 0.2, 1.5
ROBOT = {"robot_sigma_deg": 0.02, "robot_sigma_mm": 0.2}


def _camera_frame_noise(rng, C, n_blocks: int | None = None):
    """``R' = exp(w) R``, ``t' = t + d`` in the camera frame; with ``n_blocks``, one draw per block of poses."""
    n = C.shape[0]
    k = n if n_blocks is None else n_blocks
    s = np.array(
        [np.radians(TILT_DEG)] * 2 + [np.radians(ROLL_DEG)] + [LATERAL_MM / 1e3] * 2 + [DEPTH_MM / 1e3]
    )
    draw = rng.normal(size=(k, 6)) * s
    d = draw if n_blocks is None else np.repeat(draw, int(np.ceil(n / k)), axis=0)[:n]
    if n_blocks is not None:  # plus a little independent noise, so that each pose is its own
        d = d + 0.2 * rng.normal(size=(n, 6)) * s
    out = C.copy()
    out[:, :3, :3] = se3.matrix_from_rotvec(d[:, :3]) @ C[:, :3, :3]
    out[:, :3, 3] += d[:, 3:]
    return out


def _scene(seed: int, configuration, n: int, n_blocks: int | None = None):
    rng = np.random.default_rng(seed)
    sc = make_scene(rng, configuration, n=n, robot_rot_noise_deg=0.02, robot_trans_noise_mm=0.2)
    return sc, _camera_frame_noise(rng, sc.cam_T_target, n_blocks)


def _refine(sc, C, cam_model: str, covariance: str = "model"):
    lin = solve(sc.base_T_flange, C, sc.configuration)
    return refine(
        sc.base_T_flange, C, sc.configuration, lin.X, lin.Y, cam_sigma_deg=0.1, cam_sigma_mm=0.5,
        loss="huber", estimate_noise=True, cam_model=cam_model, covariance=covariance, **ROBOT,
    )  # fmt: skip


def _error(T, T_true):
    return np.concatenate([se3.rotvec_from_matrix(T[:3, :3] @ T_true[:3, :3].T), T[:3, 3] - T_true[:3, 3]])


@pytest.mark.parametrize("configuration", [EIH, E2H])
def test_camera_axes_components_are_recovered_from_the_data(configuration):
    """60 poses: tilt and depth within 20 % of the truth (measured within 13 %); roll and lateral, whose
    residuals the robot's noise moves alike (0.02 deg, 0.2 mm), within a factor 2 (measured 0.62-0.90x,
    0.76-0.91x); the anisotropy seen."""
    sc, C = _scene(3, configuration, 60)
    s = _refine(sc, C, "camera_axes").noise.sigmas
    tilt, roll = np.degrees(s["cam_rad_tilt"]), np.degrees(s["cam_rad_roll"])
    lateral, depth = 1e3 * s["cam_m_lateral"], 1e3 * s["cam_m_depth"]
    assert tilt == pytest.approx(TILT_DEG, rel=0.2) and depth == pytest.approx(DEPTH_MM, rel=0.2)
    assert 0.5 < roll / ROLL_DEG < 2.0 and 0.5 < lateral / LATERAL_MM < 2.0
    assert tilt / roll > 3.0 and depth / lateral > 4.0


def test_camera_axes_beat_isotropic_on_anisotropic_noise_and_their_nees_is_right():
    """12 seeds, 25 poses, eye-in-hand: the camera-frame model's X error (rotation in rad and translation
    in units of 100 m, one norm) is smaller than the isotropic model's (measured: RMS 0.62e-3 against
    1.09e-3, ratio 0.57) and its NEES over the 12 parameters is near 1 (measured 1.22; isotropic 0.94)."""
    err = {"camera_axes": [], "isotropic": []}
    nees = []
    for seed in range(12):
        sc, C = _scene(100 + seed, EIH, 25)
        for model in err:
            r = _refine(sc, C, model)
            e = np.concatenate([_error(r.X, sc.X), _error(r.Y, sc.Y)])
            err[model].append(np.linalg.norm(e[:6] * [1, 1, 1, 1e-2, 1e-2, 1e-2]))
            if model == "camera_axes":
                nees.append(float(e @ np.linalg.solve(r.covariance, e)) / 12)
    rms = {m: float(np.sqrt(np.mean(np.square(v)))) for m, v in err.items()}
    assert rms["camera_axes"] < 0.85 * rms["isotropic"], rms
    assert 0.6 < float(np.mean(nees)) < 1.6, nees


def test_the_jackknife_covers_errors_shared_by_neighbouring_poses():
    """Camera errors shared by runs of 3 consecutive poses (60 poses, 16 seeds): the model's covariance is
    too small (measured NEES 1.55) and the linearised block jackknife (20 blocks of 3) scales it up to the
    errors (measured NEES 0.98, factor 1.6 in variance). Runs longer than the blocks are only partly covered
    (runs of 6: NEES 2.7 -> 1.7). On independent poses the factor stays near 1."""
    nees_model, nees_reported = [], []
    for seed in range(16):
        sc, C = _scene(200 + seed, EIH, 60, n_blocks=20)
        r = _refine(sc, C, "camera_axes", "model_or_jackknife")
        e = np.concatenate([_error(r.X, sc.X), _error(r.Y, sc.Y)])
        nees_model.append(e @ np.linalg.solve(r.diagnostics["covariance_model"], e) / 12)
        nees_reported.append(e @ np.linalg.solve(r.covariance, e) / 12)
        factor = max(r.diagnostics["jackknife_factor"], 1.0)
        assert np.allclose(r.covariance, factor * r.diagnostics["covariance_model"])
    assert np.mean(nees_model) > 1.3 and 0.6 < np.mean(nees_reported) < 1.4, (nees_model, nees_reported)
    sc, C = _scene(7, EIH, 60)
    r = _refine(sc, C, "camera_axes", "model_or_jackknife")
    assert 0.5 < r.diagnostics["jackknife_factor"] < 1.6, r.diagnostics["jackknife_factor"]


def test_noise_free_is_exact_with_the_camera_axes_model():
    sc = make_scene(np.random.default_rng(5), E2H, n=12)
    r = _refine(sc, sc.cam_T_target, "camera_axes", "model_or_jackknife")
    assert np.max(np.abs(_error(r.X, sc.X))) < 1e-9 and np.max(np.abs(_error(r.Y, sc.Y))) < 1e-9


def test_unknown_camera_model_is_refused():
    sc = make_scene(np.random.default_rng(5), E2H, n=6)
    with pytest.raises(InputError, match="cam_model"):
        _refine(sc, sc.cam_T_target, "diagonal")
