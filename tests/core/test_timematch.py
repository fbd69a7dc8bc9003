"""Robot poses at image stamps: interpolation, tolerance, motion, clock offset."""

from __future__ import annotations

import numpy as np
import pytest

from handeye_cli.core import se3
from handeye_cli.core.timematch import estimate_time_offset, match_poses
from tests import real_data


def _continuous(t_s: np.ndarray) -> np.ndarray:
    """A flange turning and sliding smoothly: a different pose at every instant."""
    rv = np.stack([0.4 * np.sin(1.3 * t_s), 0.3 * np.sin(0.7 * t_s + 1.0), 0.5 * np.sin(0.9 * t_s)], -1)
    t = np.stack([0.1 * np.sin(0.5 * t_s), 0.2 * np.cos(0.4 * t_s), 0.05 * t_s], -1)
    return se3.make_T(se3.matrix_from_rotvec(rv), t)


def test_interpolated_pose_at_a_stamp_between_samples():
    t_rob = np.arange(0, 10_000_000_000, 20_000_000)  # 50 Hz for 10 s
    P = _continuous(t_rob / 1e9)
    stamps = np.array([1_010_000_000, 5_003_000_000, 7_000_000_000])
    m = match_poses(stamps, t_rob, P, max_dt_ns=15_000_000)
    assert m.ok.all()
    np.testing.assert_array_equal(m.dt_ns, [10_000_000, 3_000_000, 0])
    np.testing.assert_allclose(m.base_T_flange[2], P[350], atol=1e-12)
    # halfway between two samples: the SLERP midpoint, and within interpolation error of the truth
    mid = se3.interpolate_T(P[50], P[51], 0.5)
    np.testing.assert_allclose(m.base_T_flange[0], mid, atol=1e-12)
    truth = _continuous(np.array([1.01]))[0]
    assert se3.translation_distance(m.base_T_flange[0], truth) < 1e-5


def test_no_pose_outside_the_stream_or_beyond_max_dt():
    t_rob = np.array([0, 10, 20, 100, 110], dtype=np.int64) * 1_000_000
    P = _continuous(t_rob / 1e9)
    stamps = np.array([-5, 15, 60, 105, 200], dtype=np.int64) * 1_000_000
    m = match_poses(stamps, t_rob, P, max_dt_ns=10_000_000)
    # -5 ms before the stream, 60 ms is 40 ms from a sample, 200 ms after the stream
    np.testing.assert_array_equal(m.ok, [False, True, False, True, False])
    np.testing.assert_array_equal(m.base_T_flange[2], np.eye(4))  # never another frame's pose


def test_moving_images_are_flagged_by_speed():
    t_rob = np.arange(0, 3_000_000_000, 10_000_000)
    P = np.tile(np.eye(4), (len(t_rob), 1, 1))
    moving = (t_rob > 1_000_000_000) & (t_rob < 2_000_000_000)
    P[:, 0, 3] = np.cumsum(np.where(moving, 0.002, 0.0))  # 0.2 m/s during the middle second
    m = match_poses(np.array([500, 1500, 2500]) * 1_000_000, t_rob, P, max_dt_ns=10_000_000)
    np.testing.assert_allclose(m.speed_m_s, [0.0, 0.2, 0.0], atol=1e-9)
    np.testing.assert_array_equal(m.moving(0.01, np.deg2rad(1.0)), [False, True, False])


def test_clock_offset_recovered_from_continuous_motion():
    rng = np.random.default_rng(0)
    t_rob = np.arange(0, 30_000_000_000, 10_000_000)  # 100 Hz
    true_offset = 37_000_000  # the camera clock runs 37 ms ahead
    capture = np.sort(rng.uniform(0.5e9, 29.5e9, 120)).astype(np.int64)
    X = se3.make_T(se3.matrix_from_rotvec(np.array([0.1, -0.2, 0.3])), [0.05, 0.0, 0.1])
    Y = se3.make_T(se3.Rx(np.pi), [0.6, 0.1, 0.0])
    P_true = _continuous(capture / 1e9)
    C = se3.invert_T(P_true @ X) @ Y  # eye-in-hand chain
    offset, grid, cost = estimate_time_offset(
        capture + true_offset, C, t_rob, _continuous(t_rob / 1e9), search_ns=100_000_000, step_ns=5_000_000
    )
    assert abs(offset - true_offset) < 1_000_000  # within 1 ms
    assert cost.min() < 0.01 * np.median(cost)  # 37 ms is off the 5 ms grid: not zero, but far below


def test_clock_offset_on_real_streams():
    """ETHZ robot arm + SR300 streams: the camera and robot clocks agree to a few ms.

    Measured: 4.7 ms (every 3rd camera pose, +/-300 ms searched in 10 ms steps), the cost 1.8x its
    minimum at the ends of the search; the source's own tool estimates such an offset as part of its
    evaluation (Furrer et al. 2017).
    """
    folder = real_data.require("ethz-asl-robot-arm-sr300")
    rows_r = np.loadtxt(
        folder / "robot_arm_complete_bag_color_and_ir_base_link_sr300_hinge.csv", delimiter=","
    )
    rows_c = np.loadtxt(folder / "robot_arm_complete_bag_color_and_ir_target_ir.csv", delimiter=",")
    t_r = np.round(rows_r[:, 0] * 1e9).astype(np.int64)
    t_c = np.round(rows_c[::3, 0] * 1e9).astype(np.int64)
    P = se3.make_T(se3.matrix_from_quat_xyzw(rows_r[:, 4:8]), rows_r[:, 1:4])
    C = se3.invert_T(se3.make_T(se3.matrix_from_quat_xyzw(rows_c[::3, 4:8]), rows_c[::3, 1:4]))
    offset, grid, cost = estimate_time_offset(t_c, C, t_r, P, search_ns=300_000_000, step_ns=10_000_000)
    assert abs(offset) < 20_000_000
    # one minimum, in the middle: a third of a second away the invariant fits clearly worse
    assert cost[0] > 1.5 * cost.min() and cost[-1] > 1.5 * cost.min()
    assert abs(grid[np.argmin(cost)]) <= 20_000_000


@pytest.mark.parametrize("n", [0, 1])
def test_too_few_robot_samples_match_nothing(n):
    m = match_poses(np.array([5]), np.arange(n), np.tile(np.eye(4), (n, 1, 1)), max_dt_ns=10)
    assert not m.ok.any()
