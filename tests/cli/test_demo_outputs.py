"""Behaviour unchanged: every output of the demo pipeline on sample_data/ equals tests/golden/demo/.

The golden files are the demo's outputs when they were last meant to change (`make demo-golden`,
then review the diff). Compared by value (tests/compare.py): floats of an iterative solve may differ
in their last digits across CPUs, so the tolerance here is that of a converged least-squares
solution, far below any calibration's uncertainty; strings and integers exactly.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml

from tests.cli.conftest import run_cli
from tests.compare import assert_same_file, assert_same_values
from tests.golden.regenerate import GOLDEN, ROOT, run_demo, text_outputs

RTOL, ATOL = 1e-6, 1e-9
#: Counts of an iterative solve's steps: a last-digit difference on another CPU may take one more step
#: to the same answer (which is compared), so these are not held equal.
STEP_COUNTS = frozenset({"iterations", "nfev"})


def _without_step_counts(doc):
    if isinstance(doc, dict):
        return {k: _without_step_counts(v) for k, v in doc.items() if k not in STEP_COUNTS}
    if isinstance(doc, list):
        return [_without_step_counts(v) for v in doc]
    return doc


def _assert_same(name: str, golden: bytes, produced: bytes) -> None:
    if name.endswith(".yaml"):
        a, b = (_without_step_counts(yaml.safe_load(x)) for x in (golden, produced))
        assert_same_values(a, b, name, RTOL, ATOL)
    else:
        assert_same_file(name, golden, produced, RTOL, ATOL)


def _golden() -> dict[str, bytes]:
    return text_outputs(GOLDEN)


@pytest.mark.slow  # the whole demo: detect, filter, solve, evaluate --solvers all, grasp, intrinsics
def test_the_demo_gives_the_golden_outputs(tmp_path):
    out = tmp_path / "out"
    run_demo(out)
    produced, golden = text_outputs(out), _golden()
    assert sorted(produced) == sorted(golden), "the demo writes other files than tests/golden/demo/"
    for name in golden:
        _assert_same(name, golden[name], produced[name])
    plots = sorted(out.rglob("*.png"))
    assert plots, "the demo wrote no plots"
    for png in plots:
        img = cv2.imread(str(png))
        assert img is not None and img.size > 0 and np.ptp(img) > 0, png


def test_the_golden_outputs_are_the_demo_pipeline_for_both_sessions():
    golden = _golden()
    for session in ("e2h_parallel4", "eih_arm6_stereo"):
        for artefact in ("detections", "poses", "calibration", "report", "targets"):
            assert f"{session}/{artefact}.yaml" in golden, (session, artefact)
    assert not any(b"/tmp" in data for data in golden.values()), "a golden output records a temporary path"


# The stages after detect, each from the golden output of the stage before it (scripts/demo.sh's
# commands; the commands recorded in provenance name files by their base names).
SAMPLE = ROOT / "sample_data"
STAGES = {
    "e2h_parallel4": [
        ("poses.yaml", ["filter", "detections.yaml", "-o", "poses.yaml"]),
        ("calibration.yaml", ["solve", "poses.yaml", "-o", "calibration.yaml", "--export", "ros"]),
        ("targets.yaml", ["grasp", "calibration.yaml", "{sample}/e2h_parallel4/session.objects.yaml",
                          "-o", "targets.yaml", "--workspace", "poses.yaml"]),
    ],
    "eih_arm6_stereo": [
        ("poses.yaml", ["filter", "detections.yaml", "-o", "poses.yaml"]),
        ("calibration.yaml", ["solve", "poses.yaml", "-o", "calibration.yaml", "--export", "ros"]),
        ("targets.yaml", ["grasp", "calibration.yaml", "{sample}/eih_arm6_stereo/session/objects.yaml",
                          "-o", "targets.yaml", "--workspace-box-mm", "200,800,-500,500,-50,700"]),
    ],
}  # fmt: skip


@pytest.mark.parametrize("session", sorted(STAGES))
def test_each_stage_from_the_golden_input_gives_the_golden_output(tmp_path, monkeypatch, session):
    golden = GOLDEN / session
    monkeypatch.chdir(tmp_path)
    for output, args in STAGES[session]:
        for name in ("detections.yaml", "poses.yaml", "calibration.yaml"):  # the inputs as the demo had them
            shutil.copy(golden / name, tmp_path / name)
        (tmp_path / output).unlink(missing_ok=True)
        result = run_cli([a.format(sample=SAMPLE) for a in args])
        assert result.exit_code == 0, result.stderr
        _assert_same(f"{session}/{output}", (golden / output).read_bytes(), Path(output).read_bytes())
        if output == "calibration.yaml":
            launch = "calibration.launch.py"
            _assert_same(f"{session}/{launch}", (golden / launch).read_bytes(), Path(launch).read_bytes())
