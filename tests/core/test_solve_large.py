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
