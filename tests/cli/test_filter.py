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
    runs = (
        ("filtered", kept, []),
        ("unfiltered", every, []),
        ("unfiltered_linear", every, ["--loss", "linear"]),
    )
    for name, path, extra in runs:
        out = tmp_path / f"{name}_calib.yaml"
        assert (
            run_cli(["solve", str(path), "-o", str(out), "-q", *extra]).exit_code == 0
        )  # refined on the corners
        errors[name] = _x_error(out, truth, key)
    # measured (eye_to_hand / eye_in_hand): filtered 0.10 / 0.11 deg, 1.03 / 0.90 mm; unfiltered with the
    # non-robust loss 24 / 20 deg, 297 / 50 mm (session 2); unfiltered with the default per-frame robust
    # loss 0.04 / 0.43 deg, 0.64 / 0.99 mm: it down-weights the wrong frames itself (a 640x480 camera
    # sees the board from 0.6-0.8 m)
    assert errors["filtered"][1] < 0.5 * errors["unfiltered_linear"][1], errors
    assert errors["filtered"][1] < 2.5 and errors["filtered"][0] < 0.3, errors
    assert errors["unfiltered"][1] < 2.5 and errors["unfiltered"][0] < 0.6, errors


def _inverted_table(det_path, *, invert_robot: bool, invert_camera: bool = False) -> dict:
    doc = read_artefact(det_path, "detections")
    pairs = []
    for f in doc["frames"]:
        if f["camera_id"] != "cam0":
            continue
        P = pose_from_dict(f["base_T_flange"], "P")
        C = pose_from_dict(f["cam_T_target"], "C")
        pairs.append(
            {
                "base_T_flange": pose_to_dict(se3.invert_T(P) if invert_robot else P),
                "cam_T_target": pose_to_dict(se3.invert_T(C) if invert_camera else C),
            }
        )
    return {"configuration": doc["configuration"], "pairs": pairs}


@pytest.mark.parametrize(
    ("invert_robot", "invert_camera", "needle", "flag"),
    [
        (True, False, "robot poses look inverted", "--robot-poses flange_T_base"),
        (False, True, "camera poses look inverted", "--camera-poses-are target_T_cam"),
    ],
)
def test_wrong_conventions_stop_with_exit_2_naming_the_mistake(
    tmp_path, invert_robot, invert_camera, needle, flag
):
    """The table reader reads millimetres from the lengths themselves; the inversions it cannot see."""
    det, _ = _detections(
        tmp_path, "eye_in_hand", "arm6", errors={"corner_noise_px": 0.3}, robot={"n_poses": 10}
    )
    table = tmp_path / "pairs.yaml"
    table.write_text(
        yaml.safe_dump(_inverted_table(det, invert_robot=invert_robot, invert_camera=invert_camera))
    )
    out = tmp_path / "poses.yaml"
    result = run_cli(["filter", str(table), "-o", str(out)])
    assert result.exit_code == 2, result.stderr
    assert needle in result.stderr and "pairs.yaml" in result.stderr
    errors = [line for line in result.stderr.splitlines() if line.startswith("handeye filter:")]
    assert len(errors) == 1 and flag in errors[0] and "Traceback" not in result.stderr and not out.exists()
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


def _rewrite_frames(det, tmp_path, change) -> object:
    doc = read_artefact(det, "detections")
    for f in doc["frames"]:
        change(f)
    out = tmp_path / "changed.yaml"
    out.write_bytes(dump_yaml(doc))
    return out


def test_all_frames_dropped_as_moving_names_keep_moving(tmp_path):
    det, _ = _detections(
        tmp_path, "eye_in_hand", "arm6", errors={"corner_noise_px": 0.3}, robot={"n_poses": 8}
    )
    moving = _rewrite_frames(det, tmp_path, lambda f: f.update(moving=True))
    result = run_cli(["filter", str(moving), "-o", str(tmp_path / "poses.yaml")])
    assert result.exit_code == 1 and "Traceback" not in result.stderr
    assert "only 0 usable frames" in result.stderr and "moving 8 frames" in result.stderr
    assert "--keep-moving" in result.stderr and "changed.yaml" in result.stderr
    assert (
        run_cli(["filter", str(moving), "-o", str(tmp_path / "poses.yaml"), "--keep-moving", "-q"]).exit_code
        == 0
    )


def test_frames_of_unknown_timing_are_never_dropped_as_moving(tmp_path):
    """A recording without stamps: A1's detect writes ``timing: unknown`` and no moving flag."""
    det, _ = _detections(
        tmp_path, "eye_in_hand", "arm6", errors={"corner_noise_px": 0.3}, robot={"n_poses": 8}
    )

    def unknown(f):
        f["timing"] = "unknown"
        f["moving"] = True  # even a stale flag: without stamps nothing says the robot moved

    out = tmp_path / "poses.yaml"
    result = run_cli(["filter", str(_rewrite_frames(det, tmp_path, unknown)), "-o", str(out)])
    assert result.exit_code == 0, result.stderr
    doc = read_artefact(out, "poseset")
    assert len(doc["frames"]) == 8 and not [d for d in doc["dropped"] if d["reason"] == "moving"]
    assert doc["checks"]["timing"]["unknown_frames"] == 8 and "timing unknown for 8 frames" in result.stderr


def test_default_tolerances_come_from_the_data_and_are_printed(tmp_path):
    """0.3 px / 0.2 mm noise, no outliers: nothing dropped; each tolerance printed with its numbers."""
    noise = {"corner_noise_px": 0.3, "robot_noise_mm": 0.2, "robot_noise_deg": 0.02}
    det, _ = _detections(tmp_path, "eye_in_hand", "arm6", errors=noise, robot={"n_poses": 14})
    out = tmp_path / "poses.yaml"
    result = run_cli(["filter", str(det), "-o", str(out)])
    assert result.exit_code == 0, result.stderr
    doc = read_artefact(out, "poseset")
    assert len(doc["frames"]) == 14 and doc["dropped"] == []
    tols = doc["checks"]["tolerances"]
    for name in ("angle_tol_deg", "pitch_tol_mm"):
        assert tols[name]["source"] == "auto" and tols[name]["value"] > 0 and tols[name]["n"] == 91
        assert f"tolerance --{name.replace('_', '-')}: {tols[name]['value']:.3g}" in result.stderr
    reproj = tols["max_reproj_px"]["cam0"]
    assert reproj["source"] == "auto" and reproj["median"] == pytest.approx(0.3, rel=0.5)
    assert "auto: median" in result.stderr and "robust sigma" in result.stderr
    # the numbers stay available
    given = run_cli(
        ["filter", str(det), "-o", str(out), "--angle-tol-deg", "0.7", "--max-reproj-px", "2", "-q"]
    )
    assert given.exit_code == 0
    tols = read_artefact(out, "poseset")["checks"]["tolerances"]
    assert tols["angle_tol_deg"] == {"value": 0.7, "source": "given", "words": "0.7 deg (given)"}
    assert tols["pitch_tol_mm"]["source"] == "auto" and tols["max_reproj_px"]["cam0"]["value"] == 2.0


@pytest.mark.parametrize("value", ["nan", "-1", "0", "inf", "lots"])
def test_bad_tolerances_exit_2(tmp_path, value):
    det, _ = _detections(tmp_path, "eye_in_hand", "arm6", robot={"n_poses": 6})
    result = run_cli(["filter", str(det), "-o", str(tmp_path / "p.yaml"), "--pitch-tol-mm", value])
    assert result.exit_code == 2 and "--pitch-tol-mm" in result.stderr and "Traceback" not in result.stderr
    assert not (tmp_path / "p.yaml").exists()
