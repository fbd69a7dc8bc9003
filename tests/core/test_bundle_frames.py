"""The corner bundle's robust loss per frame, on its robot prior (issue 11 item 3, issue 10 item 5).

docs/noise-estimation.md#frames-the-chain-cannot-close. Sessions from ``tests/core/test_bundle.py``'s
``record`` (12 poses, 7 x 6 chessboard, 0.3 px corners, robot 0.2 mm / 0.02 deg), with the defaults
of ``solve``: noise estimated from the residuals, corner sigma from the PnP residuals.
"""

from __future__ import annotations

import numpy as np
import pytest

from handeye_cli.core import se3
from handeye_cli.core.solve.bundle import bundle_adjust
from handeye_cli.core.solve.variance import frame_weights, mad_sigma
from tests.core.test_bundle import SIGMAS, point_error_mm, record

DEFAULTS = {"robot_sigma_mm": 0.2, "robot_sigma_deg": 0.02, "corner_sigma_px": None, "estimate_noise": True}
#: The gross error of one reported robot pose: 2 deg and 10 mm (a 4-DOF robot: 2 deg of yaw).
GROSS_DEG, GROSS_MM = 2.0, 10.0


def _gross(P: np.ndarray, k: int, dof: int) -> np.ndarray:
    P = P.copy()
    rot = np.radians(np.full(3, GROSS_DEG / np.sqrt(3)) if dof == 6 else [0.0, 0.0, GROSS_DEG])
    P[k] = se3.exp_se3(np.r_[rot, np.full(3, 1e-3 * GROSS_MM / np.sqrt(3))]) @ P[k]
    return P


def _run(case: str, seeds, *, with_linear: bool) -> dict:
    """Point error of X (mm) clean, with one gross pose (frame ``(3 + 5 seed) % 12``), and that linear."""
    out: dict = {"clean": [], "hit": [], "linear": [], "weights": [], "clean_weights": [], "bad": []}
    for seed in seeds:
        rec = record(case, seed)
        sc = rec.scenario
        k = (3 + 5 * seed) % 12
        dof = 6 if case.endswith("6dof") else 4
        args = (rec.observations, sc.cameras, sc.board.object_points(), sc.configuration)
        kw = {**DEFAULTS, "constraint": rec.constraint}
        clean = bundle_adjust(rec.base_T_flange, *args, **kw)
        hit = bundle_adjust(_gross(rec.base_T_flange, k, dof), *args, **kw)
        out["clean"].append(point_error_mm(clean.X, sc.X, rec.cam_T_target))
        out["hit"].append(point_error_mm(hit.X, sc.X, rec.cam_T_target))
        out["weights"].append(hit.frame_weight)
        out["clean_weights"].append(clean.frame_weight)
        out["bad"].append(k)
        if with_linear:
            lin = bundle_adjust(_gross(rec.base_T_flange, k, dof), *args, **kw, loss="linear")
            out["linear"].append(point_error_mm(lin.X, sc.X, rec.cam_T_target))
    return out


def test_frame_weights_keep_clean_frames_and_drop_a_gross_one():
    rng = np.random.default_rng(0)
    z = rng.normal(size=(12, 6))
    clean = frame_weights(z, "huber", 2.0, floor=1.0, outlier_factor=3.0)
    assert np.all(clean.weights == 1.0) and clean.mad_scale == pytest.approx(mad_sigma(z))
    z[4] = 10.0  # u = 10 scales: beyond 3 x 2
    hit = frame_weights(z, "huber", 2.0, floor=1.0, outlier_factor=3.0)
    assert hit.weights[4] == 0.0 and np.all(np.delete(hit.weights, 4) == 1.0)
    z[4] = 3.0  # 3 scales: bent, not dropped (Huber: f / u)
    bent = frame_weights(z, "huber", 2.0, floor=1.0, outlier_factor=3.0)
    assert 0.4 < bent.weights[4] < 1.0
    assert bent.weights[4] == pytest.approx(2.0 * bent.scale / bent.statistic[4])
    assert np.all(frame_weights(z, "linear", 2.0, floor=1.0, outlier_factor=3.0).weights == 1.0)
    # a set that agrees better than its sigmas say is weighed at the model's scale: a frame 3x the
    # others but within 2 sigmas of the model keeps its weight
    small = 0.1 * rng.normal(size=(12, 6))
    small[7] *= 3.0
    floored = frame_weights(small, "huber", 2.0, floor=1.0, outlier_factor=3.0)
    assert floored.scale == 1.0 and floored.mad_scale < 0.2 and np.all(floored.weights == 1.0)
    # a frame the data do not check (no corners) keeps weight 1 and is out of the scale
    z[2] = np.nan
    assert frame_weights(z, "huber", 2.0, floor=1.0, outlier_factor=3.0).weights[2] == 1.0


def test_robot_statistics_are_standard_normal_on_the_model():
    """With the sigmas true (fixed), the frames' standardised robot corrections are N(0, 1) each.

    3 seeds x 12 frames, ``u^2`` a chi-square(6) / 6 (mean 1, 1-sigma 0.17 over 12 frames). Measured:
    mean u^2 0.91 (1.04, 0.99, 0.69 per seed). The raw whitened corrections have a MAD scale of 0.53
    (0.42 to 0.62): shrunk by the prior rows' redundancy, so a fixed threshold on them would be off
    by that much.
    """
    z_all, raw = [], []
    for seed in range(3):
        rec = record("eye_in_hand_6dof", seed)
        r = rec.bundle(loss="linear")
        assert np.all(r.frame_weight == 1.0)
        u = r.frame_statistic
        z_all.append(u)
        raw.append(np.c_[np.radians(r.robot_correction_deg) / np.radians(SIGMAS["robot_sigma_deg"]),
                         r.robot_correction_mm / SIGMAS["robot_sigma_mm"]])  # fmt: skip
    u2 = np.concatenate(z_all) ** 2
    assert 0.7 < np.mean(u2) < 1.3
    assert mad_sigma(np.concatenate(raw)) < 0.8  # the raw corrections are shrunk: standardising matters


def test_one_frame_with_a_gross_robot_error_is_dropped_and_x_stays_as_clean():
    """One pose 2 deg / 10 mm off (passes as a motion: no pair check flags a single pose's offset).

    2 seeds (the 8-seed version is slow). Measured, eye-in-hand 6-DOF: error of X 0.513 / 0.891 mm
    against 0.536 / 0.890 clean, the bad frame at weight 0 (statistic 21 and 25 sigmas), no clean
    frame down-weighted; the linear loss 2.12 mm on seed 0.
    """
    res = _run("eye_in_hand_6dof", [0, 2], with_linear=False)
    assert np.mean(res["hit"]) <= 1.2 * np.mean(res["clean"]), res
    for w, cw, k in zip(res["weights"], res["clean_weights"], res["bad"], strict=True):
        assert w[k] == 0.0 and np.all(np.delete(w, k) == 1.0) and np.all(cw == 1.0)
    rec = record("eye_in_hand_6dof", 0)
    sc = rec.scenario
    linear = bundle_adjust(
        _gross(rec.base_T_flange, 3, 6), rec.observations, sc.cameras, sc.board.object_points(),
        sc.configuration, **DEFAULTS, loss="linear",
    )  # fmt: skip
    assert point_error_mm(linear.X, sc.X, rec.cam_T_target) > 3.0 * res["clean"][0]


@pytest.mark.slow
@pytest.mark.parametrize("case", ["eye_in_hand_6dof", "eye_to_hand_4dof"])
def test_gross_robot_error_over_seeds(case):
    """8 seeds (6 on 4-DOF), the bad frame a different one each seed.

    Measured: eye-in-hand 6-DOF mean error of X 0.92x the clean one (per seed 0.65 to 1.23), the
    linear loss 6.7x; eye-to-hand 4-DOF 0.98x (0.92 to 1.13), the linear loss 1.67x. The bad frame
    dropped in every seed, no clean frame down-weighted.
    """
    seeds = range(8) if case.endswith("6dof") else range(6)
    res = _run(case, seeds, with_linear=True)
    assert np.mean(res["hit"]) <= 1.2 * np.mean(res["clean"]), res
    assert np.mean(res["linear"]) > 1.4 * np.mean(res["clean"]), res
    for w, cw, k in zip(res["weights"], res["clean_weights"], res["bad"], strict=True):
        assert w[k] < 0.2 and np.sum(np.delete(w, k) < 1.0) <= 1 and np.sum(cw < 1.0) <= 1
