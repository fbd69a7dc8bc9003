"""`handeye evaluate` end to end on simulated sessions whose true errors are known."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

import handeye_cli.cli.evaluate  # noqa: F401  (registers the command)
from handeye_cli.convert import UNKNOWNS
from handeye_cli.core import se3
from handeye_cli.core.solve import SOLVERS
from handeye_cli.io.artefact import make_provenance, read_artefact
from handeye_cli.io.yaml_codec import dump as dump_yaml
from handeye_cli.model import Configuration, pose_from_dict, pose_to_dict, schema_id
from tests.cli.conftest import run_cli
from tests.scenarios import scenario_doc

CORNER_NOISE_PX = 0.3
E2H_HEIGHT = {"target_height_m": 0.04, "sigma_m": 1e-3}


def _simulate(directory, configuration, robot_type, errors, **overrides):
    directory.mkdir(exist_ok=True)
    scen = directory / "scenario.yaml"
    robot = {"n_poses": 12, **overrides.pop("robot", {})}
    doc = scenario_doc(configuration, robot_type, errors=errors, robot=robot, **overrides)
    scen.write_bytes(dump_yaml(doc))
    poses, truth = directory / "poses.yaml", directory / "truth.yaml"
    args = ["simulate", str(scen), "--emit", "poseset", "-o", str(poses), "--ground-truth", str(truth), "-q"]
    assert run_cli(args).exit_code == 0
    return poses, truth


def _solve(poses, out, *extra):
    result = run_cli(["solve", str(poses), "-o", str(out), "-q", *extra])
    assert result.exit_code == 0, result.stderr
    return out


def _evaluate(calib, poses, out, *extra):
    result = run_cli(["evaluate", str(calib), str(poses), "-o", str(out), *extra])
    assert result.exit_code == 0, result.stderr
    return read_artefact(out, "report"), result


def _calibration_file(path, truth: dict, X: np.ndarray, Y: np.ndarray, dof: int):
    """A calibration artefact holding the given X and Y (the truth, or a perturbed solution)."""
    x_key, y_key = UNKNOWNS[Configuration(truth["configuration"])]
    doc = {
        "schema": schema_id("calibration"),
        "configuration": truth["configuration"],
        "solver": "kronecker",
        "dof": dof,
        x_key: pose_to_dict(X),
        y_key: pose_to_dict(Y),
        "provenance": make_provenance(["test"], {}, {}),
    }
    path.write_bytes(dump_yaml(doc))
    return path


@pytest.fixture(scope="module")
def eih(tmp_path_factory):
    """Eye-in-hand 6-DOF arm, 12 poses, two cameras, corner noise only; refined calibration."""
    d = tmp_path_factory.mktemp("eih")
    poses, truth = _simulate(d, "eye_in_hand", "arm6", {"corner_noise_px": CORNER_NOISE_PX})
    return {"dir": d, "poses": poses, "truth": truth, "calib": _solve(poses, d / "calib.yaml", "--refine")}


def test_error_vs_truth_is_the_true_error_and_the_loop_residual_is_the_pnp_error(eih, tmp_path):
    truth = read_artefact(eih["truth"], "ground_truth")
    calib = read_artefact(eih["calib"], "calibration")
    report, result = _evaluate(
        eih["calib"], eih["poses"], tmp_path / "r.yaml", "--ground-truth", str(eih["truth"]),
        "--cv", "none", "--no-plots", "--no-poses-curve",
    )  # fmt: skip
    m = report["metrics"]
    assert report["ground_truth"] == "truth.yaml" and m["error_vs_truth"]["source"] == "ground truth"
    for key in ("flange_T_cam", "base_T_target"):
        A, B = pose_from_dict(calib[key], key), pose_from_dict(truth[key], key)
        rot = np.rad2deg(se3.rotation_distance(A[:3, :3], B[:3, :3]))
        assert m["error_vs_truth"][key]["rot_deg"] == pytest.approx(rot, abs=1e-9)
        assert m["error_vs_truth"][key]["trans_mm"] == pytest.approx(
            1e3 * se3.translation_distance(A, B), abs=1e-9
        )
    assert "error vs ground truth: flange_T_cam" in result.stderr

    # the true X and Y as the calibration: the loop residual is exactly the PnP error of each view,
    # and the chain's reprojection RMS is the injected corner noise (0.3 px per axis -> 0.42 px)
    true_calib = _calibration_file(
        tmp_path / "true.yaml", truth, pose_from_dict(truth["flange_T_cam"], "X"),
        pose_from_dict(truth["base_T_target"], "Y"), 6,
    )  # fmt: skip
    report, _ = _evaluate(
        true_calib, eih["poses"], tmp_path / "t.yaml", "--cv", "none", "--no-plots", "--no-poses-curve"
    )
    poses = read_artefact(eih["poses"], "poseset")
    for row, frame, gt in zip(report["per_pose"], poses["frames"], truth["frames"], strict=True):
        E = se3.invert_T(pose_from_dict(gt["cam_T_target"]["cam0"], "C")) @ pose_from_dict(
            frame["observations"][0]["cam_T_target"], "C"
        )
        assert row["rot_deg"] == pytest.approx(np.rad2deg(se3.rotation_angle(E[:3, :3])), abs=1e-6)
        assert row["trans_mm"] == pytest.approx(1e3 * np.linalg.norm(E[:3, 3]), abs=1e-6)
    expected_px = CORNER_NOISE_PX * np.sqrt(2)
    assert 0.85 * expected_px < report["metrics"]["reproj_rms_px"] < 1.15 * expected_px
    assert report["metrics"]["error_vs_truth"]["flange_T_cam"]["trans_mm"] < 1e-9


def test_loop_and_repeat_positioning_follow_the_robot_noise(tmp_path):
    sigma_mm = 0.5
    poses, truth_path = _simulate(
        tmp_path, "eye_in_hand", "arm6", {"corner_noise_px": 0.0, "robot_noise_mm": sigma_mm}
    )
    truth = read_artefact(truth_path, "ground_truth")
    X, Y = pose_from_dict(truth["flange_T_cam"], "X"), pose_from_dict(truth["base_T_target"], "Y")
    calib = _calibration_file(tmp_path / "true.yaml", truth, X, Y, 6)
    report, _ = _evaluate(calib, poses, tmp_path / "r.yaml", "--cv", "none", "--no-plots", "--no-poses-curve")
    m = report["metrics"]
    # noise-free PnP, true X and Y: the loop error is the robot's position error, 3 axes of sigma
    expected = sigma_mm * np.sqrt(3)
    assert 0.7 * expected < m["loop_trans_rms_mm"] < 1.4 * expected
    assert m["loop_rot_rms_deg"] < 1e-6
    n = m["n_poses"]
    assert 0.7 * expected * np.sqrt((n - 1) / n) < m["repeat_positioning"]["rms_mm"] < 1.4 * expected


def test_a_perturbed_calibration_is_worse_by_every_metric(eih, tmp_path):
    calib = read_artefact(eih["calib"], "calibration")
    X = pose_from_dict(calib["flange_T_cam"], "X")
    # X rotated by 0.5 deg and shifted by 5 mm; Y and every option (provenance) kept
    bad = dict(calib)
    axis = np.array([1.0, 2.0, -1.0]) / np.sqrt(6.0)
    X_bad = se3.make_T(
        X[:3, :3] @ se3.matrix_from_rotvec(np.deg2rad(0.5) * axis), X[:3, 3] + [0.003, -0.004, 0.0]
    )
    bad["flange_T_cam"] = pose_to_dict(X_bad)
    bad_path = tmp_path / "bad.yaml"
    bad_path.write_bytes(dump_yaml(bad))
    args = ("--cv", "kfold:3", "--no-plots", "--no-poses-curve")
    good, _ = _evaluate(eih["calib"], eih["poses"], tmp_path / "good_r.yaml", *args)
    worse, _ = _evaluate(bad_path, eih["poses"], tmp_path / "bad_r.yaml", *args)
    g, b = good["metrics"], worse["metrics"]
    for key in ("loop_rot_rms_deg", "loop_trans_rms_mm", "reproj_rms_px"):
        assert b[key] > 1.2 * g[key], key
    assert b["repeat_positioning"]["rms_mm"] > 1.5 * g["repeat_positioning"]["rms_mm"]
    for key in ("rot_deg", "trans_mm"):
        assert b["error_vs_truth"]["flange_T_cam"][key] > 2 * g["error_vs_truth"]["flange_T_cam"][key]
    gd, bd = good["cross_validation"]["fold_deviation"], worse["cross_validation"]["fold_deviation"]
    assert bd["rot_rms_deg"] > 2 * gd["rot_rms_deg"] and bd["trans_rms_mm"] > 2 * gd["trans_rms_mm"]
    # the folds are re-solved from the data with the calibration's own options (refinement included)
    assert good["cross_validation"]["resolved_with"] == {"solver": "kronecker", "refine": True}
    # the numbers quoted are those of the injected perturbation: 0.5 deg and 5 mm
    assert b["error_vs_truth"]["flange_T_cam"]["trans_mm"] == pytest.approx(5.0, abs=1.0)
    assert b["error_vs_truth"]["flange_T_cam"]["rot_deg"] == pytest.approx(0.5, abs=0.2)


def test_cross_validation_names_the_injected_bad_pose(tmp_path):
    errors = {"corner_noise_px": CORNER_NOISE_PX, "outliers": [{"kind": "wrong_pose", "count": 1}]}
    poses, truth_path = _simulate(tmp_path, "eye_in_hand", "arm6", errors)
    bad = [f["index"] for f in read_artefact(truth_path, "ground_truth")["frames"] if f["outlier"]]
    calib = _solve(poses, tmp_path / "calib.yaml", "--no-refine")
    report, result = _evaluate(
        calib, poses, tmp_path / "r.yaml", "--cv", "loo", "--no-plots", "--no-poses-curve"
    )
    cv = report["cross_validation"]
    assert cv["method"] == "leave-one-out" and len(cv["folds"]) == 12
    assert [f["index"] for f in cv["flagged"]] == bad
    assert cv["flagged"][0]["held_out_z"] > 2 * cv["outlier_z"]
    assert f"pose {bad[0]} stands out" in result.stderr
    md = (tmp_path / "r.md").read_text()
    assert f"robust z > 3): {bad[0]}." in md


def test_the_comparison_runs_every_solver_and_lists_the_4dof_refusals(tmp_path):
    poses, truth = _simulate(
        tmp_path, "eye_to_hand", "parallel4", {"corner_noise_px": CORNER_NOISE_PX}, constraints=E2H_HEIGHT
    )
    calib = _solve(poses, tmp_path / "calib.yaml", "--no-refine")
    report, result = _evaluate(
        calib,
        poses,
        tmp_path / "r.yaml",
        "--solvers",
        "all",
        "--cv",
        "none",
        "--no-plots",
        "--no-poses-curve",
    )
    rows = report["comparison"]
    assert [r["solver"] for r in rows if r["refine"] is False] == ["kronecker", "kronecker", *SOLVERS[1:]]
    ok = [(r["solver"], r.get("vertical_correction"), r["refine"]) for r in rows if r["status"] == "ok"]
    assert ok == [("kronecker", True, False), ("kronecker", True, True)]
    for r in rows:
        if r["solver"] != "kronecker":
            assert r["status"] == "refused" and "not defined for a 4-DOF robot" in r["message"]
    no_vc = next(r for r in rows if r.get("vertical_correction") is False)
    assert no_vc["status"] == "refused" and "--target-height-mm" in no_vc["message"]
    # refinement helps: errors vs truth of the 4-DOF split into horizontal and vertical
    lin, ref = (r["error_vs_truth"]["base_T_cam"] for r in rows[:2])
    assert ref["trans_mm"] < lin["trans_mm"] and {"trans_horizontal_mm", "rot_yaw_deg"} <= set(lin)
    assert "time ms" in result.stderr and result.stderr.count("refused:") == len(SOLVERS)
    assert "time" not in (tmp_path / "r.yaml").read_text()

    # 6-DOF: every solver runs, each with and without refinement
    poses6, _ = _simulate(
        tmp_path / "six", "eye_in_hand", "arm6", {"corner_noise_px": CORNER_NOISE_PX}, robot={"n_poses": 6}
    )
    calib6 = _solve(poses6, tmp_path / "six" / "calib.yaml", "--no-refine")
    report6, _ = _evaluate(
        calib6,
        poses6,
        tmp_path / "six" / "r.yaml",
        "--solvers",
        "all",
        "--cv",
        "none",
        "--no-plots",
        "--no-poses-curve",
    )
    rows6 = report6["comparison"]
    assert [(r["solver"], r["refine"]) for r in rows6] == [(s, f) for s in SOLVERS for f in (False, True)]
    assert all(r["status"] == "ok" and "vertical_correction" not in r for r in rows6)
    assert {r["solver"] for r in rows6 if "raw_orthogonality" in r} == {"kronecker", "andreff"}


def test_plots_and_report_are_valid_and_byte_identical_on_a_rerun(tmp_path):
    poses, _ = _simulate(
        tmp_path, "eye_to_hand", "parallel4", {"corner_noise_px": CORNER_NOISE_PX}, constraints=E2H_HEIGHT
    )
    calib = _solve(poses, tmp_path / "calib.yaml", "--no-refine")
    outputs = {}
    for run in ("a", "b"):
        d = tmp_path / run
        d.mkdir()
        # with a solver comparison, whose wall times go to stderr only
        report, _ = _evaluate(
            calib, poses, d / "report.yaml", "--cv", "kfold:4", "--solvers", "kronecker", "--all-plots", "-q"
        )
        outputs[run] = {p.name: p.read_bytes() for p in sorted(d.iterdir())}
    names = ["report.md", "report.yaml", "report_convergence.png", "report_residuals.png", "report_scene.png"]
    assert sorted(outputs["a"]) == sorted([*names, "report_summary.png"])
    drawn = ["report_summary.png", "report_residuals.png", "report_convergence.png", "report_scene.png"]
    assert report["plots"] == drawn
    for name, data in outputs["a"].items():
        if name.endswith(".png"):
            assert (
                data.startswith(b"\x89PNG\r\n\x1a\n")
                and data[12:16] == b"IHDR"
                and data.endswith(b"IEND\xaeB`\x82")
            )
        assert outputs["b"][name] == data, name  # the Markdown too: it holds no wall times
    from matplotlib.image import imread

    assert imread(tmp_path / "a" / "report_scene.png").shape[:2] == (700, 800)
    md = outputs["a"]["report.md"].decode()
    assert "![summary](report_summary.png)" in md and "![residuals](report_residuals.png)" in md
    assert "## Per pose" in md
    assert "## Solver comparison" in md and "time" not in md and " ms" not in md
    assert report["convergence"]["rows"][-1]["n_poses"] == 12
    assert yaml.safe_load(outputs["a"]["report.yaml"])["provenance"]["inputs"].keys() == {
        "calib.yaml",
        "poses.yaml",
    }


def test_a_pose_pair_table_without_corners_is_evaluated_without_reprojection(eih, tmp_path):
    doc = read_artefact(eih["poses"], "poseset")
    pairs = [
        {"base_T_flange": f["base_T_flange"], "cam_T_target": f["observations"][0]["cam_T_target"]}
        for f in doc["frames"]
    ]
    table = tmp_path / "pairs.yaml"
    table.write_text(yaml.safe_dump({"configuration": "eye_in_hand", "pairs": pairs}, sort_keys=False))
    calib = _solve(table, tmp_path / "calib.yaml", "--no-refine")
    report, _ = _evaluate(calib, table, tmp_path / "r.yaml", "--cv", "kfold:4", "--no-plots")
    m = report["metrics"]
    assert "reproj_rms_px" not in m and "error_vs_truth" not in m and m["n_poses"] == 12
    assert report["metrics"]["repeat_positioning"]["point"] == "board origin"


@pytest.mark.parametrize(
    ("extra", "needle"),
    [
        (["--cv", "kfold:1"], "--cv 'kfold:1': expected auto, loo, kfold:K"),
        (["--cv", "kfold:40"], "only 12 poses"),
        (["--solvers", "kronecker,magic"], "unknown solver 'magic'"),
        (["--plots", "missing_dir"], "not a directory"),
    ],
)
def test_bad_options_exit_2_with_one_line_and_no_report(eih, tmp_path, extra, needle):
    out = tmp_path / "r.yaml"
    extra = [str(tmp_path / e) if e == "missing_dir" else e for e in extra]
    result = run_cli(
        ["evaluate", str(eih["calib"]), str(eih["poses"]), "-o", str(out), "--no-poses-curve", *extra]
    )
    assert result.exit_code == 2 and needle in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1 and not out.exists()


def test_a_calibration_of_the_other_configuration_is_refused(eih, tmp_path):
    calib = read_artefact(eih["calib"], "calibration")
    other = {k: v for k, v in calib.items() if k not in ("flange_T_cam", "base_T_target")}
    other = {**other, "configuration": "eye_to_hand", "base_T_cam": calib["flange_T_cam"]}
    other["flange_T_target"] = calib["base_T_target"]
    path = tmp_path / "other.yaml"
    path.write_bytes(dump_yaml(other))
    result = run_cli(["evaluate", str(path), str(eih["poses"]), "-o", str(tmp_path / "r.yaml")])
    assert (
        result.exit_code == 2
        and "a calibration for eye_to_hand, but poses.yaml is eye_in_hand" in result.stderr
    )
