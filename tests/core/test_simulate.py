"""The simulator's session: ground truth chains, stamps, errors and outliers."""

from __future__ import annotations

import numpy as np
import pytest

from handeye_cli.convert import scenario_from_dict
from handeye_cli.core import se3
from handeye_cli.core import simulate as sim
from handeye_cli.model import Configuration
from tests.scenarios import scenario_doc


def _session(configuration: str, robot_type: str, seed: int = 0, **overrides) -> sim.Session:
    sc = scenario_from_dict(scenario_doc(configuration, robot_type, **overrides), "test")
    return sim.simulate_session(sc, np.random.default_rng(seed))


CASES = [
    ("eye_to_hand", "parallel4"),
    ("eye_in_hand", "arm6"),
    ("eye_to_hand", "arm6"),
    ("eye_in_hand", "parallel4"),
]


@pytest.mark.parametrize(("configuration", "robot"), CASES)
def test_every_frame_closes_the_chain_exactly(configuration, robot):
    ses = _session(configuration, robot)
    sc = ses.scenario
    for f in ses.frames:
        P, C = f.base_T_flange, f.cam_T_target["cam0"]
        if sc.configuration is Configuration.eye_to_hand:
            lhs, rhs = P @ sc.Y, sc.X @ C  # P Y = X C
        else:
            lhs, rhs = P @ sc.X @ C, sc.Y  # P X C = Y
        np.testing.assert_allclose(lhs, rhs, atol=1e-12)
        # the second camera sees the board through the rig transform
        np.testing.assert_allclose(sc.cam0_T_cams[1] @ f.cam_T_target["cam1"], C, atol=1e-12)


@pytest.mark.parametrize(("configuration", "robot"), CASES)
def test_noise_free_reported_pose_at_the_image_stamp_is_the_true_pose(configuration, robot):
    ses = _session(configuration, robot)
    for f in ses.frames:
        np.testing.assert_allclose(sim.reported_pose_at(ses, f.stamp_ns), f.base_T_flange, atol=1e-9)


@pytest.mark.parametrize("flange_z", ["up", "down"])
def test_parallel_robot_rotates_about_base_z_only(flange_z):
    ses = _session("eye_to_hand", "parallel4", robot={"flange_z": flange_z})
    sign = 1.0 if flange_z == "up" else -1.0
    R = np.stack([f.base_T_flange[:3, :3] for f in ses.frames])
    np.testing.assert_allclose(R[:, :, 2], np.tile([0.0, 0.0, sign], (len(R), 1)), atol=1e-12)
    t = np.stack([f.base_T_flange[:3, 3] for f in ses.frames])
    rb = ses.scenario.robot
    radius = np.linalg.norm(t[:, :2] - rb.cylinder_center_m[:2], axis=1)
    assert radius.max() <= rb.cylinder_radius_m + 1e-12
    assert np.abs(t[:, 2] - rb.cylinder_center_m[2]).max() <= rb.cylinder_height_m / 2 + 1e-12
    assert np.ptp(t[:, 2]) > 0.01  # heights vary: needed for observability (docs/four-dof.md)


def test_same_seed_same_session_and_another_seed_differs():
    a, b = _session("eye_in_hand", "arm6", seed=3), _session("eye_in_hand", "arm6", seed=3)
    c = _session("eye_in_hand", "arm6", seed=4)
    np.testing.assert_array_equal(a.robot_reported, b.robot_reported)
    assert [f.stamp_ns for f in a.frames] == [f.stamp_ns for f in b.frames]
    assert not np.allclose(a.frames[0].base_T_flange, c.frames[0].base_T_flange)


def test_robot_noise_has_the_stated_size():
    ses = _session(
        "eye_in_hand", "arm6", errors={"robot_noise_mm": 0.5, "robot_noise_deg": 0.1}, robot={"n_poses": 60}
    )
    err_m, err_deg = [], []
    for f in ses.frames:
        R = sim.reported_pose_at(ses, f.stamp_ns)
        err_m.append(R[:3, 3] - f.base_T_flange[:3, 3])
        err_deg.append(np.rad2deg(se3.rotvec_from_matrix(f.base_T_flange[:3, :3].T @ R[:3, :3])))
    # 180 samples per quantity: the sample sigma is within ~15 % of the truth
    assert np.std(err_m) * 1e3 == pytest.approx(0.5, rel=0.2)
    assert np.std(err_deg) == pytest.approx(0.1, rel=0.2)


def test_scale_error_and_time_offset():
    ses = _session(
        "eye_to_hand", "parallel4", errors={"robot_scale": [0.005, 0.0, 0.0], "time_offset_ms": 20.0}
    )
    for f in ses.frames:
        assert f.stamp_ns - f.capture_ns == 20_000_000
        # during the dwell the scaled x is reported, shifted in time by the offset
        reported = sim.reported_pose_at(ses, f.capture_ns)
        assert reported[0, 3] == pytest.approx(1.005 * f.base_T_flange[0, 3], abs=1e-12)
        assert reported[1, 3] == pytest.approx(f.base_T_flange[1, 3], abs=1e-12)


def test_outliers_are_marked_and_misbehave_as_named():
    outliers = [{"kind": "wrong_pose", "count": 1}, {"kind": "moving", "count": 1}, {"kind": "bad_detection"}]
    ses = _session("eye_to_hand", "parallel4", errors={"outliers": outliers}, robot={"n_poses": 8})
    sc = ses.scenario
    kinds = {f.outlier: f for f in ses.frames if f.outlier}
    assert set(kinds) == {"wrong_pose", "moving", "bad_detection"}
    wrong = kinds["wrong_pose"]
    # the image shows the previous stop, so the chain with the pose at its stamp breaks
    P = sim.reported_pose_at(ses, wrong.stamp_ns)
    gap = se3.translation_distance(P @ sc.Y, sc.X @ wrong.cam_T_target["cam0"])
    assert gap > 0.01
    moving = kinds["moving"]
    period_ns = (sc.robot.dwell_s + sc.robot.move_s) * 1e9
    phase_s = (moving.capture_ns % period_ns) / 1e9
    assert sc.robot.dwell_s < phase_s < sc.robot.dwell_s + sc.robot.move_s  # captured during a move


def test_too_many_outliers_is_an_input_error():
    from handeye_cli.errors import InputError

    with pytest.raises(InputError, match="more outliers than poses"):
        _session(
            "eye_to_hand",
            "parallel4",
            errors={"outliers": [{"kind": "moving", "count": 9}]},
            robot={"n_poses": 4},
        )


@pytest.mark.parametrize("noise_px", [0.0, 0.3])
def test_pose_level_corners_give_pnp_poses_within_the_noise(noise_px):
    ses = _session("eye_in_hand", "arm6", errors={"corner_noise_px": noise_px})
    rng = np.random.default_rng(1)
    cam = ses.scenario.cameras[0]
    t_err, r_err, rms = [], [], []
    for f in ses.frames:
        obs = sim.observe_corners(ses, f, cam, rng)
        true = f.cam_T_target["cam0"]
        t_err.append(se3.translation_distance(obs["cam_T_target"], true))
        r_err.append(np.rad2deg(se3.rotation_distance(obs["cam_T_target"][:3, :3], true[:3, :3])))
        rms.append(obs["reproj_rms_px"])
    if noise_px == 0.0:  # exact corners: PnP gives the true pose
        assert max(t_err) < 1e-8 and max(r_err) < 1e-6 and max(rms) < 1e-6
    else:  # 0.3 px on 24 corners of a 0.28 m board seen at 0.6 m by a 640 px camera
        assert 1e-5 < max(t_err) < 0.005
        assert 0.01 < max(r_err) < 1.0
        assert 0.15 < np.mean(rms) < 0.4  # ~0.3 px less the 6 fitted parameters


def test_objects_lie_in_the_workspace_and_are_seen_by_cam0():
    ses = _session("eye_to_hand", "parallel4", objects={"count": 3, "z_m": -0.86})
    assert ses.objects_in_base_m.shape == (3, 3)
    np.testing.assert_allclose(ses.objects_in_base_m[:, 2], -0.86)
    seen = sim.observe_objects(ses, 0, np.random.default_rng(0))
    for o, p in zip(seen, ses.objects_in_base_m, strict=True):
        np.testing.assert_allclose(
            se3.apply_T(ses.scenario.X, o["position_in_cam_m"][None])[0], p, atol=1e-12
        )
