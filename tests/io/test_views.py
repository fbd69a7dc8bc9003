"""The typed artefact views (handeye_cli/io/views.py): built once from real artefacts, checked, read-only.

Real artefacts are sample_data/'s (the stereo arm's recording, scenario and ground
truth) and the simulator's pose set and detections of its scenario; the
decoded values are compared with an independent decoding (quaternion to
matrix through se3), the round trip view -> dict -> YAML with the file's bytes.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from handeye_cli.convert import scenario_from_dict
from handeye_cli.core import se3
from handeye_cli.errors import InputError
from handeye_cli.io import yaml_codec
from handeye_cli.io.artefact import read_artefact, write_artefact
from handeye_cli.io.views import Calibration, CornerViews, Detections, PoseSet, Rig
from handeye_cli.model import schema_id
from handeye_cli.stages import simulate as sim
from tests.examples import PROVENANCE, example_documents

SAMPLE = Path(__file__).resolve().parents[2] / "sample_data"
STEREO = SAMPLE / "eih_arm6_stereo"


def _matrix(pose: dict) -> np.ndarray:
    """The independent decoding: quaternion [x, y, z, w] and translation to a 4x4."""
    return se3.make_T(
        se3.matrix_from_quat_xyzw(np.asarray(pose["quat_xyzw"])), np.asarray(pose["translation_m"])
    )


@pytest.fixture(scope="module")
def stereo_session():
    """The simulator's session of the stereo arm's sample scenario (two cameras, corners, rig)."""
    scenario = read_artefact(STEREO / "scenario.yaml", "scenario")
    return sim.run(scenario, source="scenario.yaml", seed=0)


@pytest.fixture(scope="module")
def stereo_poseset(stereo_session):
    return sim.poseset_doc(stereo_session, PROVENANCE)


def _one_line(err: pytest.ExceptionInfo, name: str, *words: str) -> None:
    text = str(err.value)
    assert "\n" not in text and text.startswith(name), text
    for w in words:
        assert w in text, text


# --- Rig -------------------------------------------------------------------------------------


def test_rig_of_the_sample_recording():
    rec = read_artefact(STEREO / "session" / "recording.yaml", "recording")
    rig = Rig.from_cameras(rec["cameras"], "recording.yaml")
    assert rig.camera_ids == ("cam0", "cam1") and rig.missing == ()
    np.testing.assert_array_equal(rig.pose("cam0"), np.eye(4))
    np.testing.assert_allclose(rig.pose("cam1"), _matrix(rec["cameras"][1]["cam0_T_cam"]), atol=1e-15)
    np.testing.assert_allclose(rig.pose("cam1")[:3, 3], [0.06, 0.0, 0.0], atol=0)
    assert rig.pose("cam2") is None
    for c in rec["cameras"]:
        model = rig.model(c["camera_id"])
        np.testing.assert_array_equal(model.K, np.asarray(c["K"]))
        np.testing.assert_array_equal(model.dist, np.asarray(c["dist"]))
    assert rig.models["cam1"] is rig.model("cam1")  # decoded once
    assert rig.to_dicts() == rec["cameras"]


def test_rig_of_the_scenario_is_the_simulators():
    doc = read_artefact(STEREO / "scenario.yaml", "scenario")
    sc = scenario_from_dict(doc, "scenario.yaml")
    rig = Rig.from_cameras(doc["cameras"], "scenario.yaml")
    assert [c.camera_id for c in sc.cameras] == list(rig.camera_ids)
    for T, cid in zip(sc.cam0_T_cams, rig.camera_ids, strict=True):
        np.testing.assert_array_equal(T, rig.pose(cid))


def test_rig_without_entries_has_the_reference_camera():
    rig = Rig.from_cameras(None, "calib.yaml")
    assert rig.camera_ids == () and set(rig.cam0_T_cam) == {"cam0"}
    np.testing.assert_array_equal(rig.pose("cam0"), np.eye(4))


def test_rig_errors_name_the_file_and_the_problem():
    cam1 = {"camera_id": "cam1", "cam0_T_cam": {"translation_m": [0.1, 0, 0], "quat_xyzw": [0, 0, 0, 2.0]}}
    with pytest.raises(InputError) as err:
        Rig.from_cameras([{"camera_id": "cam0"}, cam1], "calib.yaml")
    _one_line(err, "calib.yaml: cameras[1].cam0_T_cam", "quaternion norm is 2")
    with pytest.raises(InputError) as err:
        Rig.from_cameras([{"camera_id": "cam0"}, {"camera_id": "cam0"}], "calib.yaml")
    _one_line(err, "calib.yaml: cameras[1]", "cam0 given twice")
    rig = Rig.from_cameras([{"camera_id": "cam0"}, {"camera_id": "cam1"}, {"camera_id": "cam3"}], "p.yaml")
    assert rig.missing == ("cam1", "cam3")
    with pytest.raises(InputError) as err:
        rig.require_complete("pass --estimate-rig")
    _one_line(err, "p.yaml", "cameras cam1, cam3 have no cam0_T_cam; pass --estimate-rig")
    with pytest.raises(InputError) as err:
        rig.require_ordered()
    _one_line(err, "p.yaml: cameras[1]", "needs cam0_T_cam")
    with pytest.raises(InputError) as err:
        rig.model("cam1")
    _one_line(err, "p.yaml", "no intrinsics for cam1")
    swapped = Rig.from_cameras(
        [{"camera_id": "cam1", "cam0_T_cam": np.eye(4).tolist()}, {"camera_id": "cam0"}], "s.yaml"
    )
    with pytest.raises(InputError) as err:
        swapped.require_ordered()
    _one_line(err, "s.yaml: cameras[0]", "expected camera_id cam0, got cam1")


# --- PoseSet and CornerViews ------------------------------------------------------------------


def test_poseset_of_the_simulated_sample_session(stereo_poseset):
    doc = stereo_poseset
    view = PoseSet.from_doc(doc, "poses.yaml")
    cam0 = [f for f in doc["frames"] if any(o["camera_id"] == "cam0" for o in f["observations"])]
    assert view.indices == [f["index"] for f in cam0] and len(cam0) > 3
    assert view.configuration.value == doc["configuration"] and view.dof == doc["dof"]
    for k, f in enumerate(cam0):
        np.testing.assert_allclose(view.base_T_flange[k], _matrix(f["base_T_flange"]), atol=1e-15)
        obs = next(o for o in f["observations"] if o["camera_id"] == "cam0")
        np.testing.assert_allclose(view.cam_T_target[k], _matrix(obs["cam_T_target"]), atol=1e-15)
    assert view.rig.camera_ids == ("cam0", "cam1") and view.rig.missing == ()
    assert view.rig is view.rig  # decoded once


def test_poseset_against_the_simulators_truth(stereo_session, stereo_poseset):
    """The decoded chain closes on the simulator's X and Y: P X C = Y (eye-in-hand), to the noise."""
    view = PoseSet.from_doc(stereo_poseset, "poses.yaml")
    X, Y = stereo_session.session.scenario.X, stereo_session.session.scenario.Y
    closure = [
        se3.invert_T(Y) @ P @ X @ C for P, C in zip(view.base_T_flange, view.cam_T_target, strict=True)
    ]
    errors_m = [np.linalg.norm(T[:3, 3]) for T in closure]
    assert max(errors_m) < 0.01  # PnP on corners with noise: millimetres, not a decoding error (metres)


def test_corner_views_of_the_simulated_sample_session(stereo_poseset):
    doc = stereo_poseset
    views = PoseSet.from_doc(doc, "poses.yaml").corners
    np.testing.assert_array_equal(views.object_points_m, np.asarray(doc["object_points_m"]))
    n = 0
    for f in doc["frames"]:
        got = views.of(f["index"])
        want = [o for o in f["observations"] if "corners_px" in o]
        assert [v.camera_id for v in got] == [o["camera_id"] for o in want]
        for v, o in zip(got, want, strict=True):
            np.testing.assert_array_equal(v.corners_px, np.asarray(o["corners_px"]))
            np.testing.assert_array_equal(v.point_ids, np.asarray(o["point_ids"]))
            assert v.corners_px.shape == (len(o["point_ids"]), 2) and v.point_ids.dtype.kind == "i"
            n += 1
    assert n > len(doc["frames"])  # both cameras' corners
    assert views.of(10**6) == ()


def _first_obs(doc: dict) -> dict:
    return doc["frames"][0]["observations"][0]


@pytest.mark.parametrize(
    ("change", "words"),
    [
        (lambda o, m: o["point_ids"].__setitem__(0, m), ["frames[", "point id out of range", "points)"]),
        (lambda o, m: o["point_ids"].__setitem__(0, -1), ["point id out of range"]),
        (lambda o, m: o["corners_px"].pop(), ["corners_px (one per point id)", "shape"]),
        (lambda o, m: o["point_ids"].__setitem__(0, 1.5), ["point_ids: expected a list of integers"]),
        (lambda o, m: o["corners_px"][0].__setitem__(0, float("nan")), ["corners_px", "finite"]),
    ],
)
def test_corner_view_errors(stereo_poseset, change, words):
    import copy

    doc = copy.deepcopy(stereo_poseset)
    change(_first_obs(doc), len(doc["object_points_m"]))
    with pytest.raises(InputError) as err:
        CornerViews.from_doc(doc, "poses.yaml")
    _one_line(err, "poses.yaml: frames[", *words)


def test_corner_views_without_board_points_are_empty(stereo_poseset):
    doc = {k: v for k, v in stereo_poseset.items() if k != "object_points_m"}
    views = CornerViews.from_doc(doc, "poses.yaml")
    assert views.object_points_m.shape == (0, 3) and dict(views.frames) == {}


def test_poseset_without_the_reference_camera():
    doc = example_documents()["poseset"]
    for f in doc["frames"]:
        f["observations"] = [{**o, "camera_id": "cam1"} for o in f["observations"]]
    with pytest.raises(InputError) as err:
        PoseSet.from_doc(doc, "poses.yaml")
    _one_line(err, "poses.yaml", "no frame has an observation by cam0")


def test_poseset_bad_pose_is_named():
    doc = example_documents()["poseset"]
    doc["frames"][1]["base_T_flange"] = {"translation_m": [0, 0, 0], "quat_xyzw": [0, 0, 0, 0.5]}
    with pytest.raises(InputError) as err:
        PoseSet.from_doc(doc, "poses.yaml")
    _one_line(err, f"poses.yaml: frames[{doc['frames'][1]['index']}].base_T_flange", "quaternion norm")


# --- Calibration and Detections ---------------------------------------------------------------


def _calibration_from_sample() -> dict:
    """A calibration holding the sample stereo session's true X and Y and its recording's cameras."""
    truth = read_artefact(STEREO / "session" / "ground_truth.yaml", "ground_truth")
    rec = read_artefact(STEREO / "session" / "recording.yaml", "recording")
    x = {k: truth["flange_T_cam"][k] for k in ("translation_m", "quat_xyzw")}
    rot, trans = [0.01, 0.02, 0.03], [0.1, 0.2, 0.3]
    return {
        "schema": schema_id("calibration"),
        "configuration": truth["configuration"],
        "solver": "kronecker",
        "dof": 6,
        "flange_T_cam": x,
        "base_T_target": {k: truth["base_T_target"][k] for k in ("translation_m", "quat_xyzw")},
        "cameras": rec["cameras"],
        "uncertainty": {
            "transforms": [{"name": "flange_T_cam", "rot_sigma_deg": rot, "trans_sigma_mm": trans}]
        },
        "provenance": PROVENANCE,
    }


def test_calibration_of_the_sample_truth(tmp_path):
    doc = _calibration_from_sample()
    write_artefact(tmp_path / "calib.yaml", doc)
    doc = read_artefact(tmp_path / "calib.yaml", "calibration")
    view = Calibration.from_doc(doc, "calib.yaml")
    assert (view.x_key, view.y_key) == ("flange_T_cam", "base_T_target") and view.dof == 6
    X, Y = view.unknowns()
    np.testing.assert_allclose(X, _matrix(doc["flange_T_cam"]), atol=1e-15)
    np.testing.assert_allclose(Y, _matrix(doc["base_T_target"]), atol=1e-15)
    truth = read_artefact(STEREO / "session" / "ground_truth.yaml", "ground_truth")
    if "matrix" in truth["flange_T_cam"]:
        np.testing.assert_allclose(X, np.asarray(truth["flange_T_cam"]["matrix"]), atol=1e-12)
    sigma = np.concatenate([np.deg2rad([0.01, 0.02, 0.03]), [1e-4, 2e-4, 3e-4]])
    np.testing.assert_allclose(view.covariance_X, np.diag(sigma**2), rtol=1e-15)
    assert view.sigma_from == "sigmas" and view.rig.pose("cam1") is not None
    assert yaml_codec.dump(view.to_dict()) == (tmp_path / "calib.yaml").read_bytes()


def test_calibration_covariance_and_errors():
    doc = example_documents()["calibration"]
    cov = np.diag(np.arange(1.0, 7.0)) * 1e-6
    doc["uncertainty"] = {"transforms": [{"name": "base_T_cam", "covariance": cov.tolist()}]}
    view = Calibration.from_doc(doc, "calib.yaml")
    np.testing.assert_array_equal(view.covariance_X, cov)
    assert view.sigma_from == "covariance" and view.flange_z is None
    doc["uncertainty"]["transforms"][0]["covariance"] = [[1.0] * 6] * 5
    view = Calibration.from_doc(doc, "calib.yaml")  # decoded when first read (by `grasp`)
    with pytest.raises(InputError) as err:
        _ = view.covariance_X
    _one_line(err, "calib.yaml: uncertainty.transforms[0].covariance", "shape (6, 6)")
    del doc["uncertainty"], doc["flange_T_target"]
    view = Calibration.from_doc(doc, "calib.yaml")
    assert view.Y is None and view.X is not None
    with pytest.raises(InputError) as err:
        view.unknowns()
    _one_line(err, "calib.yaml", "needs base_T_cam and flange_T_target; missing flange_T_target")


def test_detections_of_the_simulated_sample_session(stereo_session):
    doc = sim.detections_doc(stereo_session, PROVENANCE)
    view = Detections.from_doc(doc, "detections.yaml")
    assert sum(len(row) for row in view.by_frame.values()) == len(doc["frames"])
    for e in doc["frames"]:
        assert view.by_frame[e["index"]][e["camera_id"]] is e
    assert list(view.by_frame) == sorted(view.by_frame)
    assert view.rig.camera_ids == ("cam0", "cam1") and view.configuration.value == "eye_in_hand"


# --- read-only, and the round trip --------------------------------------------------------------


def test_views_are_read_only(stereo_poseset):
    view = PoseSet.from_doc(stereo_poseset, "poses.yaml")
    with pytest.raises(dataclasses.FrozenInstanceError):
        view.indices = []  # type: ignore[misc]
    with pytest.raises(ValueError, match="read-only"):
        view.base_T_flange[0, 0, 3] = 1.0
    with pytest.raises(ValueError, match="read-only"):
        view.corners.of(view.indices[0])[0].corners_px[0, 0] = 1.0
    with pytest.raises(ValueError, match="read-only"):
        view.rig.cam0_T_cam["cam0"][0, 0] = 2.0
    with pytest.raises(TypeError):
        view.rig.cam0_T_cam["cam9"] = np.eye(4)  # type: ignore[index]


@pytest.mark.parametrize("kind", ["poseset", "detections", "calibration"])
def test_round_trip_is_byte_identical(tmp_path, stereo_session, kind):
    doc = {
        "poseset": lambda: sim.poseset_doc(stereo_session, PROVENANCE),
        "detections": lambda: sim.detections_doc(stereo_session, PROVENANCE),
        "calibration": _calibration_from_sample,
    }[kind]()
    path = tmp_path / f"{kind}.yaml"
    write_artefact(path, doc)
    read = read_artefact(path, kind)
    view = {"poseset": PoseSet, "detections": Detections, "calibration": Calibration}[kind].from_doc(
        read, path.name
    )
    out = view.to_dict()
    assert out == read and out is not read  # a copy: the view keeps its own
    assert yaml_codec.dump(out) == path.read_bytes()
    write_artefact(tmp_path / "again.yaml", out)
    assert (tmp_path / "again.yaml").read_bytes() == path.read_bytes()
