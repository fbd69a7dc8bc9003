"""`handeye evaluate --crlb`: the Cramer-Rao bound of the pose set's geometry next to the reported sigma.

The bound is :func:`handeye_cli.core.solve.crlb.cramer_rao_bound` of the
pose-pair (errors-in-variables) model at the calibration's X and Y (a
plug-in bound), with the noise the calibration ended with
(:func:`handeye_cli.stages.evaluate_cv.pair_noise`: the estimated camera and
robot sigmas, or the pose set's per-pose camera covariances). It is what no
unbiased estimator of that model can beat on these poses; the reported
1-sigma of X (the calibration's ``uncertainty``) is printed beside it, and
their ratio (docs/evaluate.md#cramer-rao-bound).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from handeye_cli.convert import UNKNOWNS
from handeye_cli.errors import HandeyeError
from handeye_cli.stages import evaluate_cv as cvs
from handeye_cli.stages.evaluate_measure import PoseData


def _norm(values) -> float:
    return float(np.sqrt(np.sum(np.square(values))))


def _reported(calibration: dict, name: str) -> dict | None:
    """The calibration's 1-sigma of ``name`` per axis and as a norm, or None (a linear solve states none)."""
    for t in (calibration.get("uncertainty") or {}).get("transforms") or []:
        if t.get("name") == name and "rot_sigma_deg" in t and "trans_sigma_mm" in t:
            return {
                "rot_sigma_deg": [float(v) for v in t["rot_sigma_deg"]],
                "trans_sigma_mm": [float(v) for v in t["trans_sigma_mm"]],
                "rot_deg": _norm(t["rot_sigma_deg"]),
                "trans_mm": _norm(t["trans_sigma_mm"]),
            }
    return None


def crlb_section(doc: dict, data: PoseData, calibration: dict, options, X, Y) -> dict:
    """The report's ``crlb`` section (schemas/report.v1.json).

    Keys: ``method``, ``noise`` (the sigmas used and where they come from),
    ``transforms`` (per unknown: the bound's per-axis 1-sigma and its norm
    ``rot_deg``/``trans_mm``, the RMS error of an efficient estimator; the
    reported 1-sigma and the ratio reported / bound when the calibration has
    one). A bound that cannot be formed (a 4-DOF set without the height's sigma,
    an unobservable direction) gives ``refused`` with the reason instead.
    """
    from handeye_cli.core.solve.crlb import cramer_rao_bound

    a = data.arrays
    noise = cvs.pair_noise(data, calibration, options, X, Y)
    noise_doc = {
        "robot_sigma_deg": noise.robot_sigma_deg,
        "robot_sigma_mm": noise.robot_sigma_mm,
        "camera": noise.camera_source,
    }
    if noise.cam_sigma_deg is not None:
        noise_doc.update({"cam_sigma_deg": noise.cam_sigma_deg, "cam_sigma_mm": noise.cam_sigma_mm})
    out: dict = {
        "method": "Cramer-Rao bound of the pose-pair model at the calibration's X and Y and the noise "
        "it ended with (core/solve/crlb.py)",
        "noise": noise_doc,
    }
    try:
        bound = cramer_rao_bound(
            a.base_T_flange,
            a.cam_T_target,
            a.configuration,
            X,
            Y,
            robot_sigma_deg=noise.robot_sigma_deg,
            robot_sigma_mm=noise.robot_sigma_mm,
            cam_covariances=np.array(noise.cam_cov),
            dof=data.dof,
            constraint=cvs.constraint_of(doc, options),
        )
    except HandeyeError as err:
        return {**out, "refused": str(err)}
    rows = []
    for k, name in enumerate(UNKNOWNS[a.configuration]):
        block = bound.covariance[6 * k : 6 * k + 6, 6 * k : 6 * k + 6]
        sd = np.sqrt(np.diag(block))
        row: dict[str, Any] = {
            "name": name,
            "rot_sigma_deg": [float(v) for v in np.degrees(sd[:3])],
            "trans_sigma_mm": [float(v) for v in 1e3 * sd[3:]],
            "rot_deg": float(np.degrees(np.sqrt(np.trace(block[:3, :3])))),
            "trans_mm": float(1e3 * np.sqrt(np.trace(block[3:, 3:]))),
        }
        reported = _reported(calibration, name)
        if reported is not None:
            row["reported"] = reported
            row["reported_over_bound"] = {
                "rot": reported["rot_deg"] / row["rot_deg"] if row["rot_deg"] > 0 else None,
                "trans": reported["trans_mm"] / row["trans_mm"] if row["trans_mm"] > 0 else None,
            }
        rows.append(row)
    out["transforms"] = rows
    return out


def crlb_lines(section: dict) -> list[str]:
    """Lines for stderr and the Markdown summary."""
    if "refused" in section:
        return [f"Cramer-Rao bound: not formed: {section['refused']}"]
    lines = []
    for row in section["transforms"]:
        line = f"Cramer-Rao bound of {row['name']}: {row['rot_deg']:.4f} deg, {row['trans_mm']:.3f} mm"
        rep = row.get("reported")
        if rep:
            ratio = row["reported_over_bound"]
            line += (
                f"; reported 1-sigma {rep['rot_deg']:.4f} deg, {rep['trans_mm']:.3f} mm "
                f"({_ratio(ratio['rot'])} / {_ratio(ratio['trans'])} the bound)"
            )
        else:
            line += "; the calibration reports no 1-sigma (a linear solve)"
        lines.append(line)
    return lines


def _ratio(value: float | None) -> str:
    return "-" if value is None else f"{value:.2f}x"
