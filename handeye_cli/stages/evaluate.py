"""`handeye evaluate`: calibration and pose set in, report document, tables and Markdown out.

No files are touched here. Every figure comes from :mod:`handeye_cli.core.evaluate`
applied to the reported poses (never to corrected ones): the loop residual
per pose, the reprojection RMS of the board corners through the calibrated
chain, the repeat positioning error of the board centre and, with a known
answer, the errors of X and Y (:mod:`handeye_cli.stages.evaluate_measure`).
Cross-validation and the error-against-poses curve refit on subsets of the
poses (:mod:`handeye_cli.stages.evaluate_cv`: linearised from the full
solution by default, or re-solved); the solver comparison re-solves through
:func:`handeye_cli.stages.solve.run` with the calibration's own options (read
back from its provenance) and the pose set's constraints. Timings are
returned beside the report, never in it, so a re-run gives the same bytes;
the text for people is :mod:`handeye_cli.stages.evaluate_report`.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

import numpy as np

from handeye_cli.core import evaluate as ev
from handeye_cli.core.solve import SOLVERS
from handeye_cli.errors import HandeyeError, InputError
from handeye_cli.io.views import Calibration, PoseSet
from handeye_cli.model import Configuration, schema_id
from handeye_cli.stages import evaluate_cv as cvs
from handeye_cli.stages import solve as solve_stage
from handeye_cli.stages.evaluate_crlb import crlb_section
from handeye_cli.stages.evaluate_measure import PoseData, measure, pose_data, rms, summary_figures


@dataclass(frozen=True, kw_only=True)
class EvaluateOptions:
    """What the user asked for.

    Attributes
    ----------
    cv : str
        ``auto`` (leave-one-out when the refits are linearised, else at most 10 re-solved folds),
        ``loo``, ``kfold:K`` or ``none``.
    solvers : tuple of str
        Solvers to compare (each of :data:`handeye_cli.core.solve.SOLVERS`); empty: no comparison.
    seed : int
        Seed of the fold split and of the pose order of the error-against-poses curve.
    curve : bool
        Solve on growing numbers of poses for the error-against-poses curve.
    refit : str
        How the folds and the curve's subsets are solved (:data:`handeye_cli.stages.evaluate_cv.REFITS`):
        ``linearised`` from the full solution, or ``exact`` (re-solved from scratch).
    crlb : bool
        Add the Cramer-Rao bound of the set's geometry (``crlb``, :mod:`handeye_cli.stages.evaluate_crlb`).
    """

    cv: str = "auto"
    solvers: tuple[str, ...] = ()
    seed: int = 0
    curve: bool = True
    refit: str = "linearised"
    crlb: bool = False


@dataclass(frozen=True, kw_only=True, eq=False)
class Scene:
    """What the 3D plot shows, in the base frame, metres."""

    base_T_flange: np.ndarray  # (N, 4, 4) reported flange poses
    base_T_cam: np.ndarray  # (N, 4, 4) eye-in-hand (camera moves) or (1, 4, 4) eye-to-hand
    base_T_target: np.ndarray  # (1, 4, 4) eye-in-hand (board fixed) or (N, 4, 4) eye-to-hand
    board_outline_m: np.ndarray  # (4, 3) plate corners in the target frame


@dataclass(frozen=True, kw_only=True, eq=False)
class Evaluation:
    """Result of :func:`run`: the report document plus what stays out of it."""

    report: dict  # the report artefact (schemas/report.v1.json), no timings
    timings_s: tuple[float | None, ...]  # wall time of each comparison row, s (None: refused)
    scene: Scene


def parse_solvers(text: str) -> tuple[str, ...]:
    """``kronecker,tsai``, ``all`` or ``none`` (the ``--solvers`` option) as solver names.

    Raises
    ------
    InputError
        Naming an unknown solver and the known ones.
    """
    words = [w.strip().lower() for w in text.split(",") if w.strip()]
    if words in ([], ["none"]):
        return ()
    if words == ["all"]:
        return SOLVERS
    unknown = [w for w in words if w not in SOLVERS]
    if unknown:
        raise InputError(f"--solvers: unknown solver {unknown[0]!r} (known: all, none, {', '.join(SOLVERS)})")
    return tuple(dict.fromkeys(words))


def solve_options(calibration: Calibration) -> solve_stage.SolveOptions:
    """The options the calibration was solved with, from its provenance (a re-run of `solve`).

    ``provenance.parameters`` of `handeye solve` holds every option by its
    name; the heights come back in metres. Without them (a calibration from
    elsewhere) the ``solver`` field decides: ``kronecker+refine`` refines;
    a solver this tool does not have is replaced by ``kronecker``.
    """
    params = calibration.raw["provenance"].get("parameters") or {}
    solver, _, suffix = calibration.solver.partition("+")
    kw: dict = {}
    for f in dataclasses.fields(solve_stage.SolveOptions):
        key = f.name.replace("_", "-")
        if key in params and f.name != "constraints":
            kw[f.name] = params[key]
    if kw.get("solver") not in SOLVERS:
        kw["solver"] = solver if solver in SOLVERS else "kronecker"
    if kw.get("refine") is None:
        kw["refine"] = suffix == "refine"
    constraints = {}
    for key, option in solve_stage.CONSTRAINT_OPTIONS.items():
        value = params.get(option.lstrip("-"))
        if value is not None:
            constraints[key] = value / 1e3 if key.endswith("_m") else value
    kw["constraints"] = constraints or None
    return solve_stage.SolveOptions(**kw)


def _comparison(
    poses: PoseSet, data: PoseData, base: solve_stage.SolveOptions, solvers: tuple[str, ...]
) -> tuple[list[dict], list[float | None]]:
    """Each solver, with and without refinement (and vertical correction on 4-DOF), on all poses."""
    merged, _ = solve_stage.merged_constraints(poses.raw, base.constraints)
    bare = poses.without("constraints")
    rows: list[dict] = []
    timings: list[float | None] = []
    everything = np.arange(len(data.arrays.indices))
    for solver in solvers:
        # only kronecker has the vertical correction; the others refuse 4-DOF data either way
        vertical = [True, False] if data.dof == 4 and merged and solver == "kronecker" else [None]
        for vc in vertical:
            for refine in (False, True):
                opts = dataclasses.replace(
                    base, solver=solver, refine=refine, constraints=None if vc is False else base.constraints
                )
                row: dict = {"solver": solver, "refine": refine}
                if vc is not None:
                    row["vertical_correction"] = vc
                start = time.perf_counter()
                try:
                    X, Y, calib = cvs.solve_subset(bare if vc is False else poses, everything, opts)
                except HandeyeError as err:
                    rows.append({**row, "status": "refused", "message": str(err)})
                    timings.append(None)
                    break  # the refinement starts from the linear solve that was refused
                timings.append(time.perf_counter() - start)
                row["status"] = "ok"
                row.update(summary_figures(measure(X, Y, data)))
                ortho = calib.raw["diagnostics"].get("raw_orthogonality")
                if ortho is not None:
                    row["raw_orthogonality"] = ortho
                rows.append(row)
    return rows, timings


def _scene(X: np.ndarray, Y: np.ndarray, data: PoseData) -> Scene:
    P = data.arrays.base_T_flange
    if data.arrays.configuration is Configuration.eye_in_hand:
        cams, targets = P @ X, Y[None]
    else:
        cams, targets = X[None], P @ Y
    return Scene(
        base_T_flange=P, base_T_cam=cams, base_T_target=targets, board_outline_m=data.board_outline_m
    )


def _unknowns(cal: Calibration, poses: PoseSet) -> tuple[np.ndarray, np.ndarray]:
    """X and Y of the calibration, after checking it is for the pose set's configuration."""
    cfg = cal.configuration
    if poses.configuration is not cfg:
        raise InputError(
            f"{cal.source}: a calibration for {cfg.value}, but {poses.source} is {poses.configuration.value}"
        )
    X, Y = cal.unknowns()
    return np.array(X), np.array(Y)


def _metrics(calibration: Calibration, data: PoseData, m: dict) -> dict:
    """The headline figures of the report."""
    metrics: dict = {
        "configuration": data.arrays.configuration.value,
        "dof": data.dof,
        "solver": calibration.solver,
        "n_poses": len(data.arrays.indices),
        "loop_rot_rms_deg": rms(m["loop_rot_deg"]),
        "loop_rot_max_deg": float(m["loop_rot_deg"].max()),
        "loop_trans_rms_mm": rms(m["loop_trans_mm"]),
        "loop_trans_max_mm": float(m["loop_trans_mm"].max()),
    }
    for key in ("reproj_rms_px", "reproj_max_px", "reproj_rms_px_by_camera", "n_corners"):
        if key in m:
            metrics[key] = m[key]
    rp = m["repeat"]
    metrics["repeat_positioning"] = {
        "point": data.board_point_name,
        "point_in_target_m": [float(v) for v in data.board_point_m],
        "frame": rp.frame,
        "rms_mm": rp.rms_mm,
        "max_mm": rp.max_mm,
    }
    ortho = (calibration.raw.get("diagnostics") or {}).get("raw_orthogonality")
    if ortho is not None:
        metrics["raw_orthogonality"] = ortho
    if "truth" in m and data.truth is not None:  # measure() gives a truth only with data.truth
        metrics["error_vs_truth"] = {"source": data.truth["source"], **m["truth"]}
    return metrics


def _per_pose(poses: PoseSet, data: PoseData, m: dict, held: dict[int, dict]) -> list[dict]:
    """One row per pose, with the frame's source (image file, or topic and stamp) when the set has it."""
    sources = {f["index"]: f["source"] for f in poses.raw["frames"] if "source" in f}
    rows = []
    for i, index in enumerate(data.arrays.indices):
        row: dict[str, object] = {"index": index}
        if index in sources:
            row["source"] = sources[index]
        row.update({"rot_deg": float(m["loop_rot_deg"][i]), "trans_mm": float(m["loop_trans_mm"][i])})
        if m.get("reproj_px") and m["reproj_px"][i] is not None:
            row["reproj_rms_px"] = m["reproj_px"][i]
        row["repeat_mm"] = float(m["repeat"].deviation_mm[i])
        row.update(held.get(index, {}))
        rows.append(row)
    return rows


def run(
    calibration: Calibration,
    poses: PoseSet,
    *,
    options: EvaluateOptions,
    provenance: dict,
    ground_truth: dict | None = None,
    ground_truth_name: str | None = None,
    plots: tuple[str, ...] = (),
) -> Evaluation:
    """Evaluate a calibration on a pose set.

    Parameters
    ----------
    calibration, poses : Calibration, PoseSet
        The views of the inputs (the pose set as :func:`handeye_cli.io.posepairs.read_poses` gives it);
        their sources name them in the report and the messages.
    options : EvaluateOptions
        Cross-validation, solvers to compare, seed.
    provenance : dict
        The report's provenance.
    ground_truth : dict, optional
        A ``ground_truth`` artefact; else the pose set's ``reference``, if any.
    ground_truth_name : str, optional
        The ground truth's name for the report.
    plots : tuple of str
        File names of the plots written beside the report, listed in it.

    Returns
    -------
    Evaluation

    Raises
    ------
    InputError
        When the calibration and the pose set (or the ground truth) disagree
        on the configuration, or a ``--cv`` or point id is invalid.
    """
    source = poses.source
    X, Y = _unknowns(calibration, poses)
    data = pose_data(poses, calibration, ground_truth)
    resolve = solve_options(calibration)
    m = measure(X, Y, data)
    cv_scheme, _ = ev.parse_cv(options.cv)
    if options.refit not in cvs.REFITS:
        raise InputError(f"--refit {options.refit!r}: expected one of {', '.join(cvs.REFITS)}")
    refit = None
    if cv_scheme != "none" or options.curve:
        refit = cvs.refitter(poses.raw, data, calibration.raw, X, Y, resolve, options.refit, source)
    cv: dict = {}
    held: dict[int, dict] = {}
    if cv_scheme != "none" and refit is not None:  # refit is made whenever cross-validation runs
        cv, held = cvs.cross_validation(data, X, refit, resolve, options.cv, options.seed)
    per_pose = _per_pose(poses, data, m, held)
    rows, timings = _comparison(poses, data, resolve, options.solvers)

    report: dict = {
        "schema": schema_id("report"),
        "calibration": calibration.source,
        "poses": source,
        **({"ground_truth": ground_truth_name} if ground_truth_name is not None else {}),
        "metrics": _metrics(calibration, data, m),
        "per_pose": per_pose,
    }
    if cv:
        report["cross_validation"] = cv
    if options.curve and refit is not None:  # refit is made whenever the curve is asked for
        report["convergence"] = cvs.convergence(data, refit, resolve, options.seed)
    if options.crlb:
        report["crlb"] = crlb_section(poses.raw, data, calibration.raw, resolve, X, Y)
    if rows:
        report["comparison"] = rows
    if plots:
        report["plots"] = list(plots)
    report["provenance"] = provenance
    return Evaluation(report=report, timings_s=tuple(timings), scene=_scene(X, Y, data))
