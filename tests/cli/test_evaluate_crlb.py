"""`evaluate --crlb` (the Cramer-Rao bound next to the reported sigma), fast pose-pair refits, frame sources."""

from __future__ import annotations

import numpy as np
import pytest

from handeye_cli.core.solve.crlb import cramer_rao_bound
from handeye_cli.io.artefact import make_provenance
from handeye_cli.io.schema import validate
from handeye_cli.io.views import Calibration, Detections, PoseSet
from handeye_cli.model import pose_from_dict, pose_to_dict
from handeye_cli.stages import evaluate as ev_stage
from handeye_cli.stages import evaluate_report
from handeye_cli.stages import filter as filter_stage
from handeye_cli.stages import solve as solve_stage
from tests.core.test_influence import CAM_DEG, CAM_MM, EIH, ROBOT_DEG, ROBOT_MM, _scene

_PROVENANCE = make_provenance(["handeye", "evaluate"], {}, {})


def _poseset(P, C, sources=None) -> dict:
    frames = []
    for i, (p, c) in enumerate(zip(P, C, strict=True)):
        f = {"index": i, "base_T_flange": pose_to_dict(p), "observations": [{"camera_id": "cam0"}]}
        f["observations"][0]["cam_T_target"] = pose_to_dict(c)
        if sources is not None:
            f["source"] = sources[i]
        frames.append(f)
    return {"schema": "handeye/poseset/1", "configuration": EIH.value, "dof": 6, "frames": frames}


def _solve(doc: dict, **options) -> dict:
    view = PoseSet.from_doc(doc, "poses.yaml")
    calib = solve_stage.run(view, options=solve_stage.SolveOptions(**options), provenance={}).to_dict()
    calib["provenance"] = {"parameters": {k.replace("_", "-"): v for k, v in options.items()}}
    return calib


def _evaluate(calib: dict, doc: dict, **options) -> dict:
    opts = ev_stage.EvaluateOptions(**options)
    views = Calibration.from_doc(calib, "calib.yaml"), PoseSet.from_doc(doc, "poses.yaml")
    return ev_stage.run(*views, options=opts, provenance={}).report


def _pairs(seed: int, n: int):
    X, Y, P, C = _scene(np.random.default_rng(seed), EIH, n, noise=1.0)
    return _poseset(P, C), P, C


FIXED_NOISE = {
    "refine": True,
    "estimate_noise": False,
    "cam_sigma_deg": CAM_DEG,
    "cam_sigma_mm": CAM_MM,
    "robot_sigma_deg": ROBOT_DEG,
    "robot_sigma_mm": ROBOT_MM,
}


def test_the_bound_is_cramer_rao_bound_of_the_set_at_the_calibration_and_its_noise():
    doc, P, C = _pairs(11, 15)
    calib = _solve(doc, refine=True)  # the noise estimated from the residuals (variance components)
    report = _evaluate(calib, doc, cv="none", curve=False, crlb=True)
    # the documented key: schemas/report.v1.json
    validate({**report, "provenance": _PROVENANCE}, source="report.yaml", kind="report")
    section = report["crlb"]
    summary = calib["diagnostics"]["refinement"]
    X = np.array(pose_from_dict(calib["flange_T_cam"], "X"))
    Y = np.array(pose_from_dict(calib["base_T_target"], "Y"))
    # the camera noise as the default refinement models it: per-axis sigmas in the camera frame
    assert summary["cam_model"] == "camera_axes"
    noise = {k: v["estimate"] for k, v in calib["uncertainty"]["noise"].items() if isinstance(v, dict)}
    tilt, roll = np.radians([noise["cam_tilt_sigma_deg"], noise["cam_roll_sigma_deg"]])
    lateral, depth = 1e-3 * np.array([noise["cam_lateral_sigma_mm"], noise["cam_depth_sigma_mm"]])
    cam_cov = np.zeros((len(C), 6, 6))
    for i, R in enumerate(C[:, :3, :3]):  # R^T S R per block: the right perturbation of cam_T_target
        cam_cov[i, :3, :3] = R.T @ np.diag([tilt, tilt, roll]) ** 2 @ R
        cam_cov[i, 3:, 3:] = R.T @ np.diag([lateral, lateral, depth]) ** 2 @ R
    bound = cramer_rao_bound(
        P, C, EIH, X, Y,
        robot_sigma_deg=summary["robot_sigma_deg"], robot_sigma_mm=summary["robot_sigma_mm"],
        cam_covariances=cam_cov,
    )  # fmt: skip
    x_row, y_row = section["transforms"]
    assert x_row["name"] == "flange_T_cam" and y_row["name"] == "base_T_target"
    # evaluate passes the sigmas as per-pose covariances: the bound's finite differences agree to 2e-9
    np.testing.assert_allclose(x_row["rot_sigma_deg"], bound.sigma_X_deg, rtol=1e-7)
    np.testing.assert_allclose(x_row["trans_sigma_mm"], bound.sigma_X_mm, rtol=1e-7)
    np.testing.assert_allclose(y_row["trans_sigma_mm"], bound.sigma_Y_mm, rtol=1e-7)
    assert x_row["rot_deg"] == pytest.approx(bound.rot_X_deg, rel=1e-7)
    assert x_row["trans_mm"] == pytest.approx(bound.trans_X_mm, rel=1e-7)
    assert section["noise"]["robot_sigma_mm"] == summary["robot_sigma_mm"]
    # the reported sigma beside it, and their ratio; the refinement is the model's ML: about 1x the bound
    rep = x_row["reported"]
    sigma = next(t for t in calib["uncertainty"]["transforms"] if t["name"] == "flange_T_cam")
    assert rep["trans_mm"] == pytest.approx(float(np.linalg.norm(sigma["trans_sigma_mm"])), rel=1e-12)
    assert x_row["reported_over_bound"]["trans"] == pytest.approx(rep["trans_mm"] / x_row["trans_mm"])
    # the refinement's covariance is the same model's inverse information, scaled up by the block
    # jackknife's factor where that is above 1 (no pose is down-weighted here): the ratio is that factor
    assert not summary["downweighted_poses"] and not summary["dropped_poses"]
    factor = max(summary["jackknife_sigma_ratio"], 1.0)
    for row in section["transforms"]:
        assert row["reported_over_bound"]["rot"] == pytest.approx(factor, rel=1e-4)
        assert row["reported_over_bound"]["trans"] == pytest.approx(factor, rel=1e-4)
    text = evaluate_report.summary(report)
    assert f"Cramer-Rao bound of flange_T_cam: {x_row['rot_deg']:.4f} deg, {x_row['trans_mm']:.3f} mm" in text
    assert "without --crlb" not in text and "crlb" not in _evaluate(calib, doc, cv="none", curve=False)


def test_the_bound_shrinks_as_one_over_the_square_root_of_the_poses():
    ratios = []
    for seed in (1, 2, 3):
        small, big = _pairs(seed, 10), _pairs(seed + 100, 40)
        bounds = []
        for doc, _, _ in (small, big):
            section = _evaluate(_solve(doc, **FIXED_NOISE), doc, cv="none", curve=False, crlb=True)["crlb"]
            bounds.append([section["transforms"][0]["rot_deg"], section["transforms"][0]["trans_mm"]])
        ratios.append(np.array(bounds[0]) / np.array(bounds[1]))
    ratio = np.median(ratios, axis=0)
    # four times the poses: half the bound (sqrt(40 / 10) = 2), up to the random geometry of each draw
    # (measured medians 2.33 rot, 2.12 trans; single draws 1.92-2.56)
    assert np.all((ratio > 1.6) & (ratio < 2.5)), ratios


def test_a_refined_pose_pair_calibration_is_cross_validated_linearised_leave_one_out():
    doc, _, _ = _pairs(5, 30)
    calib = _solve(doc, refine=True)
    cv = _evaluate(calib, doc, curve=False)["cross_validation"]
    assert cv["method"] == "leave-one-out" and cv["requested"] == "auto"
    assert cv["refit"]["method"] == "linearised" and len(cv["folds"]) == 30
    exact = _evaluate(calib, doc, curve=False, cv="loo", refit="exact")["cross_validation"]
    for key in ("held_out_rot_rms_deg", "held_out_trans_rms_mm"):
        # the exact folds re-estimate the noise and the robust (huber) weights on their poses, the linearised
        # ones hold the full set's: measured 0.09 % (deg) and 0.11 % (mm) apart
        assert cv[key] == pytest.approx(exact[key], rel=0.02), key
    # a closed-form calibration is re-solved on each fold: at most 10 of them by default
    closed = _evaluate(_solve(doc, refine=False), doc, curve=False)["cross_validation"]
    assert (
        closed["method"] == "10-fold" and closed["refit"]["method"] == "exact" and len(closed["folds"]) == 10
    )


def test_each_frames_source_reaches_the_pose_set_the_calibration_and_the_report():
    _, _, P, C = _scene(np.random.default_rng(4), EIH, 8, noise=1.0)
    sources = [{"file": f"images/img_{i:03d}.png", "robot_pose": f"poses.yaml [{i}]"} for i in range(8)]
    detections = {
        "configuration": EIH.value,
        "frames": [
            {
                "index": i,
                "camera_id": "cam0",
                "status": "ok",
                "stamp_ns": i,
                "source": sources[i],
                "base_T_flange": pose_to_dict(p),
                "cam_T_target": pose_to_dict(c),
            }  # fmt: skip
            for i, (p, c) in enumerate(zip(P, C, strict=True))
        ],
    }
    view = Detections.from_doc(detections, "detections.yaml")
    kept, _ = filter_stage.frames_from_detections(view, filter_stage.FilterOptions(), tolerances={})
    assert [f["source"] for f in kept] == sources
    doc = _poseset(P, C, sources)
    doc["frames"] = [f for f in doc["frames"] if f["index"] != 3]  # a dropped pose: the indices skip
    calib = _solve(doc, refine=True)
    expected = [s for i, s in enumerate(sources) if i != 3]
    assert [r["source"] for r in calib["residuals"]] == expected
    report = _evaluate(calib, doc, cv="loo", curve=False)
    assert [p["source"] for p in report["per_pose"]] == expected
    for artefact, kind in ((doc, "poseset"), (calib, "calibration"), (report, "report")):
        validate({**artefact, "provenance": _PROVENANCE}, source=f"{kind}.yaml", kind=kind)
    assert [p["index"] for p in report["per_pose"]] == [0, 1, 2, 4, 5, 6, 7]
