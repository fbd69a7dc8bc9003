"""`handeye evaluate` fast by default: linearised refits agree with exact ones, degenerate sets, CSV tables."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

import handeye_cli.cli.evaluate  # noqa: F401  (registers the command)
from handeye_cli.core import se3
from handeye_cli.io.artefact import make_provenance, read_artefact
from handeye_cli.io.yaml_codec import dump as dump_yaml
from handeye_cli.model import pose_to_dict, schema_id
from handeye_cli.stages import solve as solve_stage
from tests.cli.conftest import run_cli
from tests.cli.test_evaluate import CORNER_NOISE_PX, _evaluate, _simulate, _solve

HELD = ("held_out_rot_deg", "held_out_trans_mm", "held_out_reproj_rms_px")


@pytest.fixture(scope="module")
def refined(tmp_path_factory):
    """Eye-in-hand arm, 10 poses with corners (two cameras) and robot noise; the default (refined) solve."""
    d = tmp_path_factory.mktemp("refined")
    errors = {"corner_noise_px": CORNER_NOISE_PX, "robot_noise_mm": 0.2, "robot_noise_deg": 0.02}
    poses, truth = _simulate(d, "eye_in_hand", "arm6", errors, robot={"n_poses": 10})
    return {"dir": d, "poses": poses, "truth": truth, "calib": _solve(poses, d / "calib.yaml")}


def test_linearised_leave_one_out_agrees_with_the_exact_one(refined, tmp_path):
    args = ("--no-plots", "--no-markdown", "--no-poses-curve")
    fast, _ = _evaluate(refined["calib"], refined["poses"], tmp_path / "fast.yaml", *args)
    exact, _ = _evaluate(
        refined["calib"], refined["poses"], tmp_path / "exact.yaml", "--refit", "exact", *args
    )
    cf, ce = fast["cross_validation"], exact["cross_validation"]
    assert cf["refit"]["method"] == "linearised" and ce["refit"]["method"] == "exact"
    assert cf["resolved_with"] == ce["resolved_with"] == {"solver": "kronecker", "refine": True}
    for key in HELD:
        f = np.array([p[key] for p in fast["per_pose"]])
        e = np.array([p[key] for p in exact["per_pose"]])
        # the exact folds re-estimate the noise (variance components) on their poses, the linearised ones keep
        # the full set's. Measured on this set: at most 1.0 % (deg), 1.9 % (mm), 2.6 % (px) apart (0.21 %
        # when the noise is fixed; held-out errors 0.24-0.76 deg, 0.33-2.8 mm, 0.43-0.94 px)
        np.testing.assert_allclose(f, e, rtol=0.05, err_msg=key)
        assert np.ptp(e) > 0.1 * e.mean(), key  # the poses differ: the agreement is not of constants
    z_f = np.array([p["held_out_z"] for p in fast["per_pose"]])
    z_e = np.array([p["held_out_z"] for p in exact["per_pose"]])
    np.testing.assert_allclose(z_f, z_e, atol=0.1)  # measured: 0.036 apart (0.0045 with the noise fixed)
    for key in ("rot_rms_deg", "trans_rms_mm"):
        # measured: 1.4 % (deg) and 5.6 % (mm) apart (0.14 % with the noise fixed)
        assert cf["fold_deviation"][key] == pytest.approx(ce["fold_deviation"][key], rel=0.1)
    assert [f["index"] for f in cf["flagged"]] == [f["index"] for f in ce["flagged"]]


def test_the_default_refits_never_re_run_the_refinement(refined, tmp_path, monkeypatch):
    calls = []
    real = solve_stage.run
    monkeypatch.setattr(solve_stage, "run", lambda *a, **k: calls.append(1) or real(*a, **k))
    report, _ = _evaluate(refined["calib"], refined["poses"], tmp_path / "r.yaml", "--no-plots")
    assert calls == [] and report["convergence"]["refit"]["method"] == "linearised"
    # the curve's last row is all poses: the calibration itself, and its error is the calibration's
    truth = report["metrics"]["error_vs_truth"]["flange_T_cam"]
    last = report["convergence"]["rows"][-1]
    assert last["n_poses"] == 10
    assert last["error_vs_truth"]["flange_T_cam"]["trans_mm"] == pytest.approx(truth["trans_mm"], rel=1e-3)


@pytest.mark.slow  # a refined solve of a session with a bad pose: minutes
def test_linearised_leave_one_out_of_a_refined_calibration_names_the_injected_bad_pose(tmp_path):
    errors = {"corner_noise_px": CORNER_NOISE_PX, "outliers": [{"kind": "wrong_pose", "count": 1}]}
    poses, truth_path = _simulate(tmp_path, "eye_in_hand", "arm6", errors)
    bad = [f["index"] for f in read_artefact(truth_path, "ground_truth")["frames"] if f["outlier"]]
    calib = _solve(poses, tmp_path / "calib.yaml")  # refined on the corners, the default
    report, result = _evaluate(calib, poses, tmp_path / "r.yaml", "--no-plots", "--no-poses-curve")
    cv = report["cross_validation"]
    assert cv["refit"]["method"] == "linearised" and len(cv["folds"]) == 12
    assert [f["index"] for f in cv["flagged"]] == bad
    assert cv["flagged"][0]["held_out_z"] > 2 * cv["outlier_z"]
    assert f"pose {bad[0]} stands out" in result.stderr


def test_timing_goes_to_stderr_only(refined, tmp_path):
    args = ("--cv", "none", "--no-plots", "--no-poses-curve", "--timing")
    _, result = _evaluate(refined["calib"], refined["poses"], tmp_path / "r.yaml", *args)
    assert "timing: read the inputs in" in result.stderr
    written = (tmp_path / "r.md").read_text() + (tmp_path / "r.yaml").read_text()
    assert "timing: read" not in written and " s\n" not in written


def _pairs_table(tmp_path, kind: str, n: int = 10):
    """A noise-free eye-in-hand pose-pair table: every pose the same, or only translated."""
    rng = np.random.default_rng(0)
    X = se3.make_T(se3.matrix_from_rotvec([0.1, 0.2, 1.5]), [0.04, -0.06, 0.09])
    Y = se3.make_T(se3.matrix_from_rotvec([3.0, 0.1, 0.0]), [0.45, -0.14, 0.0])
    P0 = se3.make_T(se3.matrix_from_rotvec([2.9, 0.3, 0.1]), [0.4, -0.1, 0.5])
    P = [
        P0 if kind == "identical" else se3.make_T(P0[:3, :3], P0[:3, 3] + rng.normal(0, 0.05, 3))
        for _ in range(n)
    ]
    pairs = [
        {
            "base_T_flange": pose_to_dict(p),
            "cam_T_target": pose_to_dict(se3.invert_T(X) @ se3.invert_T(p) @ Y),
        }
        for p in P
    ]
    table = tmp_path / f"{kind}.yaml"
    table.write_text(yaml.safe_dump({"configuration": "eye_in_hand", "pairs": pairs}, sort_keys=False))
    calib = {
        "schema": schema_id("calibration"),
        "configuration": "eye_in_hand",
        "solver": "kronecker",
        "dof": 6,
        "flange_T_cam": pose_to_dict(X),
        "base_T_target": pose_to_dict(Y),
        "provenance": make_provenance(["test"], {}, {}),
    }
    path = tmp_path / "calib.yaml"
    path.write_bytes(dump_yaml(calib))
    return path, table


@pytest.mark.parametrize("kind", ["identical", "translation"])
def test_degenerate_pose_sets_give_a_report_plots_and_a_clear_message(tmp_path, kind):
    calib, table = _pairs_table(tmp_path, kind)
    report, result = _evaluate(calib, table, tmp_path / "r.yaml", "--all-plots")
    m = report["metrics"]
    assert m["n_poses"] == 10 and m["loop_trans_rms_mm"] < 1e-9  # the true X and Y close every loop
    assert all("refused" in f for f in report["cross_validation"]["folds"])
    assert all("refused" in r for r in report["convergence"]["rows"])
    assert "cross-validation: no fold of the poses could be solved" in result.stderr
    assert "poses curve: no subset of the poses could be solved" in result.stderr
    for name in ("r_summary.png", "r_residuals.png", "r_convergence.png", "r_scene.png"):
        assert (tmp_path / name).read_bytes().startswith(b"\x89PNG\r\n\x1a\n"), name
    assert "no fold of the poses could be solved" in (tmp_path / "r.md").read_text()


def test_a_csv_pose_pair_table_is_evaluated_with_configuration(refined, tmp_path):
    doc = read_artefact(refined["poses"], "poseset")
    header = ["stamp"] + [
        f"{s}_{k}" for s in ("flange", "target") for k in ("tx", "ty", "tz", "qx", "qy", "qz", "qw")
    ]
    rows = [",".join(header)]
    for f in doc["frames"]:
        P, C = f["base_T_flange"], f["observations"][0]["cam_T_target"]
        values = [
            f["stamp_ns"] / 1e9,
            *P["translation_m"],
            *P["quat_xyzw"],
            *C["translation_m"],
            *C["quat_xyzw"],
        ]
        rows.append(",".join(repr(float(v)) for v in values))
    table = tmp_path / "pairs.csv"
    table.write_text("\n".join(rows) + "\n")
    out = tmp_path / "r.yaml"
    report, _ = _evaluate(
        refined["calib"], table, out, "--configuration", "eye_in_hand", "--cv", "kfold:3", "--no-plots",
        "--no-poses-curve",
    )  # fmt: skip
    m = report["metrics"]
    assert m["n_poses"] == 10 and "reproj_rms_px" not in m
    # no corners: the folds linearise the pose-pair refinement
    assert report["cross_validation"]["refit"]["method"] == "linearised"
    # the same poses as the pose set: the same loop residuals
    full, _ = _evaluate(
        refined["calib"],
        refined["poses"],
        tmp_path / "f.yaml",
        "--cv",
        "none",
        "--no-plots",
        "--no-poses-curve",
    )
    assert m["loop_trans_rms_mm"] == pytest.approx(full["metrics"]["loop_trans_rms_mm"], rel=1e-9)
    # without the option, the calibration's configuration is the one meant
    implicit, _ = _evaluate(
        refined["calib"], table, tmp_path / "i.yaml", "--cv", "none", "--no-plots", "--no-poses-curve"
    )
    assert implicit["metrics"]["loop_trans_rms_mm"] == m["loop_trans_rms_mm"]
    wrong = run_cli(
        [
            "evaluate",
            str(refined["calib"]),
            str(table),
            "-o",
            str(out),
            "--configuration",
            "eye_to_hand",
            "-q",
        ]
    )
    assert wrong.exit_code == 2 and "a calibration for eye_in_hand" in wrong.stderr
