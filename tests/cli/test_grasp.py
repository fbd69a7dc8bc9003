"""`handeye grasp` end to end: calibration and objects in, grasp targets (YAML and MCAP) out."""

from __future__ import annotations

import io
import json
from pathlib import Path

import numpy as np
import pytest
import yaml

import handeye_cli.cli.grasp  # noqa: F401  (registers the command until app.py imports it)
from handeye_cli.convert import pose_with_matrix
from handeye_cli.core import se3
from handeye_cli.io.artefact import read_artefact
from handeye_cli.io.yaml_codec import dump as dump_yaml
from handeye_cli.model import pose_from_dict, pose_to_dict, schema_id
from tests.cli.conftest import run_cli
from tests.scenarios import scenario_doc

PROVENANCE = {"tool": "handeye 0.1.0", "command": "handeye test", "parameters": {}, "inputs": {}}
SAMPLE = Path(__file__).resolve().parents[2] / "sample_data" / "e2h_parallel4"


def _calibration_file(path: Path, truth: dict, *, dof: int = 4, cameras: list | None = None) -> Path:
    """A calibration artefact holding the true camera pose (what a perfect `solve` would write)."""
    doc = {
        "schema": schema_id("calibration"),
        "configuration": truth["configuration"],
        "solver": "truth",
        "dof": dof,
        "base_T_cam": pose_with_matrix(pose_from_dict(truth["base_T_cam"], "base_T_cam")),
        "flange_T_target": truth["flange_T_target"],
        "cameras": truth["cameras"] if cameras is None else cameras,
        "provenance": PROVENANCE,
    }
    path.write_bytes(dump_yaml(doc))
    return path


@pytest.fixture
def session(tmp_path):
    """A noise-free 4-DOF eye-to-hand session: pose set, ground truth, objects, true calibration."""
    scen = tmp_path / "scenario.yaml"
    doc = scenario_doc(
        "eye_to_hand", "parallel4", objects={"count": 4, "z_m": -0.85}, errors={"corner_noise_px": 0.0}
    )
    scen.write_bytes(dump_yaml(doc))
    poses, truth, objects = tmp_path / "poses.yaml", tmp_path / "truth.yaml", tmp_path / "objects.yaml"
    args = ["simulate", str(scen), "--emit", "poseset", "-o", str(poses), "--ground-truth", str(truth)]
    assert run_cli([*args, "--objects", str(objects), "-q"]).exit_code == 0
    gt = read_artefact(truth, "ground_truth")
    return {
        "poses": poses,
        "truth": gt,
        "objects": objects,
        "calib": _calibration_file(tmp_path / "calib.yaml", gt),
    }


def _positions(doc: dict) -> np.ndarray:
    return np.array([[t["x_m"], t["y_m"], t["z_m"]] for t in doc["targets"]])


def test_targets_match_the_true_objects_in_yaml_and_mcap(session, tmp_path):
    out_yaml, out_mcap = tmp_path / "targets.yaml", tmp_path / "targets.mcap"
    for out in (out_yaml, out_mcap):
        result = run_cli(["grasp", str(session["calib"]), str(session["objects"]), "-o", str(out)])
        assert result.exit_code == 0, result.stderr
    doc = read_artefact(out_yaml, "grasp_targets")
    from_mcap = read_artefact(out_mcap, "grasp_targets")
    assert {k: v for k, v in from_mcap.items() if k != "provenance"} == {
        k: v for k, v in doc.items() if k != "provenance"
    }
    truth = np.array([o["position_in_base_m"] for o in session["truth"]["objects"]])
    np.testing.assert_allclose(_positions(doc), truth, atol=1e-9)
    assert [t["status"] for t in doc["targets"]] == ["ok"] * 4
    assert doc["provenance"]["command"] == "handeye grasp calib.yaml objects.yaml --output targets.yaml"
    assert "4 targets, 0 flagged" in result.stderr and result.stdout == ""
    # every base_T_grasp is also a foxglove.FrameTransform on /tf
    from mcap.reader import make_reader

    tfs = [
        json.loads(m.data)
        for _, _, m in make_reader(io.BytesIO(out_mcap.read_bytes())).iter_messages(topics=["/tf"])
    ]
    # one frame per object, so Foxglove shows every target at once
    grasps = {m["child_frame_id"]: m for m in tfs if m["parent_frame_id"] == "base"}
    for t in doc["targets"]:
        m = grasps[f"grasp_{t['object_id']}"]
        assert [m["translation"][k] for k in "xyz"] == t["base_T_grasp"]["translation_m"]


def test_the_solved_calibration_gives_the_targets_to_its_own_accuracy(session, tmp_path):
    calib = tmp_path / "solved.yaml"
    assert (
        run_cli(
            [
                "solve",
                str(session["poses"]),
                "-o",
                str(calib),
                "--target-height-mm",
                "40",
                "--no-refine",
                "-q",
            ]
        ).exit_code
        == 0
    )
    out = tmp_path / "targets.yaml"
    assert run_cli(["grasp", str(calib), str(session["objects"]), "-o", str(out), "-q"]).exit_code == 0
    truth = np.array([o["position_in_base_m"] for o in session["truth"]["objects"]])
    np.testing.assert_allclose(_positions(read_artefact(out, "grasp_targets")), truth, atol=1e-7)


def test_config_from_provenance_reruns_to_identical_bytes(session, tmp_path):
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    first, second = tmp_path / "a" / "targets.yaml", tmp_path / "b" / "targets.yaml"
    args = ["grasp", str(session["calib"]), str(session["objects"])]
    opts = [
        "--approach-mm",
        "80",
        "--workspace-cylinder-mm",
        "0,0,-900,-700,250",
        "--yaw-range-deg",
        "-50,50",
    ]
    assert run_cli([*args, "-o", str(first), *opts, "-q"]).exit_code == 0
    config = tmp_path / "grasp.yaml"
    config.write_text(yaml.safe_dump(read_artefact(first, "grasp_targets")["provenance"]["parameters"]))
    assert run_cli([*args, "-o", str(second), "--config", str(config), "-q"]).exit_code == 0
    assert first.read_bytes() == second.read_bytes()


def test_flagged_targets_keep_their_position_and_say_why(session, tmp_path):
    out = tmp_path / "targets.yaml"
    args = [
        "grasp",
        str(session["calib"]),
        str(session["objects"]),
        "-o",
        str(out),
        "--workspace-cylinder-mm",
    ]
    result = run_cli([*args, "0,0,-900,-700,40"])
    assert result.exit_code == 0, result.stderr
    doc = read_artefact(out, "grasp_targets")
    truth = np.array([o["position_in_base_m"] for o in session["truth"]["objects"]])
    r = np.hypot(truth[:, 0], truth[:, 1])
    for t, ri in zip(doc["targets"], r, strict=True):
        if ri > 0.04:
            assert t["status"] == "flagged"
            assert t["reason"] == f"outside workspace cylinder: r = {ri:.3f} m > 0.04 m"
            assert f"flagged: {t['reason']}" in result.stderr
        else:
            assert t["status"] == "ok"
    np.testing.assert_allclose(_positions(doc), truth, atol=1e-9)  # never clipped


def test_workspace_from_the_pose_set_and_a_current_pose(session, tmp_path):
    current = tmp_path / "current.yaml"
    P = se3.make_T(se3.Rz(0.2) @ se3.Rx(np.pi), [0.05, 0.0, -0.78])
    current.write_text(yaml.safe_dump({"base_T_flange": pose_to_dict(P)}))
    out = tmp_path / "targets.yaml"
    args = ["grasp", str(session["calib"]), str(session["objects"]), "-o", str(out), "-q"]
    assert (
        run_cli([*args, "--workspace", str(session["poses"]), "--current-pose", str(current)]).exit_code == 0
    )
    doc = read_artefact(out, "grasp_targets")
    # the calibration poses stayed in z [-0.84, -0.76]: objects on the conveyor at -0.85 lie below
    assert doc["workspace"]["given_by"]["cylinder"] == "poses.yaml: robot.workspace"
    assert all("z = -0.850 m < z_min -0.840 m" in t["reason"] for t in doc["targets"])
    for t in doc["targets"]:
        G = pose_from_dict(t["base_T_grasp"], "G")
        np.testing.assert_allclose(P @ pose_from_dict(t["flange_T_grasp"], "F"), G, atol=1e-12)
        # the pose set's yaw range [-50, 50] deg holds too: a yaw beyond it is flagged as well
        assert -50.0 <= t["yaw_deg"] <= 50.0 or "outside the yaw range [-50, 50] deg" in t["reason"]
    assert doc["workspace"]["yaw_range_deg"] == [-50.0, 50.0]


def test_sample_data_targets_are_within_their_sigma(tmp_path):
    truth = read_artefact(SAMPLE / "session.ground_truth.yaml", "ground_truth")
    calib = _calibration_file(tmp_path / "calib.yaml", truth)
    out = tmp_path / "targets.yaml"
    # the sample's objects carry 1 mm of noise per camera axis (scenario.yaml)
    args = [
        "grasp",
        str(calib),
        str(SAMPLE / "session.objects.yaml"),
        "-o",
        str(out),
        "--object-sigma-mm",
        "1",
    ]
    assert run_cli([*args, "-q"]).exit_code == 0
    doc = read_artefact(out, "grasp_targets")
    e = 1e3 * (_positions(doc) - np.array([o["position_in_base_m"] for o in truth["objects"]]))
    assert np.all(np.abs(e) < 4 * np.array([t["sigma_mm"] for t in doc["targets"]]))


def _assert_one_line_failure(result, out: Path, *needles: str) -> None:
    assert result.exit_code == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("handeye grasp: "), result.stderr
    for needle in needles:
        assert needle in lines[0]
    assert not out.exists() or out.read_bytes() == b"previous"


def test_bad_input_exits_2_with_one_line(session, tmp_path):
    out = tmp_path / "targets.yaml"
    out.write_bytes(b"previous")
    calib, objects = str(session["calib"]), str(session["objects"])
    _assert_one_line_failure(
        run_cli(["grasp", str(tmp_path / "nope.yaml"), objects, "-o", str(out)]),
        out,
        "nope.yaml: no such file",
    )
    # objects seen by cam1, which the calibration does not know
    only_cam0 = _calibration_file(
        tmp_path / "cam0.yaml", session["truth"], cameras=session["truth"]["cameras"][:1]
    )
    doc = yaml.safe_load(session["objects"].read_text())
    doc["objects"][2]["camera_id"] = "cam1"
    cam1 = tmp_path / "cam1_objects.yaml"
    cam1.write_text(yaml.safe_dump(doc, sort_keys=False))
    result = run_cli(["grasp", str(only_cam0), str(cam1), "-o", str(out)])
    _assert_one_line_failure(
        result, out, "objects[2] (obj02): camera cam1 is not among", "cam0.yaml's cameras"
    )
    result = run_cli(["grasp", calib, objects, "-o", str(out), "--workspace-cylinder-mm", "0,0,250"])
    _assert_one_line_failure(result, out, "--workspace-cylinder-mm: expected 5 comma-separated numbers")
    result = run_cli(["grasp", calib, objects, "-o", str(out), "--dof", "5"])
    _assert_one_line_failure(result, out, "--dof: expected 4 or 6, got 5")
    result = run_cli(["grasp", objects, calib, "-o", str(out)])  # arguments swapped
    _assert_one_line_failure(result, out, "objects.yaml")
