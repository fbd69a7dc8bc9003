"""Jumps of a calibration between sessions, against the sessions' own uncertainty."""

from __future__ import annotations

import numpy as np
import pytest

from handeye_cli.core import se3
from handeye_cli.core.drift import find_jumps


def _sessions(n, rng, sigma_mm=0.5, sigma_deg=0.05):
    """n calibrations of one fixed mount, each off by its own 1-sigma noise."""
    X0 = se3.make_T(se3.matrix_from_rotvec(np.deg2rad([10.0, -5.0, 90.0])), [0.4, -0.1, 0.8])
    X = []
    for _ in range(n):
        dR = se3.matrix_from_rotvec(np.deg2rad(rng.normal(0, sigma_deg, 3)))
        X.append(se3.make_T(X0[:3, :3] @ dR, X0[:3, 3] + rng.normal(0, sigma_mm, 3) / 1e3))
    return np.array(X), np.full((n, 3), sigma_deg), np.full((n, 3), sigma_mm)


def test_a_moved_mount_is_the_one_jump_named():
    rng = np.random.default_rng(0)
    X, rs, ts = _sessions(12, rng)
    X[7:, 1, 3] += 0.004  # moved 4 mm along y from session 7 on
    X[7:, :3, :3] = X[7:, :3, :3] @ se3.Rz(np.deg2rad(1.0))  # and turned 1 deg
    jumps = find_jumps(X, rs, ts, k=4.0)
    assert [(j.before, j.after, j.what) for j in jumps] == [(6, 7, "t_y"), (6, 7, "rotation")]
    assert jumps[0].step == pytest.approx(4.0, abs=4 * 0.5 * np.sqrt(2))
    assert jumps[1].ratio > 1


def test_noise_within_the_sigmas_is_no_jump():
    rng = np.random.default_rng(1)
    X, rs, ts = _sessions(200, rng)
    # 3 combined sigmas per axis: about 0.27 % of steps per translation axis by chance
    jumps = find_jumps(X, rs, ts, k=4.0)
    assert len(jumps) <= 2


def test_unknown_sigma_is_not_judged_and_bad_shapes_are_refused():
    rng = np.random.default_rng(2)
    X, rs, ts = _sessions(3, rng)
    X[2, 0, 3] += 1.0
    ts[2] = np.nan
    assert not [j for j in find_jumps(X, rs, ts) if j.what.startswith("t_")]
    with pytest.raises(ValueError):
        find_jumps(X, rs[:2], ts)
    with pytest.raises(ValueError):
        find_jumps(X, rs, ts, k=0)
