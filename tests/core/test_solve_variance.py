"""Noise estimated from the residuals (variance components) and an honest covariance (issue 10 item 5).

Sessions from the simulator (``tests/core/test_bundle.py``'s ``record``: 12 poses, 7 x 6 chessboard,
0.3 px corners) with the robot 5x worse and 5x better than the stated prior of 0.2 mm / 0.02 deg.
"""

from __future__ import annotations

import numpy as np
import pytest

from handeye_cli.core.solve.variance import group_redundancy, mad_sigma
from tests.core.test_bundle import left_error, record

PRIOR = {"robot_sigma_mm": 0.2, "robot_sigma_deg": 0.02}


def _errors(factor: float) -> dict:
    return {"corner_noise_px": 0.3, "robot_noise_mm": 0.2 * factor, "robot_noise_deg": 0.02 * factor}


def _nees(case: str, factor: float, seeds, **kwargs) -> tuple[list[float], list]:
    nees, results = [], []
    for seed in seeds:
        rec = record(case, seed, errors=_errors(factor))
        r = rec.bundle(corner_sigma_px=None, **PRIOR, **kwargs)
        sc = rec.scenario
        e = np.concatenate([left_error(r.X, sc.X), left_error(r.Y, sc.Y)])
        nees.append(float(e @ np.linalg.solve(r.covariance[:12, :12], e)) / 12)
        results.append(r)
    return nees, results


def test_redundancies_add_up_to_the_degrees_of_freedom():
    rng = np.random.default_rng(0)
    J = rng.normal(size=(40, 7))
    cov = np.linalg.inv(J.T @ J)
    groups = {"a": np.arange(0, 25), "b": np.arange(25, 40)}
    r = group_redundancy(J, cov, groups)
    assert r["a"] + r["b"] == pytest.approx(40 - 7, abs=1e-9)
    H = J @ cov @ J.T
    assert r["b"] == pytest.approx(15 - np.trace(H[25:, 25:]), abs=1e-9)
    assert mad_sigma(rng.normal(0.0, 2.0, 20000)) == pytest.approx(2.0, rel=0.03)


def test_robot_5x_worse_than_stated_is_found_and_the_covariance_follows():
    """2 seeds (the 20-seed version is marked slow). Robot truly 1 mm / 0.1 deg, stated 0.2 / 0.02.

    Trusting the prior, mean NEES / dof is far above 1 (measured 11.9 over 6 seeds); estimated, near 1.
    """
    nees_fixed, _ = _nees("eye_in_hand_6dof", 5.0, [0])
    nees, results = _nees("eye_in_hand_6dof", 5.0, [0, 1], estimate_noise=True)
    assert nees_fixed[0] > 3.0
    assert 0.4 < np.mean(nees) < 2.5
    for r in results:
        assert r.noise is not None and r.noise.converged
        assert r.noise.estimated["robot_m"] and r.noise.estimated["robot_rad"]
        assert 0.6 < r.robot_sigma_mm < 1.5  # truth 1.0 mm
        assert 0.05 < r.robot_sigma_deg < 0.15  # truth 0.1 deg
        assert r.corner_sigma_px == pytest.approx(0.3, rel=0.1)


def test_robot_5x_better_than_stated():
    """2 seeds: robot truly 0.04 mm / 0.004 deg; the translation sigma comes out near the truth."""
    nees, results = _nees("eye_in_hand_6dof", 0.2, [0, 1], estimate_noise=True)
    assert 0.4 < np.mean(nees) < 2.5
    for r in results:
        assert r.robot_sigma_mm < 0.1


def test_noise_free_stays_exact_with_the_estimate():
    rec = record(
        "eye_in_hand_6dof", 3, errors={"corner_noise_px": 0.0, "robot_noise_mm": 0.0, "robot_noise_deg": 0.0}
    )
    r = rec.bundle(corner_sigma_px=None, estimate_noise=True, **PRIOR)
    sc = rec.scenario
    assert np.max(np.abs(left_error(r.X, sc.X))) < 1e-9
    assert np.max(np.abs(left_error(r.Y, sc.Y))) < 1e-9


@pytest.mark.slow
@pytest.mark.parametrize("case", ["eye_in_hand_6dof", "eye_to_hand_4dof"])
@pytest.mark.parametrize("factor", [5.0, 0.2])
def test_nees_over_20_seeds_with_the_robot_5x_off_the_prior(case, factor):
    """Mean NEES / 12 over 20 seeds within the issue's must-hold [0.5, 2] (the aim is [0.7, 1.4]).

    Measured over 8 seeds: 1.39 / 1.47 (6-DOF eye-in-hand, robot 5x worse / better), 1.24 / 1.23
    (4-DOF eye-to-hand); trusting the prior instead, 11.9 and 0.59 (6-DOF).
    """
    nees, _ = _nees(case, factor, range(20), estimate_noise=True)
    assert 0.5 < np.mean(nees) < 2.0
