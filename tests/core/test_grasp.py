"""Grasp targets: the maths of ``core.grasp`` and the ``grasp`` stage, on simulated objects with ground truth."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from handeye_cli.convert import UNKNOWNS, camera_from_dict, pose_with_matrix
from handeye_cli.core import grasp as core
from handeye_cli.core import se3
from handeye_cli.errors import InputError
from handeye_cli.io.schema import validate
from handeye_cli.io.views import Calibration, PoseSet
from handeye_cli.model import Configuration, pose_from_dict, pose_to_dict, schema_id
from handeye_cli.stages import grasp as stage
from handeye_cli.stages import simulate as sim_stage
from handeye_cli.stages import solve as solve_stage
from tests.scenarios import scenario_doc

PROVENANCE = {"tool": "handeye 0.1.0", "command": "handeye test", "parameters": {}, "inputs": {}}
#: (configuration, robot, objects' z in base): objects on the conveyor below a 4-DOF robot or the arm's table
CASES = [
    ("eye_to_hand", "parallel4", -0.85),
    ("eye_in_hand", "parallel4", -1.3),
    ("eye_to_hand", "arm6", 0.3),
    ("eye_in_hand", "arm6", 0.0),
]


@pytest.fixture
def rng():
    return np.random.default_rng(20240611)


def _session(configuration, robot, z_m, seed=0, **overrides):
    objects = {"count": 4, "z_m": z_m, **overrides.pop("objects", {})}
    scen = scenario_doc(configuration, robot, objects=objects, **overrides)
    s = sim_stage.run(scen, source="scenario.yaml", seed=seed)
    truth = sim_stage.ground_truth_doc(s, PROVENANCE)
    return truth, sim_stage.objects_doc(s, PROVENANCE)


def _calibration(truth: dict, X: np.ndarray | None = None, *, dof: int, **extra) -> dict:
    """A calibration artefact holding the true X (or the given one) and the truth's cameras."""
    cfg = Configuration(truth["configuration"])
    x_key, y_key = UNKNOWNS[cfg]
    X = pose_from_dict(truth[x_key], x_key) if X is None else X
    doc = {
        "schema": schema_id("calibration"),
        "configuration": cfg.value,
        "solver": "truth",
        "dof": dof,
        x_key: pose_with_matrix(X),
        y_key: truth[y_key],
        "cameras": truth["cameras"],
        **extra,
        "provenance": PROVENANCE,
    }
    return validate(doc, source="calib.yaml", kind="calibration")


def _run(calib: dict | Calibration, objects: dict, **options) -> dict:
    view = calib if isinstance(calib, Calibration) else Calibration.from_doc(calib, "calib.yaml")
    doc = stage.run(
        view,
        objects,
        objects_source="objects.yaml",
        options=stage.GraspOptions(**options),
        provenance=PROVENANCE,
    )
    return validate(doc, source="targets.yaml", kind="grasp_targets")


def _positions(doc: dict) -> np.ndarray:
    return np.array([[t["x_m"], t["y_m"], t["z_m"]] for t in doc["targets"]])


def _truth_positions(truth: dict) -> np.ndarray:
    return np.array([o["position_in_base_m"] for o in truth["objects"]])


def _axis_angle_deg(a: float, b: float) -> float:
    """Angle between two yaws as lines (mod 180 deg), degrees."""
    return abs((a - b + 90.0) % 180.0 - 90.0)


# --- core --------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("axis_yaw_deg", "yaw_range_deg", "prefer_deg", "expected_deg", "inside"),
    [
        (30.0, None, None, 30.0, True),
        (150.0, None, None, -30.0, True),  # nearest the centre of [-180, 180]
        (150.0, None, 120.0, 150.0, True),  # both in range: the one nearest the current yaw
        (-82.2, (-50.0, 50.0), None, None, False),
        (100.0, (-50.0, 50.0), None, None, False),
        (120.0, (-50.0, 50.0), None, -60.0, False),  # neither: the candidate nearest the range, unmoved
        (170.0, (-50.0, 50.0), None, -10.0, True),  # the axis is a line: yaw + 180 is the same grasp
        (10.0, (90.0, 400.0), 350.0, 370.0, True),  # multi-turn ranges keep the unwrapped yaw
        (50.0, (-50.0, 50.0), None, 50.0, True),  # a bound is inside
    ],
)
def test_select_yaw_picks_the_line_inside_the_range(
    axis_yaw_deg, yaw_range_deg, prefer_deg, expected_deg, inside
):
    rng = None if yaw_range_deg is None else tuple(np.deg2rad(yaw_range_deg))
    prefer = None if prefer_deg is None else np.deg2rad(prefer_deg)
    yaw, ok = core.select_yaw(np.deg2rad(axis_yaw_deg), rng, prefer)
    assert ok is inside
    assert _axis_angle_deg(np.rad2deg(yaw), axis_yaw_deg) < 1e-9
    if expected_deg is not None:
        assert np.rad2deg(yaw) == pytest.approx(expected_deg, abs=1e-9)


def test_yaw_of_axis_and_of_pose():
    assert np.rad2deg(core.yaw_of_axis(np.array([1.0, 1.0, 0.3]))) == pytest.approx(45.0)
    assert core.yaw_of_axis(np.array([0.01, 0.0, 1.0])) is None  # within 5 deg of vertical
    for flange_z in ("up", "down"):
        T = core.grasp_pose_4dof(np.zeros(3), np.deg2rad(-70.0), flange_z)
        assert np.rad2deg(core.yaw_of_pose(T)) == pytest.approx(-70.0)
        assert T[2, 2] == (1.0 if flange_z == "up" else -1.0)


def test_6dof_pose_has_z_along_the_approach_and_x_along_the_axis(rng):
    p = np.array([0.4, -0.1, 0.2])
    approach = rng.normal(size=3)
    axis = rng.normal(size=3)
    T, used = core.grasp_pose_6dof(p, approach, axis)
    assert used
    se3.check_se3(T)
    z = approach / np.linalg.norm(approach)
    np.testing.assert_allclose(T[:3, 2], z, atol=1e-12)
    x_expected = axis - z * (z @ axis)
    np.testing.assert_allclose(abs(T[:3, 0] @ x_expected / np.linalg.norm(x_expected)), 1.0, atol=1e-12)
    # the sign of the line follows the current gripper x (least rotation)
    T_flip, _ = core.grasp_pose_6dof(p, approach, axis, reference_x_in_base=-T[:3, 0])
    np.testing.assert_allclose(T_flip[:3, 0], -T[:3, 0], atol=1e-12)
    # an axis along the approach gives no x: the reference stands in
    T_ref, used = core.grasp_pose_6dof(p, [0, 0, -1.0], [0, 0, 1.0], reference_x_in_base=[0, 1.0, 0])
    assert not used
    np.testing.assert_allclose(T_ref[:3, 0], [0, 1.0, 0], atol=1e-12)
    A = core.approach_pose(T_ref, 0.05, [0, 0, -1.0])
    np.testing.assert_allclose(A[:3, 3] - p, [0, 0, 0.05], atol=1e-15)


def test_position_jacobian_matches_finite_differences(rng):
    X = se3.make_T(se3.random_rotation(rng), rng.normal(size=3))
    L = se3.make_T(se3.random_rotation(rng), rng.normal(size=3))
    q = rng.normal(size=3)
    J = core.position_jacobian(L, X, q)
    h = 1e-7
    for k in range(6):
        d = np.zeros(6)
        d[k] = h
        Xp = se3.make_T(se3.matrix_from_rotvec(d[:3]) @ X[:3, :3], X[:3, 3] + d[3:])
        Xm = se3.make_T(se3.matrix_from_rotvec(-d[:3]) @ X[:3, :3], X[:3, 3] - d[3:])
        fd = (se3.apply_T(L @ Xp, q[None])[0] - se3.apply_T(L @ Xm, q[None])[0]) / (2 * h)
        np.testing.assert_allclose(J[:, k], fd, atol=1e-8)


def test_workspace_reasons_name_the_bound():
    cyl = core.Cylinder(centre_xy_m=np.zeros(2), z_min_m=-0.9, z_max_m=-0.7, radius_m=0.25)
    assert cyl.violation(np.array([0.312, 0.0, -0.8])) == "outside workspace cylinder: r = 0.312 m > 0.25 m"
    assert (
        cyl.violation(np.array([0.0, 0.1, -0.95]))
        == "outside workspace cylinder: z = -0.950 m < z_min -0.900 m"
    )
    assert cyl.violation(np.array([0.1, 0.1, -0.8])) is None
    box = core.Box(min_m=np.array([0.2, -0.3, 0.0]), max_m=np.array([0.6, 0.3, 0.4]))
    assert box.violation(np.array([0.4, 0.35, 0.1])) == "outside workspace box: y = 0.350 m > y_max 0.300 m"
    assert box.violation(np.array([0.4, 0.0, 0.1])) is None


# --- the stage: recovery, error propagation, uncertainty -------------------------------------


@pytest.mark.parametrize(("configuration", "robot", "z_m"), CASES)
def test_true_calibration_gives_the_true_objects(configuration, robot, z_m):
    truth, objects = _session(configuration, robot, z_m, errors={"corner_noise_px": 0.0})
    doc = _run(_calibration(truth, dof=4 if robot == "parallel4" else 6), objects)
    np.testing.assert_allclose(_positions(doc), _truth_positions(truth), atol=1e-9)
    for t, o in zip(doc["targets"], truth["objects"], strict=True):
        assert t["status"] == "ok" and t["orientation_from"] == "principal_axis"
        G = pose_from_dict(t["base_T_grasp"], "base_T_grasp")
        # gripper x along the object's axis (a line), in the horizontal plane where the axis lies
        assert _axis_angle_deg(np.rad2deg(np.arctan2(G[1, 0], G[0, 0])), o["yaw_deg"]) < 1e-9
        assert abs(G[2, 0]) < 1e-12
        A = pose_from_dict(t["base_T_approach"], "base_T_approach")
        np.testing.assert_allclose(A[:3, 3] - G[:3, 3], [0.0, 0.0, 0.05], atol=1e-12)
        if robot == "parallel4":
            assert _axis_angle_deg(t["yaw_deg"], o["yaw_deg"]) < 1e-9
        else:
            np.testing.assert_allclose(G[:3, 2], [0.0, 0.0, -1.0], atol=1e-12)  # top grasp by default
        if configuration == "eye_in_hand":  # the observation pose is the current pose
            F = pose_from_dict(t["flange_T_grasp"], "flange_T_grasp")
            P = pose_from_dict(t["base_T_flange"], "base_T_flange")
            np.testing.assert_allclose(P @ F, G, atol=1e-12)


@pytest.mark.parametrize(("configuration", "robot", "z_m"), CASES[:2])
def test_a_calibration_error_moves_the_targets_as_predicted(configuration, robot, z_m, rng):
    """X off by 0.1 deg and 1 mm: each target moves by dt + [dR]p, first order, to 1e-6 m."""
    truth, objects = _session(configuration, robot, z_m, errors={"corner_noise_px": 0.0})
    x_key = UNKNOWNS[Configuration(configuration)][0]
    X = pose_from_dict(truth[x_key], x_key)
    axis = rng.normal(size=3)
    dr = np.deg2rad(0.1) * axis / np.linalg.norm(axis)
    dt = 1e-3 * np.array([0.6, -0.48, 0.64])
    X_bad = se3.make_T(se3.matrix_from_rotvec(dr) @ X[:3, :3], X[:3, 3] + dt)
    good = _positions(_run(_calibration(truth, dof=4), objects))
    bad = _positions(_run(_calibration(truth, X_bad, dof=4), objects))
    error = bad - good
    assert np.all(np.linalg.norm(error, axis=1) > 0.5e-3)  # not lost in rounding: a fraction of a mm
    for o, e in zip(objects["objects"], error, strict=True):
        L = pose_from_dict(o["base_T_flange"], "P") if "base_T_flange" in o else np.eye(4)
        q = np.asarray(o["position_in_cam_m"])
        predicted = core.position_jacobian(L, X, q) @ np.concatenate([dr, dt])
        # what first order leaves out is the second-order term, |dr|^2 / 2 |R_X q| (1.2 um at 0.8 m)
        second_order = 0.5 * np.deg2rad(0.1) ** 2 * np.linalg.norm(q)
        assert np.linalg.norm(e - predicted) <= second_order
        assert second_order < 1.3e-6
        # and exactly, in closed form: R_L (dt + (exp(dr) - I) R_X q)
        exact = L[:3, :3] @ (dt + (se3.matrix_from_rotvec(dr) - np.eye(3)) @ X[:3, :3] @ q)
        np.testing.assert_allclose(e, exact, atol=1e-12)


@pytest.mark.parametrize(("configuration", "robot", "z_m"), CASES[:2])
def test_propagated_sigma_is_honest_over_seeds(configuration, robot, z_m):
    """Calibration errors drawn from a correlated covariance, noisy observations: NEES averages 3."""
    nees = []
    for seed in range(100):
        rng = np.random.default_rng([seed, 7])
        truth, objects = _session(
            configuration,
            robot,
            z_m,
            seed=seed,
            objects={"position_noise_mm": 0.5},
            errors={"corner_noise_px": 0.0},
        )
        x_key = UNKNOWNS[Configuration(configuration)][0]
        X = pose_from_dict(truth[x_key], x_key)
        # a camera pose whose rotation and translation errors are correlated, as a solver's are
        M = np.array([2e-3, 2e-3, 2e-3, 1e-3, 1e-3, 1e-3])[:, None] * rng.normal(size=(6, 6))
        cov = M @ M.T
        d = rng.multivariate_normal(np.zeros(6), cov)
        X_est = se3.make_T(se3.matrix_from_rotvec(d[:3]) @ X[:3, :3], X[:3, 3] + d[3:])
        unc = {"transforms": [{"name": x_key, "covariance": cov.tolist()}]}
        doc = _run(_calibration(truth, X_est, dof=4, uncertainty=unc), objects, object_sigma_m=0.5e-3)
        e = _positions(doc) - _truth_positions(truth)
        for t, ei in zip(doc["targets"], e, strict=True):
            nees.append(float(np.sum((1e3 * ei / np.asarray(t["sigma_mm"])) ** 2)))
    # sum of the per-axis squared z-scores: 3 on average when each sigma is right, whatever the
    # correlations (400 draws; 300 seeds give 3.01 and 2.83, these 100 give 3.43 and 3.05)
    assert 2.4 < np.mean(nees) < 3.8, np.mean(nees)


def test_noisy_calibration_from_solve_keeps_every_target_within_its_sigma():
    """solve (refined on the corners) on noisy sessions: its 6x6 covariance makes sigma_mm honest."""
    z = []
    for seed in range(6):
        scen = scenario_doc(
            "eye_to_hand",
            "parallel4",
            objects={"count": 4, "z_m": -0.85},
            errors={"corner_noise_px": 0.3, "robot_noise_mm": 0.2, "robot_noise_deg": 0.02},
            robot={"n_poses": 12},
            constraints={"target_height_m": 0.04, "sigma_m": 1e-3},
        )
        s = sim_stage.run(scen, source="scenario.yaml", seed=seed)
        truth = sim_stage.ground_truth_doc(s, PROVENANCE)
        calib = solve_stage.run(
            PoseSet.from_doc(sim_stage.poseset_doc(s, PROVENANCE), "poses.yaml"),
            options=solve_stage.SolveOptions(refine=True),
            provenance=PROVENANCE,
        )
        doc = _run(calib, sim_stage.objects_doc(s, PROVENANCE))
        assert "6x6 covariance" in doc["uncertainty"]["method"]
        e = 1e3 * (_positions(doc) - _truth_positions(truth))
        z.extend(e / np.array([t["sigma_mm"] for t in doc["targets"]]))
    z = np.abs(np.array(z))
    # measured: mean z^2 0.60, max 2.4 (per-axis sigmas alone gave 0.1-0.2: too wide). The four
    # objects of a seed share its calibration error, so 6 seeds x 3 axes is the real sample size.
    assert np.all(z < 4.0)
    assert 0.3 < np.mean(z**2) < 2.5


# --- the stage: workspace, yaw range, inputs -------------------------------------------------


def _one_object(truth: dict, objects: dict, position_in_base: np.ndarray, yaw_deg: float) -> dict:
    """The objects document with its first object moved to a chosen base position and axis yaw."""
    x_key = UNKNOWNS[Configuration(truth["configuration"])][0]
    o = dict(objects["objects"][0])
    base_T_cam = pose_from_dict(truth[x_key], x_key)
    if "base_T_flange" in o:
        base_T_cam = pose_from_dict(o["base_T_flange"], "P") @ base_T_cam
    cam_T_base = se3.invert_T(base_T_cam)
    o["position_in_cam_m"] = se3.apply_T(cam_T_base, np.asarray(position_in_base)[None])[0].tolist()
    yaw = np.deg2rad(yaw_deg)
    o["axis_in_cam"] = (cam_T_base[:3, :3] @ [np.cos(yaw), np.sin(yaw), 0.0]).tolist()
    return {**objects, "objects": [o]}


@pytest.fixture(scope="module")
def e2h4():
    truth, objects = _session("eye_to_hand", "parallel4", -0.85, errors={"corner_noise_px": 0.0})
    return truth, objects, _calibration(truth, dof=4)


def test_a_target_outside_the_workspace_is_flagged_with_its_reason_not_clipped(e2h4):
    truth, objects, calib = e2h4
    ws = stage.workspace_from_options(stage.Workspace(), cylinder_mm="0,0,-900,-700,250")
    inside = _run(calib, _one_object(truth, objects, [0.1, 0.05, -0.85], 10.0), workspace=ws)
    assert inside["targets"][0]["status"] == "ok" and "reason" not in inside["targets"][0]
    doc = _run(calib, _one_object(truth, objects, [0.312, 0.0, -0.85], 10.0), workspace=ws)
    t = doc["targets"][0]
    assert t["status"] == "flagged"
    assert t["reason"] == "outside workspace cylinder: r = 0.312 m > 0.25 m"
    assert t["x_m"] == pytest.approx(0.312, abs=1e-12)  # reported where it is
    assert doc["workspace"]["given_by"] == {"cylinder": "--workspace-cylinder-mm"}
    # the approach pose 50 mm above must fit too
    low = _run(calib, _one_object(truth, objects, [0.0, 0.0, -0.72], 10.0), workspace=ws)
    assert (
        low["targets"][0]["reason"]
        == "approach pose outside workspace cylinder: z = -0.670 m > z_max -0.700 m"
    )
    box = stage.workspace_from_options(stage.Workspace(), box_mm="-100,100,-100,100,-900,-600")
    doc = _run(calib, _one_object(truth, objects, [0.0, 0.15, -0.85], 10.0), workspace=box)
    assert doc["targets"][0]["reason"] == "outside workspace box: y = 0.150 m > y_max 0.100 m"


def test_yaw_outside_the_range_is_flagged_and_yaw_plus_180_is_used_when_inside(e2h4):
    truth, objects, calib = e2h4
    ws = stage.workspace_from_options(stage.Workspace(), yaw_range_deg="-50,50")
    turned = _run(calib, _one_object(truth, objects, [0.0, 0.0, -0.85], 160.0), workspace=ws)
    assert turned["targets"][0]["status"] == "ok"
    assert turned["targets"][0]["yaw_deg"] == pytest.approx(-20.0, abs=1e-9)
    doc = _run(calib, _one_object(truth, objects, [0.0, 0.0, -0.85], -82.2), workspace=ws)
    t = doc["targets"][0]
    assert t["status"] == "flagged"
    assert t["reason"] == "yaw -82.2 deg (or 97.8 deg) outside the yaw range [-50, 50] deg"
    assert t["yaw_deg"] == pytest.approx(-82.2, abs=1e-9)  # not moved into the range


def test_workspace_from_a_pose_set_and_its_errors():
    scen = scenario_doc("eye_to_hand", "parallel4")
    s = sim_stage.run(scen, source="scenario.yaml", seed=0)
    ws = stage.workspace_from_doc(sim_stage.poseset_doc(s, PROVENANCE), "poses.yaml")
    assert ws.cylinder.radius_m == pytest.approx(0.1)
    assert (ws.cylinder.z_min_m, ws.cylinder.z_max_m) == pytest.approx((-0.84, -0.76))
    assert ws.yaw_range_deg == (-50.0, 50.0)
    assert ws.given_by["cylinder"] == "poses.yaml: robot.workspace"
    # the command line wins over the file
    both = stage.workspace_from_options(ws, yaw_range_deg="-170,170")
    assert both.yaw_range_deg == (-170.0, 170.0) and both.cylinder is ws.cylinder
    with pytest.raises(InputError, match=r"ws.yaml: unknown key 'radius' \(known: cylinder_center_m"):
        stage.workspace_from_doc({"radius": 0.2}, "ws.yaml")
    with pytest.raises(InputError, match="ws.yaml: missing box_max_m"):
        stage.workspace_from_doc({"box_min_m": [0, 0, 0]}, "ws.yaml")
    with pytest.raises(InputError, match="calib.yaml: no robot.workspace"):
        stage.workspace_from_doc({"schema": "handeye/calibration/1"}, "calib.yaml")
    with pytest.raises(InputError, match="--workspace-cylinder-mm: expected 5 comma-separated numbers"):
        stage.workspace_from_options(stage.Workspace(), cylinder_mm="0,0,250")


def test_eye_in_hand_uses_the_robot_pose_at_the_observation():
    truth, objects = _session("eye_in_hand", "parallel4", -1.3, errors={"corner_noise_px": 0.0})
    calib = _calibration(truth, dof=4)
    X = pose_from_dict(truth["flange_T_cam"], "X")
    # the same objects seen from another robot pose: their camera coordinates change, the targets do not
    P2 = se3.make_T(se3.Rz(0.4) @ se3.Rx(np.pi), [0.05, -0.03, -0.78])
    moved = copy.deepcopy(objects)
    for o, g in zip(moved["objects"], truth["objects"], strict=True):
        cam_T_base = se3.invert_T(P2 @ X)
        o["position_in_cam_m"] = se3.apply_T(cam_T_base, np.asarray(g["position_in_base_m"])[None])[
            0
        ].tolist()
        o["base_T_flange"] = pose_to_dict(P2)
    np.testing.assert_allclose(_positions(_run(calib, moved)), _truth_positions(truth), atol=1e-9)
    # with the first pose instead the targets land elsewhere: the pose at the observation is what counts
    wrong = copy.deepcopy(moved)
    for o in wrong["objects"]:
        o["base_T_flange"] = objects["objects"][0]["base_T_flange"]
    assert np.min(np.linalg.norm(_positions(_run(calib, wrong)) - _truth_positions(truth), axis=1)) > 0.01
    del wrong["objects"][1]["base_T_flange"]
    with pytest.raises(
        InputError, match=r"objects.yaml: objects\[1\] \(obj01\): eye-in-hand needs base_T_flange"
    ):
        _run(calib, wrong)


def test_pixel_and_depth_give_the_3d_answer_also_through_a_second_camera(e2h4):
    truth, objects, calib = e2h4
    ref = _run(calib, objects)
    cam0 = camera_from_dict(truth["cameras"][0])
    cam1 = camera_from_dict(truth["cameras"][1])
    cam0_T_cam1 = pose_from_dict(truth["cameras"][1]["cam0_T_cam"], "cam0_T_cam")
    pixels = copy.deepcopy(objects)
    del pixels["cameras"]  # intrinsics from the calibration's cameras
    for k, o in enumerate(pixels["objects"]):
        p0 = np.asarray(o.pop("position_in_cam_m"))
        if k % 2:  # every other object seen by cam1, through the calibration's cam0_T_cam
            p, cam, o["camera_id"] = se3.apply_T(se3.invert_T(cam0_T_cam1), p0[None])[0], cam1, "cam1"
            o["axis_in_cam"] = (cam0_T_cam1[:3, :3].T @ np.asarray(o["axis_in_cam"])).tolist()
        else:
            p, cam = p0, cam0
        o["pixel"] = cam.project(p[None])[0].tolist()
        o["depth_m"] = float(p[2])
    doc = _run(calib, pixels)
    np.testing.assert_allclose(_positions(doc), _positions(ref), atol=1e-9)
    np.testing.assert_allclose(
        [t["yaw_deg"] for t in doc["targets"]], [t["yaw_deg"] for t in ref["targets"]], atol=1e-9
    )


def test_6dof_grasp_from_an_object_orientation_and_the_move_from_the_current_pose():
    truth, objects = _session("eye_to_hand", "arm6", 0.3, errors={"corner_noise_px": 0.0})
    calib = _calibration(truth, dof=6)
    base_T_cam = pose_from_dict(truth["base_T_cam"], "X")
    # an object lying on a 30 deg slope, its z out of its top face
    base_T_object = se3.make_T(se3.Rx(np.deg2rad(30.0)) @ se3.Rz(0.7), [0.5, 0.05, 0.3])
    o = {
        "object_id": "part",
        "camera_id": "cam0",
        "cam_T_object": pose_to_dict(se3.invert_T(base_T_cam) @ base_T_object),
    }
    current = se3.make_T(se3.Rx(np.pi), [0.4, 0.0, 0.6])
    doc = _run(calib, {**objects, "objects": [o]}, base_T_current=current, approach_m=0.1)
    t = doc["targets"][0]
    G = pose_from_dict(t["base_T_grasp"], "G")
    np.testing.assert_allclose(G[:3, 2], -base_T_object[:3, 2], atol=1e-12)  # approach against the face
    assert abs(G[:3, 0] @ base_T_object[:3, 0]) == pytest.approx(1.0, abs=1e-12)  # x along its axis
    np.testing.assert_allclose(G[:3, 3], base_T_object[:3, 3], atol=1e-12)
    A = pose_from_dict(t["base_T_approach"], "A")
    np.testing.assert_allclose(A[:3, 3], G[:3, 3] + 0.1 * base_T_object[:3, 2], atol=1e-12)
    np.testing.assert_allclose(current @ pose_from_dict(t["flange_T_grasp"], "F"), G, atol=1e-12)
    assert t["orientation_from"] == "object_orientation" and "yaw_deg" not in t


@pytest.mark.parametrize(
    ("mutate", "message"),
    [
        (
            lambda o: o.update(camera_id="cam2"),
            r"objects\[0\] \(obj00\): camera cam2 is not among calib.yaml's cameras",
        ),
        (
            lambda o: o.update(pixel=[10.0, 20.0], depth_m=0.8),
            "give exactly one of position_in_cam_m, cam_T_object or pixel",
        ),
        (lambda o: o.update(depth_m=0.8), "pixel and depth_m go together; got only depth_m"),
        (lambda o: o.pop("position_in_cam_m"), "give exactly one of .* got none"),
        (lambda o: o.update(axis_in_cam=[0.0, 0.0, 0.0]), "axis_in_cam has zero length"),
    ],
)
def test_malformed_observations_say_which_object_and_what_to_do(e2h4, mutate, message):
    truth, objects, calib = e2h4
    bad = copy.deepcopy(objects)
    mutate(bad["objects"][0])
    with pytest.raises(InputError, match=message):
        _run(calib, bad)


def test_inputs_that_disagree_are_refused(e2h4):
    truth, objects, calib = e2h4
    with pytest.raises(
        InputError, match=r"configuration eye_in_hand does not match calib.yaml \(eye_to_hand\)"
    ):
        _run(calib, {**objects, "configuration": "eye_in_hand"})
    no_cameras = {k: v for k, v in calib.items() if k != "cameras"}
    pixel = copy.deepcopy(objects)
    del pixel["cameras"]
    o = pixel["objects"][0]
    del o["position_in_cam_m"]
    o.update(pixel=[320.0, 240.0], depth_m=0.8)
    with pytest.raises(InputError, match="pixel \\+ depth_m needs the intrinsics of cam0"):
        _run(no_cameras, pixel)
    six = stage.workspace_from_options(stage.Workspace(), yaw_range_deg="-90,90")
    with pytest.raises(InputError, match="--yaw-range-deg: a yaw range is for 4-DOF robots"):
        _run(_calibration(truth, dof=6), objects, workspace=six)
