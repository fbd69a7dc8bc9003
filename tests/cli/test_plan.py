"""`handeye plan` end to end: scenario in, a plan (YAML) and a controller CSV out."""

from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np
import pytest

import handeye_cli.cli.plan  # noqa: F401  (registers the command; the lead adds it to app.py)
from handeye_cli.core import se3
from handeye_cli.io.artefact import read_artefact
from handeye_cli.io.yaml_codec import dump as dump_yaml
from handeye_cli.model import pose_from_dict
from tests.cli.conftest import run_cli
from tests.scenarios import scenario_doc

SAMPLE = Path(__file__).resolve().parents[2] / "sample_data"
HEIGHT = {"target_height_m": 0.04, "sigma_m": 5e-4}


def _scenario(tmp_path, configuration="eye_to_hand", robot_type="parallel4", **overrides):
    if robot_type == "parallel4" and "constraints" not in overrides:
        overrides["constraints"] = HEIGHT
    path = tmp_path / "scenario.yaml"
    path.write_bytes(dump_yaml(scenario_doc(configuration, robot_type, **overrides)))
    return path


def _plan(tmp_path, scenario, *extra, name="plan"):
    out, table = tmp_path / f"{name}.yaml", tmp_path / f"{name}.csv"
    args = ["plan", str(scenario), "-o", str(out), "--csv", str(table), "--poses", "8", "--candidates", "120"]
    result = run_cli([*args, *extra])
    return result, out, table


@pytest.mark.parametrize(
    ("configuration", "robot_type"), [("eye_to_hand", "parallel4"), ("eye_in_hand", "arm6")]
)
def test_the_csv_and_the_yaml_give_the_same_poses(tmp_path, configuration, robot_type):
    result, out, table = _plan(tmp_path, _scenario(tmp_path, configuration, robot_type))
    assert result.exit_code == 0, result.stderr
    assert result.stdout == ""
    plan = read_artefact(out, "plan")
    rows = list(csv.DictReader(io.StringIO(table.read_text())))
    assert len(rows) == len(plan["poses"]) == 8
    for row, pose in zip(rows, plan["poses"], strict=True):
        T = pose_from_dict(pose["base_T_flange"], "base_T_flange")
        assert int(row["index"]) == pose["index"]
        xyz = [float(row[k]) for k in ("x_mm", "y_mm", "z_mm")]
        np.testing.assert_allclose(xyz, [pose["x_mm"], pose["y_mm"], pose["z_mm"]], atol=1e-4)
        np.testing.assert_allclose(xyz, 1e3 * T[:3, 3], atol=1e-4)
        if robot_type == "parallel4":
            yaw = float(row["yaw_deg"])
            assert yaw == pytest.approx(pose["yaw_deg"], abs=1e-6)
            R = se3.Rz(np.deg2rad(yaw)) @ se3.Rx(np.pi)  # flange z down
        else:
            abc = [float(row[k]) for k in ("a_deg", "b_deg", "c_deg")]
            np.testing.assert_allclose(abc, pose["abc_deg"], atol=1e-6)
            R = se3.matrix_from_euler(np.deg2rad(abc), "ZYX")  # KUKA: Rz(A) Ry(B) Rx(C)
            np.testing.assert_allclose(
                se3.matrix_from_rotvec(np.deg2rad(pose["rotvec_deg"])), T[:3, :3], atol=1e-9
            )
        np.testing.assert_allclose(R, T[:3, :3], atol=1e-7)
    predicted = plan["predicted"]
    assert predicted["name"] == ("base_T_cam" if configuration == "eye_to_hand" else "flange_T_cam")
    assert all(0 < s < 5 for s in predicted["trans_sigma_mm"]) and all(
        0 < s < 0.5 for s in predicted["rot_sigma_deg"]
    )
    assert plan["checks"]["solvability"]["ok"] is True
    assert "predicted 1-sigma" in result.stderr


def test_the_same_seed_writes_the_same_bytes_and_another_seed_other_poses(tmp_path):
    scenario = _scenario(tmp_path)
    _, a, a_csv = _plan(tmp_path, scenario, "--seed", "3", name="a")
    _, b, b_csv = _plan(tmp_path, scenario, "--seed", "3", name="b")
    _, c, _ = _plan(tmp_path, scenario, "--seed", "4", name="c")
    assert a.read_bytes().replace(b"a.yaml", b"b.yaml").replace(b"a.csv", b"b.csv") == b.read_bytes()
    assert a_csv.read_bytes() == b_csv.read_bytes()
    poses = [[p["base_T_flange"]["translation_m"] for p in read_artefact(f, "plan")["poses"]] for f in (a, c)]
    assert poses[0] != poses[1]


def test_the_sample_scenario_plans_to_stdout(tmp_path):
    scenario = SAMPLE / "e2h_parallel4" / "scenario.yaml"
    table = tmp_path / "p.csv"
    result = run_cli(
        ["plan", str(scenario), "-o", "-", "--csv", str(table), "--poses", "6", "--candidates", "60", "-q"]
    )
    assert result.exit_code == 0, result.stderr
    assert result.stdout.startswith("schema: handeye/plan/1") and result.stderr == ""
    assert table.read_text().startswith("index,x_mm,y_mm,z_mm,yaw_deg\n")


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--poses", "2"], "--poses: at least 3"),
        (["--candidates", "4"], "--candidates"),
        (["--robot-sigma-mm", "0"], "robot_sigma_m"),
        (["--csv", "missing_dir/plan.csv"], "does not exist"),
    ],
)
def test_bad_options_exit_2_with_one_line_and_no_output(tmp_path, monkeypatch, args, message):
    monkeypatch.chdir(tmp_path)
    scenario = _scenario(tmp_path)
    result = run_cli(["plan", str(scenario), "-o", "plan.yaml", *args])
    assert result.exit_code == 2
    assert message in result.stderr and result.stderr.count("\n") == 1
    assert not (tmp_path / "plan.yaml").exists()


def test_a_4dof_scenario_without_the_height_exits_2(tmp_path):
    result, out, table = _plan(tmp_path, _scenario(tmp_path, constraints={"target_flat": True}))
    assert result.exit_code == 2 and result.stderr.count("\n") == 1
    assert "constraints.target_height_m" in result.stderr
    assert not out.exists() and not table.exists()


def test_an_invalid_scenario_exits_2(tmp_path):
    path = tmp_path / "scenario.yaml"
    path.write_bytes(dump_yaml({**scenario_doc("eye_to_hand", "parallel4"), "robot": {"type": "delta"}}))
    result, out, _ = _plan(tmp_path, path)
    assert result.exit_code == 2 and result.stderr.count("\n") == 1 and "robot" in result.stderr
    assert not out.exists()


def test_a_camera_that_cannot_see_the_workspace_exits_1(tmp_path):
    result, out, _ = _plan(tmp_path, _scenario(tmp_path), "--margin-px", "400")
    assert result.exit_code == 1 and result.stderr.count("\n") == 1
    assert "show the whole board" in result.stderr and "--margin-px" in result.stderr
    assert not out.exists()
