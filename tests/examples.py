"""One valid document of every artefact kind, for codec and schema tests.

Kinds whose stage exists are produced by that stage (the simulator); the
others are written out here by hand, as their stage's first version of the
schema expects them.
"""

from __future__ import annotations

import numpy as np

from handeye_cli.core import se3
from handeye_cli.model import KINDS, pose_to_dict, schema_id
from handeye_cli.stages import simulate as stage
from tests.scenarios import scenario_doc

PROVENANCE = {
    "tool": "handeye 0.1.0",
    "command": "handeye test",
    "parameters": {"seed": 0},
    "inputs": {"scenario.yaml": "sha256:" + "0" * 64},
}


def _pose(seed: int) -> dict:
    rng = np.random.default_rng(seed)
    return pose_to_dict(se3.make_T(se3.random_rotation(rng), rng.normal(size=3)))


def example_documents() -> dict[str, dict]:
    """kind -> a valid document of that kind (every kind in ``model.KINDS``)."""
    scen = scenario_doc("eye_to_hand", "parallel4", objects={"count": 2, "z_m": -0.85})
    sess = stage.run(scen, source="scenario.yaml", seed=0)
    docs = {
        "scenario": scen,  # written by people: no provenance
        "recording": stage.recording_doc(sess, PROVENANCE, channels=False),
        "ground_truth": stage.ground_truth_doc(sess, PROVENANCE),
        "detections": stage.detections_doc(sess, PROVENANCE),
        "poseset": stage.poseset_doc(sess, PROVENANCE),
        "objects": stage.objects_doc(sess, PROVENANCE),
        "calibration": {
            "schema": schema_id("calibration"),
            "configuration": "eye_to_hand",
            "solver": "kronecker",
            "dof": 4,
            "base_T_cam": _pose(1),
            "flange_T_target": _pose(2),
            "residuals": [{"index": 0, "rot_deg": 0.01, "trans_mm": 0.2}],
            "uncertainty": {"rot_sigma_deg": [0.01, 0.01, 0.02], "trans_sigma_mm": [0.1, 0.1, 0.5]},
            "provenance": PROVENANCE,
        },
        "report": {
            "schema": schema_id("report"),
            "calibration": "calib.yaml",
            "metrics": {"loop_rot_deg_rms": 0.02, "loop_trans_mm_rms": 0.31, "reproj_rms_px": 0.28},
            "provenance": PROVENANCE,
        },
        "grasp_targets": {
            "schema": schema_id("grasp_targets"),
            "dof": 4,
            "targets": [
                {
                    "object_id": "obj00",
                    "status": "ok",
                    "base_T_grasp": _pose(3),
                    "x_m": 0.1,
                    "y_m": -0.05,
                    "z_m": -0.85,
                    "yaw_deg": 12.5,
                },
                {"object_id": "obj01", "status": "flagged", "reason": "outside the workspace cylinder"},
            ],
            "provenance": PROVENANCE,
        },
        "plan": {
            "schema": schema_id("plan"),
            "configuration": "eye_to_hand",
            "robot": {"type": "parallel4", "dof": 4, "flange_z": "down"},
            "poses": [
                {
                    "index": 0,
                    "base_T_flange": _pose(4),
                    "x_mm": 10.0,
                    "y_mm": -5.0,
                    "z_mm": -800.0,
                    "yaw_deg": 30.0,
                }
            ],
            "provenance": PROVENANCE,
        },
    }
    assert set(docs) == set(KINDS), "every artefact kind needs an example"
    return docs
