"""`handeye filter` end to end: outliers go with their reason, conventions are checked, solving improves."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from handeye_cli.core import se3
from handeye_cli.io.artefact import read_artefact
from handeye_cli.io.yaml_codec import dump as dump_yaml
from handeye_cli.model import pose_from_dict, pose_to_dict
from tests.cli.conftest import run_cli
from tests.scenarios import scenario_doc

OUTLIERS = [{"kind": "wrong_pose"}, {"kind": "moving"}, {"kind": "bad_detection"}]


def _detections(tmp_path, configuration, robot_type, seed="0", **overrides):
    scen = tmp_path / "scenario.yaml"
    scen.write_bytes(dump_yaml(scenario_doc(configuration, robot_type, **overrides)))
    det, truth = tmp_path / "det.yaml", tmp_path / "truth.yaml"
    args = ["simulate", str(scen), "--emit", "detections", "-o", str(det), "--ground-truth", str(truth)]
    assert run_cli([*args, "--seed", seed, "-q"]).exit_code == 0
    return det, read_artefact(truth, "ground_truth")


def _x_error(calib_path, truth, key) -> tuple[float, float]:
    X = pose_from_dict(read_artefact(calib_path, "calibration")[key], key)
    T = pose_from_dict(truth[key], key)
    return float(np.rad2deg(se3.rotation_distance(X[:3, :3], T[:3, :3]))), float(
        1e3 * se3.translation_distance(X, T)
    )


@pytest.mark.parametrize(
    ("configuration", "robot_type", "key", "constraints"),
    [
        ("eye_to_hand", "parallel4", "base_T_cam", {"target_height_m": 0.04, "sigma_m": 5e-4}),
        ("eye_in_hand", "arm6", "flange_T_cam", None),
    ],
)
def test_injected_outliers_go_with_their_reason_and_solving_improves(
    tmp_path, configuration, robot_type, key, constraints
):
    noise = {"corner_noise_px": 0.3, "robot_noise_mm": 0.2, "robot_noise_deg": 0.02, "outliers": OUTLIERS}
    extra = {"constraints": constraints} if constraints else {}
    det, truth = _detections(
        tmp_path, configuration, robot_type, errors=noise, robot={"n_poses": 14}, **extra
    )
    kinds = {f["index"]: f["outlier"] for f in truth["frames"] if f["outlier"]}
    assert sorted(kinds.values()) == ["bad_detection", "moving", "wrong_pose"]

    kept, every = tmp_path / "kept.yaml", tmp_path / "every.yaml"
    result = run_cli(["filter", str(det), "-o", str(kept)])
    assert result.exit_code == 0, result.stderr
    assert (
        run_cli(
            [
                "filter",
                str(det),
                "-o",
                str(every),
                "--no-ransac",
                "--max-reproj-px",
                "100",
                "--keep-moving",
                "-q",
            ]
        ).exit_code
        == 0
    )
    poses = read_artefact(kept, "poseset")
    reasons = {d["index"]: d["reason"] for d in poses["dropped"] if d["camera_id"] == "cam0"}
    expected = {"wrong_pose": "outlier", "moving": "moving", "bad_detection": "reprojection"}
    assert reasons == {i: expected[k] for i, k in kinds.items()}
    assert "frame" in result.stderr and "moving" in result.stderr

    errors = {}
    for name, path in (("filtered", kept), ("unfiltered", every)):
        out = tmp_path / f"{name}_calib.yaml"
        assert run_cli(["solve", str(path), "-o", str(out), "-q"]).exit_code == 0  # refined on the corners
        errors[name] = _x_error(out, truth, key)
    # measured (eye_to_hand / eye_in_hand): filtered 0.10 deg, 1.04 / 0.89 mm; unfiltered 24 / 20 deg,
    # 297 / 50 mm (refined on the corners in both; a 640x480 camera sees the board from 0.6-0.8 m)
    assert errors["filtered"][1] < 0.5 * errors["unfiltered"][1], errors
    assert errors["filtered"][1] < 2.5 and errors["filtered"][0] < 0.3, errors


def _inverted_table(det_path, *, invert_robot: bool, scale_camera: float = 1.0) -> dict:
    doc = read_artefact(det_path, "detections")
    pairs = []
    for f in doc["frames"]:
        if f["camera_id"] != "cam0":
            continue
        P = pose_from_dict(f["base_T_flange"], "P")
        C = pose_from_dict(f["cam_T_target"], "C")
        C[:3, 3] *= scale_camera
        pairs.append(
            {
                "base_T_flange": pose_to_dict(se3.invert_T(P) if invert_robot else P),
                "cam_T_target": pose_to_dict(C),
            }
        )
    return {"configuration": doc["configuration"], "pairs": pairs}


@pytest.mark.parametrize(
    ("invert_robot", "scale", "needle"),
    [(True, 1.0, "robot poses look inverted"), (False, 1000.0, "millimetres given for metres")],
)
def test_wrong_conventions_stop_with_exit_2_naming_the_mistake(tmp_path, invert_robot, scale, needle):
    det, _ = _detections(
        tmp_path, "eye_in_hand", "arm6", errors={"corner_noise_px": 0.3}, robot={"n_poses": 10}
    )
    table = tmp_path / "pairs.yaml"
    table.write_text(yaml.safe_dump(_inverted_table(det, invert_robot=invert_robot, scale_camera=scale)))
    out = tmp_path / "poses.yaml"
    result = run_cli(["filter", str(table), "-o", str(out)])
    assert result.exit_code == 2, result.stderr
    assert needle in result.stderr and "pairs.yaml" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1 and not out.exists()
    # as given, the same table passes
    good = tmp_path / "good.yaml"
    good.write_text(yaml.safe_dump(_inverted_table(det, invert_robot=False)))
    assert run_cli(["filter", str(good), "-o", str(out), "-q"]).exit_code == 0


def test_max_poses_keeps_the_best_conditioned_subset(tmp_path):
    det, truth = _detections(
        tmp_path, "eye_in_hand", "arm6", errors={"corner_noise_px": 0.3}, robot={"n_poses": 20}
    )
    out = tmp_path / "poses.yaml"
    assert run_cli(["filter", str(det), "-o", str(out), "--max-poses", "8", "-q"]).exit_code == 0
    doc = read_artefact(out, "poseset")
    assert len(doc["frames"]) == 8
    chk = doc["checks"]["max_poses"]
    assert chk["smallest_relative_sv"] > chk["first_n_smallest_relative_sv"]
    assert sum(d["reason"] == "not_selected" for d in doc["dropped"]) == 12


def test_degenerate_motion_exits_1_saying_what_to_add(tmp_path):
    det, _ = _detections(tmp_path, "eye_to_hand", "parallel4", robot={"n_poses": 6, "cylinder": {
        "center_m": [0.0, 0.0, -0.8], "radius_m": 0.1, "height_m": 0.0}})  # fmt: skip
    result = run_cli(["filter", str(det), "-o", str(tmp_path / "poses.yaml"), "--no-ransac"])
    assert result.exit_code == 1
    assert "height" in result.stderr and len(result.stderr.strip().splitlines()) == 1
