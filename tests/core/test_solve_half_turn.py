"""Motions near a half turn (issue 11 item 4): every solver agrees with the truth and with OpenCV.

Eye-in-hand, 10 poses whose consecutive motions turn by 179.7 to 180 deg about random axes, plus a few
small motions; 0.2 deg / 0.1 mm noise on the camera poses. Near a half turn the quaternion and
rotation-vector solvers cannot tell the axis sign from noise; they drop such motions
(``HALF_TURN_LIMIT_DEG``), as OpenCV does since PR #24897.
"""

from __future__ import annotations

import numpy as np
import pytest

from handeye_cli.core import se3
from handeye_cli.core.solve import solve
from handeye_cli.core.solve.classic import HALF_TURN_LIMIT_DEG
from handeye_cli.core.solve.opencv import opencv_hand_eye
from handeye_cli.errors import UnsolvableError
from handeye_cli.model import Configuration

EIH = Configuration.eye_in_hand


def _half_turn_set(seed: int, n: int = 10, noise: bool = True):
    rng = np.random.default_rng(seed)
    X = se3.make_T(se3.matrix_from_rotvec(rng.normal(0, 0.5, 3)), rng.normal(0, 0.05, 3))
    Y = se3.make_T(se3.matrix_from_rotvec(rng.normal(0, 0.5, 3)), [0.5, 0.1, 0.0])
    R = [np.eye(3)]
    for i in range(1, n):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        angle = np.radians(rng.uniform(179.7, 180.0)) if i % 3 else np.radians(rng.uniform(10, 40))
        R.append(R[-1] @ se3.matrix_from_rotvec(angle * axis))
    P = np.stack([se3.make_T(r, rng.normal(0, 0.2, 3) + [0.4, 0, 0.5]) for r in R])
    C = se3.invert_T(X) @ se3.invert_T(P) @ Y
    if noise:
        d = np.concatenate([rng.normal(0, np.radians(0.2), (n, 3)), rng.normal(0, 1e-4, (n, 3))], axis=1)
        C = C @ se3.exp_se3(d)
    return P, C, X


@pytest.mark.parametrize("solver", ["tsai", "park", "horaud", "daniilidis", "kronecker", "andreff"])
def test_half_turns_are_handled_and_agree_with_opencv(solver):
    worst = 0.0
    for seed in range(4):
        P, C, X = _half_turn_set(seed)
        r = solve(P, C, EIH, solver=solver, pairs="all")  # OpenCV forms every pair too
        err = np.degrees(se3.rotation_distance(r.X[:3, :3], X[:3, :3]))
        worst = max(worst, err)
        if solver in ("tsai", "park", "horaud", "daniilidis"):
            assert r.diagnostics["n_half_turns_dropped"] > 0
        if solver in ("tsai", "park", "horaud"):
            # measured: within 0.32 deg of OpenCV's (which filters Tsai's pairs); OpenCV's Daniilidis
            # keeps the half turns and is 0.7 to 1.4 deg off the truth here, so only the truth judges ours
            X_cv = opencv_hand_eye(P, C, EIH, solver)
            assert np.degrees(se3.rotation_distance(r.X[:3, :3], X_cv[:3, :3])) < 0.5
    # measured: at most 0.15 deg for every solver; without the filter tsai was 9.6 deg off, daniilidis 1.5
    assert worst < 0.3, worst


def test_noise_free_half_turns_exact_and_refusal_names_the_reason():
    P, C, X = _half_turn_set(7, noise=False)
    for solver in ("tsai", "park", "horaud", "daniilidis", "kronecker"):
        r = solve(P, C, EIH, solver=solver, pairs="consecutive")
        assert np.max(np.abs(r.X - X)) < 1e-9, solver
    # only half turns: the quaternion solvers refuse, by name, the matrix solvers solve
    rng = np.random.default_rng(1)
    R = [np.eye(3)]
    for _ in range(4):
        axis = rng.normal(size=3)
        R.append(R[-1] @ se3.matrix_from_rotvec(np.radians(175.0) * axis / np.linalg.norm(axis)))
    P2 = np.stack([se3.make_T(r, rng.normal(0, 0.2, 3)) for r in R])
    C2 = se3.invert_T(X) @ se3.invert_T(P2) @ se3.make_T(np.eye(3), [0.5, 0, 0])
    with pytest.raises(UnsolvableError, match=f"less than {HALF_TURN_LIMIT_DEG:g} deg"):
        solve(P2, C2, EIH, solver="tsai", pairs="consecutive")
    assert np.max(np.abs(solve(P2, C2, EIH, solver="kronecker", pairs="consecutive").X - X)) < 1e-9
