"""`solve --export` and `evaluate` land all their outputs or none (issue 12: all-or-nothing outputs)."""

from __future__ import annotations

import numpy as np

from handeye_cli.core import se3
from handeye_cli.io.posepairs import CSV_QUAT_COLUMNS
from tests.cli.conftest import run_cli


def _table(path, n=12, noise=1e-4):
    """A CSV pose-pair table (eye-in-hand, metres) of a known chain, a little noise on the camera."""
    rng = np.random.default_rng(3)
    X = se3.make_T(se3.matrix_from_rotvec([0.1, -0.2, 1.5]), [0.04, -0.06, 0.09])
    Y = se3.make_T(se3.matrix_from_rotvec([0.2, 0.1, 0.3]), [0.6, -0.1, 0.3])
    P = se3.make_T(se3.matrix_from_rotvec(rng.normal(0, 0.5, (n, 3))), rng.uniform(-0.3, 0.3, (n, 3)))
    C = se3.invert_T(X) @ se3.invert_T(P) @ Y
    C[:, :3, 3] += rng.normal(0, noise, (n, 3))
    rows = [",".join(CSV_QUAT_COLUMNS)]
    for k in range(n):
        vals = [k * 1.0, *P[k, :3, 3], *se3.quat_xyzw_from_matrix(P[k, :3, :3])]
        vals += [*C[k, :3, 3], *se3.quat_xyzw_from_matrix(C[k, :3, :3])]
        rows.append(",".join(repr(float(v)) for v in vals))
    path.write_text("\n".join(rows) + "\n")
    return path


def _snapshot(folder):
    return {p.name: (p.read_bytes() if p.is_file() else "dir") for p in sorted(folder.iterdir())}


def test_solve_export_failing_leaves_no_calibration(tmp_path):
    table = _table(tmp_path / "pairs.csv")
    (tmp_path / "calib.launch.py").mkdir()  # the launch file cannot be written
    before = _snapshot(tmp_path)
    res = run_cli(["solve", str(table), "-o", str(tmp_path / "calib.yaml"), "--configuration", "eye_in_hand", "--no-refine",
                   "--export", "ros", "-q"])  # fmt: skip
    assert res.exit_code == 2, res.stderr
    assert "calib.launch.py" in res.stderr and "directory" in res.stderr
    assert _snapshot(tmp_path) == before  # no calib.yaml, nothing else touched


def test_solve_export_replaces_both_or_keeps_both(tmp_path):
    table = _table(tmp_path / "pairs.csv")
    out = tmp_path / "calib.yaml"
    res = run_cli(
        [
            "solve",
            str(table),
            "-o",
            str(out),
            "--configuration",
            "eye_in_hand",
            "--no-refine",
            "--export",
            "ros",
            "-q",
        ]
    )
    assert res.exit_code == 0, res.stderr
    assert out.is_file() and (tmp_path / "calib.launch.py").is_file()
    before = _snapshot(tmp_path)
    # a second run that fails after solving (a camera beyond --max-distance-m 0.01): both files byte-identical
    res = run_cli(["solve", str(table), "-o", str(out), "--configuration", "eye_in_hand", "--no-refine", "--export", "ros",
                   "--max-distance-m", "0.01", "-q"])  # fmt: skip
    assert res.exit_code == 2, res.stderr
    assert _snapshot(tmp_path) == before
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temporaries left


def test_evaluate_plot_failing_leaves_no_output(tmp_path):
    table = _table(tmp_path / "pairs.csv")
    calib = tmp_path / "calib.yaml"
    res = run_cli(
        ["solve", str(table), "-o", str(calib), "--configuration", "eye_in_hand", "--no-refine", "-q"]
    )
    assert res.exit_code == 0, res.stderr
    (tmp_path / "report.md").write_text("old report\n")
    (tmp_path / "report_residuals.png").mkdir()  # the second plot cannot be written
    before = _snapshot(tmp_path)
    res = run_cli(["evaluate", str(calib), str(table), "-o", str(tmp_path / "report.yaml"), "--all-plots",
                   "--cv", "none", "-q"])  # fmt: skip
    assert res.exit_code == 2, res.stderr
    assert "report_residuals.png" in res.stderr
    assert _snapshot(tmp_path) == before  # no report.yaml, no summary plot, the old Markdown unchanged
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]
