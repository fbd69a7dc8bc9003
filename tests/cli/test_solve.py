"""`handeye solve` end to end: pose sets and pose-pair tables in, calibrations out."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from handeye_cli.core import se3
from handeye_cli.core.solve import SOLVERS
from handeye_cli.io.artefact import read_artefact
from handeye_cli.io.yaml_codec import dump as dump_yaml
from handeye_cli.model import pose_from_dict, pose_to_dict
from tests.cli.conftest import run_cli
from tests.scenarios import scenario_doc


def _simulate_poseset(tmp_path, configuration, robot_type, **overrides):
    scen = tmp_path / "scenario.yaml"
    scen.write_bytes(dump_yaml(scenario_doc(configuration, robot_type, **overrides)))
    poses, truth = tmp_path / "poses.yaml", tmp_path / "truth.yaml"
    args = ["simulate", str(scen), "--emit", "poseset", "-o", str(poses), "--ground-truth", str(truth), "-q"]
    assert run_cli(args).exit_code == 0
    return poses, read_artefact(truth, "ground_truth")


def _errors(calib: dict, truth: dict, key: str) -> tuple[float, float]:
    A, B = pose_from_dict(calib[key], key), pose_from_dict(truth[key], key)
    return float(np.rad2deg(se3.rotation_distance(A[:3, :3], B[:3, :3]))), float(
        se3.translation_distance(A, B)
    )


def test_solver_names_match_the_core():
    from handeye_cli.cli.solve import Solver

    assert tuple(s.value for s in Solver) == SOLVERS


def test_noise_free_4dof_eye_to_hand_with_the_height_from_the_pose_set(tmp_path):
    noise_free = {"corner_noise_px": 0.0}
    poses, truth = _simulate_poseset(
        tmp_path,
        "eye_to_hand",
        "parallel4",
        errors=noise_free,
        constraints={"target_height_m": 0.04, "sigma_m": 1e-3},
    )
    out = tmp_path / "calib.yaml"
    result = run_cli(["solve", str(poses), "-o", str(out), "--no-refine"])
    assert result.exit_code == 0, result.stderr
    calib = read_artefact(out, "calibration")
    assert calib["dof"] == 4 and calib["vertical_correction"]["applied"]
    for key in ("base_T_cam", "flange_T_target"):
        rot_deg, trans_m = _errors(calib, truth, key)
        # exact corners through PnP and YAML: the whole chain is exact to ~1e-10
        assert rot_deg < 1e-7 and trans_m < 1e-8
    assert "unobservable height fixed by target_height_m of the pose set = 40.00 mm" in result.stderr
    # the default refinement on the (exact) corners keeps the answer exact, started from the linear one
    refined = tmp_path / "refined.yaml"
    assert run_cli(["solve", str(poses), "-o", str(refined), "-q"]).exit_code == 0
    calib = read_artefact(refined, "calibration")
    assert calib["solver"] == "kronecker+refine"
    for key in ("base_T_cam", "flange_T_target"):
        rot_deg, trans_m = _errors(calib, truth, key)
        assert rot_deg < 1e-7 and trans_m < 1e-8


def test_4dof_without_a_height_exits_1_naming_the_option(tmp_path):
    poses, _ = _simulate_poseset(tmp_path, "eye_to_hand", "parallel4")
    out = tmp_path / "calib.yaml"
    result = run_cli(["solve", str(poses), "-o", str(out)])
    assert result.exit_code == 1
    assert "--target-height-mm" in result.stderr and len(result.stderr.strip().splitlines()) == 1
    assert not out.exists()
    # the number on the command line is enough
    assert run_cli(["solve", str(poses), "-o", str(out), "--target-height-mm", "40", "-q"]).exit_code == 0


@pytest.mark.parametrize("solver", SOLVERS)
def test_every_solver_6dof_eye_in_hand_through_the_cli(tmp_path, solver):
    poses, truth = _simulate_poseset(tmp_path, "eye_in_hand", "arm6", errors={"corner_noise_px": 0.0})
    out = tmp_path / "calib.yaml"
    assert (
        run_cli(["solve", str(poses), "-o", str(out), "--solver", solver, "--no-refine", "-q"]).exit_code == 0
    )
    calib = read_artefact(out, "calibration")
    assert calib["solver"] == solver and calib["dof"] == 6
    for key in ("flange_T_cam", "base_T_target"):
        rot_deg, trans_m = _errors(calib, truth, key)
        assert rot_deg < 1e-6 and trans_m < 1e-7


def test_refinement_reports_uncertainty_and_robot_corrections(tmp_path):
    noisy = {"corner_noise_px": 0.3, "robot_noise_mm": 0.2, "robot_noise_deg": 0.02}
    poses, truth = _simulate_poseset(tmp_path, "eye_in_hand", "arm6", errors=noisy, robot={"n_poses": 12})
    out = tmp_path / "calib.yaml"
    result = run_cli(["solve", str(poses), "-o", str(out), "--refine"])
    assert result.exit_code == 0, result.stderr
    calib = read_artefact(out, "calibration")
    sig = {t["name"]: t for t in calib["uncertainty"]["transforms"]}
    assert set(sig) == {"flange_T_cam", "base_T_target"}
    rot_deg, trans_m = _errors(calib, truth, "flange_T_cam")
    # the true error is of the order of the reported sigma (NEES is checked in tests/core over seeds)
    assert trans_m * 1e3 < 4 * np.linalg.norm(sig["flange_T_cam"]["trans_sigma_mm"])
    assert 0.01 < max(sig["flange_T_cam"]["trans_sigma_mm"]) < 5.0
    assert len(calib["robot_corrections"]) == 12
    assert "1-sigma flange_T_cam" in result.stderr


def _table_from_poseset(poses_path, *, matrices: bool) -> dict:
    doc = read_artefact(poses_path, "poseset")
    pairs = []
    for f in doc["frames"]:
        P = pose_from_dict(f["base_T_flange"], "P")
        C = pose_from_dict(f["observations"][0]["cam_T_target"], "C")
        enc = (lambda T: T.tolist()) if matrices else pose_to_dict
        pairs.append({"stamp": f["stamp_ns"] / 1e9, "base_T_flange": enc(P), "cam_T_target": enc(C)})
    return {"configuration": doc["configuration"], "pairs": pairs}


def test_pose_pair_yaml_and_csv_give_the_pose_sets_answer(tmp_path):
    poses, _ = _simulate_poseset(tmp_path, "eye_in_hand", "arm6")
    ref = tmp_path / "ref.yaml"
    assert run_cli(["solve", str(poses), "-o", str(ref), "--no-refine", "-q"]).exit_code == 0
    X_ref = pose_from_dict(read_artefact(ref, "calibration")["flange_T_cam"], "X")

    inputs = {}
    for matrices in (True, False):
        table = tmp_path / f"pairs_{matrices}.yaml"
        table.write_text(yaml.safe_dump(_table_from_poseset(poses, matrices=matrices), sort_keys=False))
        inputs[table] = []
    doc = _table_from_poseset(poses, matrices=False)
    rows = ["stamp,flange_tx,flange_ty,flange_tz,flange_qx,flange_qy,flange_qz,flange_qw,"
            "target_tx,target_ty,target_tz,target_qx,target_qy,target_qz,target_qw"]  # fmt: skip
    for p in doc["pairs"]:
        values = [p["stamp"], *p["base_T_flange"]["translation_m"], *p["base_T_flange"]["quat_xyzw"]]
        values += [*p["cam_T_target"]["translation_m"], *p["cam_T_target"]["quat_xyzw"]]
        rows.append(",".join(repr(float(v)) for v in values))
    csv = tmp_path / "pairs.csv"
    csv.write_text("\n".join(rows) + "\n")
    inputs[csv] = ["--configuration", "eye_in_hand"]
    for path, extra in inputs.items():
        out = tmp_path / f"{path.stem}_calib.yaml"
        # the linear solve alone: the pose-pair default refines, the pose set's on its corners
        result = run_cli(["solve", str(path), "-o", str(out), "-q", "--no-refine", *extra])
        assert result.exit_code == 0, result.stderr
        X = pose_from_dict(read_artefact(out, "calibration")["flange_T_cam"], "X")
        np.testing.assert_allclose(X, X_ref, atol=1e-12)
    assert (
        run_cli(["solve", str(csv), "-o", str(tmp_path / "x.yaml")]).exit_code == 2
    )  # CSV needs --configuration


def _bump(i: int, key: str, delta: float):
    """Add ``delta`` to the rotation entry (0, 1) of one pose of the table."""

    def mutate(pairs):
        pairs[i][key][0][1] += delta

    return mutate


@pytest.mark.parametrize(
    ("mutate", "exit_code", "needle"),
    [
        (lambda pairs: pairs[3]["cam_T_target"][0].__setitem__(0, float("nan")), 2, "pairs[3].cam_T_target"),
        (_bump(2, "base_T_flange", 0.05), 2, "pairs[2].base_T_flange: rotation not orthonormal"),
        (_bump(2, "base_T_flange", 1e-8), 0, None),  # re-orthonormalised quietly
        (lambda pairs: pairs.__delitem__(slice(2, None)), 1, "pairs.yaml: need at least 3 poses, got 2"),
        (
            lambda pairs: pairs.__setitem__(slice(None), [pairs[0]] * 5),
            1,
            "only 1 distinct robot poses among 5",
        ),
    ],
)
def test_bad_or_degenerate_tables(tmp_path, mutate, exit_code, needle):
    poses, _ = _simulate_poseset(tmp_path, "eye_in_hand", "arm6")
    table = _table_from_poseset(poses, matrices=True)
    mutate(table["pairs"])
    path = tmp_path / "pairs.yaml"
    path.write_text(yaml.safe_dump(table, sort_keys=False))
    out = tmp_path / "calib.yaml"
    result = run_cli(["solve", str(path), "-o", str(out), "-q"])
    assert result.exit_code == exit_code, result.stderr
    if needle:
        assert needle in result.stderr and len(result.stderr.strip().splitlines()) == 1
        assert not out.exists()


def test_parallel_axes_on_a_claimed_6dof_robot_name_the_fix(tmp_path):
    poses, _ = _simulate_poseset(tmp_path, "eye_to_hand", "parallel4")
    result = run_cli(["solve", str(poses), "-o", str(tmp_path / "c.yaml"), "--dof", "6"])
    assert result.exit_code == 1 and "parallel" in result.stderr and "--dof 4" in result.stderr


def test_ros_export_and_config_round_trip(tmp_path):
    poses, _ = _simulate_poseset(tmp_path, "eye_to_hand", "parallel4")
    out = tmp_path / "calib.yaml"
    args = ["solve", str(poses), "-o", str(out), "--target-height-mm", "40", "--export", "ros", "-q"]
    assert run_cli(args).exit_code == 0
    calib = read_artefact(out, "calibration")
    launch = (tmp_path / "calib.launch.py").read_text()
    x, y, z = calib["base_T_cam"]["translation_m"]
    assert f'"--x", "{x!r}"' in launch and '"--frame-id", "base_link"' in launch
    compile(launch, "calib.launch.py", "exec")  # valid Python for ros2 launch
    # provenance.parameters is a config that re-runs the stage to the same bytes
    config = tmp_path / "solve.yaml"
    config.write_text(yaml.safe_dump(calib["provenance"]["parameters"]))
    again = tmp_path / "again" / "calib.yaml"
    again.parent.mkdir()
    assert run_cli(["solve", str(poses), "-o", str(again), "--config", str(config), "-q"]).exit_code == 0
    assert again.read_bytes() == out.read_bytes()
    bad = tmp_path / "bad.yaml"
    bad.write_text("no-such-option: 1\n")
    result = run_cli(["solve", str(poses), "-o", str(again), "--config", str(bad)])
    assert result.exit_code == 2 and "unknown option 'no-such-option'" in result.stderr


def test_default_refinement_estimates_the_robot_noise_and_says_nothing_of_a_height(tmp_path):
    """Robot 1 mm / 0.1 deg, 5x worse than the default prior: the calibration reports the estimate."""
    noisy = {"corner_noise_px": 0.3, "robot_noise_mm": 1.0, "robot_noise_deg": 0.1}
    poses, _ = _simulate_poseset(tmp_path, "eye_in_hand", "arm6", errors=noisy, robot={"n_poses": 12})
    out = tmp_path / "calib.yaml"
    result = run_cli(["solve", str(poses), "-o", str(out)])
    assert result.exit_code == 0, result.stderr
    calib = read_artefact(out, "calibration")  # schema-valid with the noise block
    noise = calib["uncertainty"]["noise"]
    assert noise["robot_sigma_mm"]["given"] == pytest.approx(0.2)
    assert 0.5 < noise["robot_sigma_mm"]["estimate"] < 2.0 and noise["robot_sigma_mm"]["from_data"]
    assert 0.2 < noise["corner_sigma_px.cam0"]["estimate"] < 0.4
    assert "noise from the residuals: corners cam0 0." in result.stderr
    assert "mm (given 0.2)" in result.stderr
    assert "fixed by" not in result.stderr and "fixed by" not in out.read_text()
    assert "vertical_correction" not in calib
    fixed = tmp_path / "fixed.yaml"
    assert run_cli(["solve", str(poses), "-o", str(fixed), "--fixed-noise", "-q"]).exit_code == 0
    assert "noise" not in read_artefact(fixed, "calibration")["uncertainty"]


def _bench_table(path, n: int) -> None:
    """The CSV table of bench/bench_large.py (its own generator): noise-free, eye-in-hand, Y rotvec [3.1, 0, 0.1]."""
    import importlib.util
    import subprocess
    import sys
    from pathlib import Path

    # by file, not `import bench.bench_large`: tests that put bench/ on sys.path make `bench` bench/bench.py
    source = Path(__file__).resolve().parents[2] / "bench" / "bench_large.py"
    spec = importlib.util.spec_from_file_location("handeye_bench_large", source)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    subprocess.run([sys.executable, "-c", module.TABLE, str(n), str(path)], check=True)


def test_the_bench_chain_is_read_as_given_not_both_inverted(tmp_path):
    # issue 12: "both inverted" was reported on a 12-pose eye-in-hand table of this chain (the board's
    # z turned down, half the targets behind the camera: cheirality undecided). Not reproduced on this
    # tree (the bench's table at 10 to 1,000 poses, 300 seeds at 12 poses, noise-free and noisy); held here.
    for n in (12, 40):
        table, out = tmp_path / f"pairs{n}.csv", tmp_path / f"calib{n}.yaml"
        _bench_table(table, n)
        for stage in (["solve"], ["filter"]):
            result = run_cli([*stage, str(table), "-o", str(out), "--configuration", "eye_in_hand", "-q"])
            assert result.exit_code == 0, result.stderr
            assert "inverted" not in result.stderr
        calib = read_artefact(tmp_path / f"calib{n}.yaml", "poseset")  # the filter's output, last written
        assert len(calib["frames"]) == n


def test_a_csv_table_reads_at_once_as_row_by_row_and_a_bad_line_is_named(tmp_path):
    from handeye_cli.io.posepairs import _csv_poses_fast, raw_from_csv

    table = tmp_path / "pairs.csv"
    _bench_table(table, 30)
    data = table.read_bytes()
    fast = raw_from_csv(data, "pairs.csv")  # numpy in one call
    rows = [line.split(",") for line in data.decode().splitlines()[1:]]
    slow = _csv_poses_fast(rows, len(rows[0]), True)  # the csv module's rows
    np.testing.assert_array_equal(fast.robot, slow[0])
    np.testing.assert_array_equal(fast.camera, slow[1])
    assert fast.stamps_s == slow[2]
    lines = data.decode().splitlines()
    lines[7] = lines[7].replace(",", ",x", 1)
    table.write_text("\n".join(lines) + "\n")
    result = run_cli(["solve", str(table), "-o", str(tmp_path / "c.yaml"), "--configuration", "eye_in_hand"])
    assert result.exit_code == 2 and "pairs.csv: line 8: not a number" in result.stderr, result.stderr


def test_a_large_table_solves_with_the_sampled_check_and_refinement(tmp_path):
    from handeye_cli.core.filter.conventions import SAMPLE_FRAMES
    from handeye_cli.core.solve.refine import SANDWICH_MIN_POSES, SUBSAMPLE_POSES

    n = max(SAMPLE_FRAMES, SANDWICH_MIN_POSES, SUBSAMPLE_POSES) + 500
    table, out = tmp_path / "pairs.csv", tmp_path / "calib.yaml"
    _bench_table(table, n)
    result = run_cli(["solve", str(table), "-o", str(out), "--configuration", "eye_in_hand", "-q"])
    assert result.exit_code == 0, result.stderr
    calib = read_artefact(out, "calibration")
    ref = calib["diagnostics"]["refinement"]
    assert ref["start"] == f"{SUBSAMPLE_POSES} evenly spaced poses, then {n}"
    assert ref["covariance_check"] == "sandwich" and ref["status"] == 1
    X = pose_from_dict(calib["flange_T_cam"], "X")
    X_true = se3.make_T(se3.matrix_from_rotvec([0.1, -0.2, 1.5]), [0.04, -0.06, 0.09])
    assert np.degrees(se3.rotation_distance(X[:3, :3], X_true[:3, :3])) < 1e-9  # noise-free: exact
    assert 1e3 * se3.translation_distance(X, X_true) < 1e-9
    # past PER_POSE_MAX poses the calibration lists the worst poses and summarises every one
    from handeye_cli.stages.solve import PER_POSE_MAX, WORST_POSES

    assert n > PER_POSE_MAX and calib["per_pose"]["n_poses"] == n
    assert (
        len(calib["residuals"])
        == len(calib["robot_corrections"])
        == calib["per_pose"]["listed"]
        == WORST_POSES
    )
    assert out.stat().st_size < 100_000  # not a million scalars


def _noisy_table(path, n: int, outliers: list[int], rng) -> None:
    """A CSV pose-pair table with 0.1 mm / 0.01 deg camera noise and a 5 mm error on the ``outliers``."""
    from handeye_cli.io.posepairs import CSV_QUAT_COLUMNS

    X = se3.make_T(se3.matrix_from_rotvec([0.1, -0.2, 1.5]), [0.04, -0.06, 0.09])
    Y = se3.make_T(se3.matrix_from_rotvec([3.1, 0.0, 0.1]), [0.45, -0.14, 0.0])
    P = se3.make_T(se3.matrix_from_rotvec(rng.normal(0, 0.5, (n, 3))), rng.uniform(-0.5, 0.5, (n, 3)))
    C = se3.invert_T(X) @ se3.invert_T(P) @ Y
    C[:, :3, :3] = se3.matrix_from_rotvec(rng.normal(0, np.radians(0.01), (n, 3))) @ C[:, :3, :3]
    C[:, :3, 3] += rng.normal(0, 1e-4, (n, 3))
    C[outliers, :3, 3] += 5e-3 * np.array([1.0, 0.0, 0.0])
    rows = np.column_stack(
        [0.1 * np.arange(n), P[:, :3, 3], se3.quat_xyzw_from_matrix(P[:, :3, :3]), C[:, :3, 3],
         se3.quat_xyzw_from_matrix(C[:, :3, :3])]
    )  # fmt: skip
    np.savetxt(path, rows, delimiter=",", fmt="%.17g", header=",".join(CSV_QUAT_COLUMNS), comments="")


def test_a_set_past_the_per_pose_limit_lists_its_worst_poses_and_summarises_all(tmp_path):
    from handeye_cli.stages.solve import PER_POSE_MAX, WORST_POSES

    n, outliers = PER_POSE_MAX + 200, [5, 400, 777, 1100]
    table, out, small = tmp_path / "pairs.csv", tmp_path / "calib.yaml", tmp_path / "small.yaml"
    _noisy_table(table, n, outliers, np.random.default_rng(3))
    result = run_cli(["solve", str(table), "-o", str(out), "--configuration", "eye_in_hand", "-q"])
    assert result.exit_code == 0, result.stderr
    calib = read_artefact(out, "calibration")
    per_pose, listed = calib["per_pose"], calib["residuals"]
    assert per_pose["n_poses"] == n and per_pose["listed"] == len(listed) == WORST_POSES
    assert per_pose["limit"] == PER_POSE_MAX
    indices = [r["index"] for r in listed]
    assert indices == sorted(indices) and set(outliers) <= set(indices)  # the planted outliers are listed
    assert [c["index"] for c in calib["robot_corrections"]] == indices
    assert set(outliers) <= set(calib["diagnostics"]["refinement"]["dropped_poses"])
    # the statistics are over every pose: the largest residual is a listed one, the median far below it
    assert per_pose["loop_trans_mm"]["max"] == max(r["trans_mm"] for r in listed)
    assert per_pose["loop_trans_mm"]["median"] < 0.5 < 4.0 < per_pose["loop_trans_mm"]["max"]
    # up to the limit every pose is listed, as before, and there is no summary
    lines = table.read_text().splitlines()
    (tmp_path / "few.csv").write_text("\n".join(lines[: PER_POSE_MAX + 1]) + "\n")
    result = run_cli(
        ["solve", str(tmp_path / "few.csv"), "-o", str(small), "--configuration", "eye_in_hand", "-q"]
    )
    assert result.exit_code == 0, result.stderr
    few = read_artefact(small, "calibration")
    assert "per_pose" not in few and len(few["residuals"]) == len(few["robot_corrections"]) == PER_POSE_MAX
    assert [r["index"] for r in few["residuals"]] == list(range(PER_POSE_MAX))
