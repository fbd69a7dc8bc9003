"""The pose-pair refinement's camera noise model at small n: empirical-Bayes shrinkage of the per-axis
camera sigmas (core/solve/refine_shrink.py; docs/solvers.md#how-the-bound-is-benchmarked), and the
realistic benchmark's bound against its own simulation (bench/bench_crlb.py)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from handeye_cli.core import se3
from handeye_cli.core.solve import refine_model as RM
from handeye_cli.core.solve import solve
from handeye_cli.core.solve.refine import refine
from handeye_cli.core.solve.refine_shrink import shrink_camera_axes, split_variance
from handeye_cli.model import Configuration
from tests.core.synth import make_scene

EIH = Configuration.eye_in_hand
PAIR = ("cam_rad_tilt", "cam_rad_roll")
FLOORS = dict.fromkeys(PAIR, 1e-9)


def _theta(tilt: float, roll: float) -> dict[str, float]:
    return {"cam_rad_tilt": tilt, "cam_rad_roll": roll, "robot_rad": 3e-4}


def test_a_split_within_its_sampling_error_is_pooled_at_the_weighted_log_mean():
    red = {"cam_rad_tilt": 16.0, "cam_rad_roll": 8.0, "robot_rad": 1.0}
    v = split_variance(16.0, 8.0)
    tilt, roll = 1e-3, 1e-3 * np.exp(0.5 * 0.9 * np.sqrt(v))  # log-variance split 0.9 of its sd
    out = shrink_camera_axes(_theta(tilt, roll), red, dict.fromkeys(red, True), FLOORS)
    mean = (16 * 2 * np.log(tilt) + 8 * 2 * np.log(roll)) / 24
    assert out["cam_rad_tilt"] == pytest.approx(out["cam_rad_roll"], rel=1e-12)
    assert 2 * np.log(out["cam_rad_tilt"]) == pytest.approx(mean, rel=1e-12)
    assert out["robot_rad"] == 3e-4  # only the camera's pairs


def test_a_clear_split_is_kept_and_an_unchecked_pair_is_left_alone():
    red = {"cam_rad_tilt": 40.0, "cam_rad_roll": 20.0, "robot_rad": 1.0}
    est = dict.fromkeys(red, True)
    out = shrink_camera_axes(_theta(5e-3, 1e-3), red, est, FLOORS)  # 5x in sigma: log-variance split 3.2
    d2 = (2 * np.log(5.0)) ** 2
    keep = 1 - split_variance(40.0, 20.0) / d2
    assert np.log(out["cam_rad_tilt"] / out["cam_rad_roll"]) == pytest.approx(keep * np.log(5.0), rel=1e-12)
    assert out["cam_rad_tilt"] / out["cam_rad_roll"] > 4.5
    est["cam_rad_roll"] = False  # held at its value: nothing to pool it with
    assert shrink_camera_axes(_theta(5e-3, 1.01e-3), red, est, FLOORS) == _theta(5e-3, 1.01e-3)


def _refine_sigmas(seed: int, n: int, anisotropic: bool, shrink: bool, monkeypatch) -> dict[str, float]:
    monkeypatch.setattr(RM, "shrink_camera_axes", shrink_camera_axes if shrink else (lambda t, *a: t))
    rng = np.random.default_rng(seed)
    sc = make_scene(
        rng, EIH, n=n, cam_rot_noise_deg=0.0 if anisotropic else 0.05,
        cam_trans_noise_mm=0.0 if anisotropic else 0.5, robot_rot_noise_deg=0.02, robot_trans_noise_mm=0.2,
    )  # fmt: skip
    C = sc.cam_T_target
    if anisotropic:  # camera-frame noise as PnP has it: tilt 5x roll, depth 5x lateral
        s = np.radians([0.2, 0.2, 0.04]), np.array([0.3, 0.3, 1.5]) * 1e-3
        d = rng.normal(size=(n, 6)) * np.concatenate(s)
        C = C.copy()
        C[:, :3, :3] = se3.matrix_from_rotvec(d[:, :3]) @ C[:, :3, :3]
        C[:, :3, 3] += d[:, 3:]
    lin = solve(sc.base_T_flange, C, EIH)
    r = refine(
        sc.base_T_flange, C, EIH, lin.X, lin.Y, cam_sigma_deg=0.05, cam_sigma_mm=0.5, robot_sigma_deg=0.02,
        robot_sigma_mm=0.2, loss="huber", estimate_noise=True, cam_model="camera_axes",
    )  # fmt: skip
    assert r.noise is not None
    return r.noise.sigmas


def test_isotropic_noise_is_pooled_and_a_pnp_like_split_kept_at_ten_poses(monkeypatch):
    """10 poses, 8 seeds. Isotropic camera noise: the tilt / roll and lateral / depth splits of the
    estimated sigmas shrink (measured: mean |log ratio| 0.38 -> 0.08 over both pairs, median 0 shrunk).
    Tilt 5x roll and depth 5x lateral: most of the split kept."""
    split = {True: [], False: []}
    for seed in range(8):
        for shrink in (True, False):
            s = _refine_sigmas(300 + seed, 10, False, shrink, monkeypatch)
            split[shrink].append(
                [
                    abs(np.log(s["cam_rad_tilt"] / s["cam_rad_roll"])),
                    abs(np.log(s["cam_m_lateral"] / s["cam_m_depth"])),
                ]
            )
    assert np.mean(split[True]) < 0.5 * np.mean(split[False]), split
    for seed in range(4):
        ratios = []
        for shrink in (True, False):
            s = _refine_sigmas(400 + seed, 10, True, shrink, monkeypatch)
            ratios.append(
                np.log([s["cam_rad_tilt"] / s["cam_rad_roll"], s["cam_m_depth"] / s["cam_m_lateral"]])
            )
        # measured: 0.80-0.94 of the unshrunk log split kept, ratios 2.8-15
        assert np.all(ratios[0] > 0.75 * ratios[1]) and np.all(ratios[0] > np.log(2.5)), ratios


def test_noise_free_is_exact_with_the_shrinkage():
    sc = make_scene(np.random.default_rng(11), EIH, n=10)
    lin = solve(sc.base_T_flange, sc.cam_T_target, EIH)
    r = refine(
        sc.base_T_flange, sc.cam_T_target, EIH, lin.X, lin.Y, cam_sigma_deg=0.05, cam_sigma_mm=0.5,
        robot_sigma_deg=0.02, robot_sigma_mm=0.2, loss="huber", estimate_noise=True, cam_model="camera_axes",
    )  # fmt: skip
    assert np.max(np.abs(r.X - sc.X)) < 1e-9 and np.max(np.abs(r.Y - sc.Y)) < 1e-9


def _realistic(scenario: str, n: int, seeds: int) -> np.ndarray:
    """Per-seed ``e^T B^-1 e / 3`` of the default with the PnP covariances, against the realistic bound."""
    import importlib.util

    if "_handeye_bench_crlb" not in sys.modules:  # by file: from the tests, `bench` is the folder
        path = Path(__file__).resolve().parents[2] / "bench" / "bench_crlb.py"
        spec = importlib.util.spec_from_file_location("_handeye_bench_crlb", path)
        assert spec is not None and spec.loader is not None
        sys.modules["_handeye_bench_crlb"] = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(sys.modules["_handeye_bench_crlb"])
    bench_crlb = sys.modules["_handeye_bench_crlb"]
    return np.array([bench_crlb._realistic_case(scenario, n, s)["covariances_eff"] for s in range(seeds)])


@pytest.mark.parametrize("scenario", ["eih_arm6_stereo", "e2h_parallel4"])
def test_the_realistic_bound_matches_its_simulation_fast(scenario):
    """6 simulated sessions of 20 poses (0.3 px corners through PnP): the default with the pose set's PnP
    covariances is near the bound of those covariances, per seed. Six seeds scatter the statistic by about
    +-0.17, so this catches a gross mismatch (a bound off by 1.5x or more) only; the bench's former errors
    (a 6-DOF bound taken with a 4-DOF robot, 1.1-1.3x; the 4-DOF height given exactly, 0.5-0.7x) are held
    by the 30-seed slow test below, within 0.8-1.2."""
    eff = np.sqrt(_realistic(scenario, 20, 6).mean(0))
    assert np.all((0.6 < eff) & (eff < 1.5)), eff


@pytest.mark.slow
@pytest.mark.parametrize("scenario", ["eih_arm6_stereo", "e2h_parallel4"])
def test_the_realistic_bound_matches_its_simulation(scenario):
    """30 sessions of 20 poses: per-seed statistic within 0.8-1.2 (measured in docs/solvers.md)."""
    eff = np.sqrt(_realistic(scenario, 20, 30).mean(0))
    assert np.all((0.8 < eff) & (eff < 1.2)), eff


def _nees_pose_pairs(configuration, factor: float, n: int, seeds) -> float:
    """Mean NEES / 12 of `solve`'s pose-pair default (stated robot 0.2 mm / 0.02 deg, true ``factor`` x)."""
    from types import SimpleNamespace

    from handeye_cli.stages.solve import SolveOptions
    from handeye_cli.stages.solve_refine import refine_pose_pairs

    nees = []
    for seed in seeds:
        sc = make_scene(
            np.random.default_rng(500 + seed), configuration, n=n, cam_rot_noise_deg=0.05, cam_trans_noise_mm=0.5,
            robot_rot_noise_deg=0.02 * factor, robot_trans_noise_mm=0.2 * factor,
        )  # fmt: skip
        start = solve(sc.base_T_flange, sc.cam_T_target, configuration)
        arrays = SimpleNamespace(
            base_T_flange=sc.base_T_flange, cam_T_target=sc.cam_T_target, configuration=configuration,
            cov_cam_T_target=None, indices=list(range(n)),
        )  # fmt: skip
        out = refine_pose_pairs(arrays, start, SolveOptions(), None)
        cov = np.zeros((12, 12))
        cov[:6, :6], cov[6:, 6:] = out["sigmas"][0]["covariance"], out["sigmas"][1]["covariance"]
        X, Y = out["X"], out["Y"]
        e = np.concatenate(
            [
                se3.rotvec_from_matrix(X[:3, :3] @ sc.X[:3, :3].T), X[:3, 3] - sc.X[:3, 3],
                se3.rotvec_from_matrix(Y[:3, :3] @ sc.Y[:3, :3].T), Y[:3, 3] - sc.Y[:3, 3],
            ]
        )  # fmt: skip
        nees.append(float(e @ np.linalg.solve(cov, e)) / 12)
    return float(np.mean(nees))


@pytest.mark.parametrize("factor", [5.0, 0.2])
def test_the_robot_5x_off_its_prior_is_honest_at_ten_poses_fast(factor):
    """8 seeds, 10 poses, eye-in-hand: mean NEES / 12 within [0.5, 2] (the slow test: 30 seeds)."""
    assert 0.5 < _nees_pose_pairs(EIH, factor, 10, range(8)) < 2.0


@pytest.mark.slow
@pytest.mark.parametrize("configuration", [EIH, Configuration.eye_to_hand])
@pytest.mark.parametrize("factor", [5.0, 0.2])
@pytest.mark.parametrize("n", [10, 20])
def test_the_robot_5x_off_its_prior_is_honest(configuration, factor, n):
    """30 seeds: mean NEES / 12 within [0.7, 1.4] (measured 0.97-1.25 with the shrinkage)."""
    assert 0.7 < _nees_pose_pairs(configuration, factor, n, range(30)) < 1.4
