"""`handeye evaluate`: calibration and pose set in, report document, tables and Markdown out.

No files are touched here. Every figure comes from :mod:`handeye_cli.core.evaluate`
applied to the reported poses (never to corrected ones): the loop residual
per pose, the reprojection RMS of the board corners through the calibrated
chain, the repeat positioning error of the board centre and, with a known
answer, the errors of X and Y. Cross-validation, the error-against-poses
curve and the solver comparison re-solve through :func:`handeye_cli.stages.solve.run`
with the calibration's own options (read back from its provenance) and the
pose set's constraints. Timings are returned beside the report, never in
it, so a re-run gives the same bytes.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

import numpy as np

from handeye_cli.convert import UNKNOWNS, board_from_dict, camera_from_dict
from handeye_cli.core import evaluate as ev
from handeye_cli.core import se3
from handeye_cli.core.camera import CameraModel
from handeye_cli.core.solve import SOLVERS, loop_residuals
from handeye_cli.errors import HandeyeError, InputError
from handeye_cli.model import Configuration, pose_from_dict, schema_id
from handeye_cli.stages import solve as solve_stage


@dataclass(frozen=True, kw_only=True)
class EvaluateOptions:
    """What the user asked for.

    Attributes
    ----------
    cv : str
        ``loo``, ``kfold:K`` or ``none``.
    solvers : tuple of str
        Solvers to compare (each of :data:`handeye_cli.core.solve.SOLVERS`); empty: no comparison.
    seed : int
        Seed of the fold split and of the pose order of the error-against-poses curve.
    curve : bool
        Solve on growing numbers of poses for the error-against-poses curve.
    """

    cv: str = "loo"
    solvers: tuple[str, ...] = ()
    seed: int = 0
    curve: bool = True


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


@dataclass(frozen=True, kw_only=True, eq=False)
class _Data:
    """The pose set as arrays, with what reprojection and the truth comparison need."""

    arrays: solve_stage.PoseArrays
    dof: int
    views: list[list[tuple[CameraModel, np.ndarray, np.ndarray, np.ndarray]]]  # per pose
    board_point_m: np.ndarray  # (3,) target frame
    board_point_name: str
    board_outline_m: np.ndarray  # (4, 3) target frame
    truth: dict | None  # {x_key: 4x4, y_key: 4x4 (those known), "source": str}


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


def solve_options(calibration: dict) -> solve_stage.SolveOptions:
    """The options the calibration was solved with, from its provenance (a re-run of `solve`).

    ``provenance.parameters`` of `handeye solve` holds every option by its
    name; the heights come back in metres. Without them (a calibration from
    elsewhere) the ``solver`` field decides: ``kronecker+refine`` refines;
    a solver this tool does not have is replaced by ``kronecker``.
    """
    params = calibration["provenance"].get("parameters") or {}
    solver, _, suffix = str(calibration.get("solver", "")).partition("+")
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


def _observation_views(doc: dict, calibration: dict, arrays: solve_stage.PoseArrays, source: str) -> list:
    """Per pose: (camera, cam0_T_cam, board points, corners) of every observation with corners."""
    points = doc.get("object_points_m")
    cams = calibration.get("cameras") or doc.get("cameras") or []
    if not points or not cams:
        return [[] for _ in arrays.indices]
    points = np.asarray(points, dtype=float)
    rig: dict = {}
    for k, c in enumerate(cams):
        if c["camera_id"] == "cam0":
            rig["cam0"] = (camera_from_dict(c), np.eye(4))
        elif "cam0_T_cam" in c:
            T = pose_from_dict(c["cam0_T_cam"], f"{source}: cameras[{k}].cam0_T_cam")
            rig[c["camera_id"]] = (camera_from_dict(c), T)
    frames = {f["index"]: f for f in doc["frames"]}
    views = []
    for index in arrays.indices:
        row = []
        for o in frames[index]["observations"]:
            if o["camera_id"] in rig and "corners_px" in o and "point_ids" in o:
                ids = np.asarray(o["point_ids"], dtype=int)
                if ids.size and (ids.min() < 0 or ids.max() >= len(points)):
                    raise InputError(
                        f"{source}: frames[{index}]: point id out of range of object_points_m "
                        f"({len(points)} points)"
                    )
                camera, cam0_T_cam = rig[o["camera_id"]]
                row.append((camera, cam0_T_cam, points[ids], np.asarray(o["corners_px"], dtype=float)))
        views.append(row)
    return views


def _board(doc: dict, source: str) -> tuple[np.ndarray, str, np.ndarray]:
    """Board point for the repeat positioning error, its description, and the plate outline."""
    points = np.asarray(doc.get("object_points_m") or np.zeros((0, 3)), dtype=float)
    if doc.get("board"):
        try:
            x0, y0, x1, y1 = board_from_dict(doc["board"]).plate_extent_m()
        except HandeyeError as err:
            raise InputError(f"{source}: board: {err}") from err
    elif len(points):
        (x0, y0, _), (x1, y1, _) = points.min(axis=0), points.max(axis=0)
    else:
        x0, y0, x1, y1 = 0.0, 0.0, 0.1, 0.1
    outline = np.array([[x0, y0, 0.0], [x1, y0, 0.0], [x1, y1, 0.0], [x0, y1, 0.0]])
    if len(points):
        return points.mean(axis=0), "board centre (mean of the board points)", outline
    if doc.get("board"):
        return outline.mean(axis=0), "plate centre", outline
    return np.zeros(3), "board origin", outline


def _truth(doc: dict, ground_truth: dict | None, cfg: Configuration, source: str) -> dict | None:
    """The known X and Y: the ground-truth artefact, else the pose set's ``reference``."""
    keys = UNKNOWNS[cfg]
    if ground_truth is not None:
        if Configuration(ground_truth["configuration"]) is not cfg:
            raise InputError(
                f"{source}: the ground truth is {ground_truth['configuration']}, the pose set {cfg.value}"
            )
        found, where = ground_truth, "ground truth"
        label = "ground truth"
    elif doc.get("reference"):
        found, where = doc["reference"], "reference"
        label = doc["reference"].get("source", "reference of the pose set")
    else:
        return None
    truth = {k: pose_from_dict(found[k], f"{where}.{k}") for k in keys if k in found}
    return {**truth, "source": label} if truth else None


def _data(doc: dict, calibration: dict, ground_truth: dict | None, source: str) -> _Data:
    arrays = solve_stage.pose_arrays(doc, source)
    point, name, outline = _board(doc, source)
    return _Data(
        arrays=arrays,
        dof=int(calibration["dof"]),
        views=_observation_views(doc, calibration, arrays, source),
        board_point_m=point,
        board_point_name=name,
        board_outline_m=outline,
        truth=_truth(doc, ground_truth, arrays.configuration, source),
    )


def _rms(values: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(values))))


def _measure(X: np.ndarray, Y: np.ndarray, data: _Data) -> dict:
    """Every figure of one (X, Y) on the pose set; arrays per pose plus summaries."""
    a = data.arrays
    cfg = a.configuration
    rot, trans = loop_residuals(X, Y, a.base_T_flange, a.cam_T_target, cfg)
    out: dict = {"loop_rot_deg": rot, "loop_trans_mm": trans}
    chain = ev.chain_cam_T_target(X, Y, a.base_T_flange, cfg)
    per_pose, by_camera = [], {}
    for cam0_T_target, row in zip(chain, data.views, strict=True):
        errs = []
        for camera, cam0_T_cam, pts, uv in row:
            e = ev.reprojection_errors(camera, se3.invert_T(cam0_T_cam) @ cam0_T_target, pts, uv)
            errs.append(e)
            by_camera.setdefault(camera.camera_id, []).append(e)
        per_pose.append(np.concatenate(errs) if errs else None)
    if by_camera:
        every = np.concatenate([e for e in per_pose if e is not None])
        out["reproj_px"] = [None if e is None or not e.size else _rms(e) for e in per_pose]
        out["reproj_rms_px"] = _rms(every)
        out["reproj_max_px"] = float(every.max())
        out["reproj_rms_px_by_camera"] = {k: _rms(np.concatenate(v)) for k, v in sorted(by_camera.items())}
        out["n_corners"] = int(every.size)
    out["repeat"] = ev.repeat_positioning(X, a.base_T_flange, a.cam_T_target, cfg, data.board_point_m)
    if data.truth is not None:
        out["truth"] = {
            k: ev.transform_error(T, data.truth[k], vertical_split=data.dof == 4)
            for k, T in zip(UNKNOWNS[cfg], (X, Y), strict=True)
            if k in data.truth
        }
    return out


def _summary_figures(m: dict) -> dict:
    """The summary numbers of :func:`_measure` as plain values, for rows of tables."""
    out = {
        "loop_rot_rms_deg": _rms(m["loop_rot_deg"]),
        "loop_trans_rms_mm": _rms(m["loop_trans_mm"]),
    }
    if "reproj_rms_px" in m:
        out["reproj_rms_px"] = m["reproj_rms_px"]
    out["repeat_positioning_mm"] = m["repeat"].rms_mm
    if "truth" in m:
        out["error_vs_truth"] = m["truth"]
    return out


def _solve_subset(
    doc: dict, data: _Data, positions, options: solve_stage.SolveOptions, source: str
) -> tuple[np.ndarray, np.ndarray, dict]:
    """Solve on the poses at ``positions`` (of ``data.arrays``); X, Y and the calibration document."""
    keep = {data.arrays.indices[int(i)] for i in positions}
    sub = {**doc, "frames": [f for f in doc["frames"] if f["index"] in keep]}
    calib = solve_stage.run(sub, source=source, options=options, provenance={})
    x_key, y_key = UNKNOWNS[data.arrays.configuration]
    return pose_from_dict(calib[x_key], x_key), pose_from_dict(calib[y_key], y_key), calib


def _resolved_with(options: solve_stage.SolveOptions) -> dict:
    return {"solver": options.solver, "refine": bool(options.refine)}


def _cross_validation(
    doc: dict, data: _Data, X: np.ndarray, options: solve_stage.SolveOptions, cv: str, seed: int, source: str
) -> tuple[dict, dict[int, dict]]:
    """Held-out loop residuals per pose, the poses that stand out, and the folds' spread of X."""
    scheme, k = ev.parse_cv(cv)
    a = data.arrays
    n = len(a.indices)
    folds = ev.fold_indices(n, scheme, k, np.random.default_rng(seed))
    held = {key: np.full(n, np.nan) for key in ("rot", "trans", "px", "train_rot", "train_trans")}
    fold_rows, deviations = [], []
    for f, out_of_fold in enumerate(folds):
        row: dict = {"fold": f, "held_out": [a.indices[i] for i in out_of_fold]}
        try:
            X_f, Y_f, calib_f = _solve_subset(
                doc, data, np.setdiff1d(np.arange(n), out_of_fold), options, source
            )
        except HandeyeError as err:
            fold_rows.append({**row, "refused": str(err)})
            continue
        m = _measure(X_f, Y_f, data)
        d = calib_f["diagnostics"]
        held["rot"][out_of_fold] = m["loop_rot_deg"][out_of_fold]
        held["trans"][out_of_fold] = m["loop_trans_mm"][out_of_fold]
        held["train_rot"][out_of_fold] = d["loop_rot_rms_deg"]
        held["train_trans"][out_of_fold] = d["loop_trans_rms_mm"]
        for i in out_of_fold:
            if m.get("reproj_px") and m["reproj_px"][i] is not None:
                held["px"][i] = m["reproj_px"][i]
        deviations.append(ev.transform_error(X_f, X))
        row.update({"train_rot_rms_deg": d["loop_rot_rms_deg"], "train_trans_rms_mm": d["loop_trans_rms_mm"]})
        fold_rows.append(row)
    out: dict = {
        "method": "leave-one-out" if scheme == "loo" else f"{k}-fold",
        **({"seed": seed} if scheme == "kfold" else {}),
        "resolved_with": _resolved_with(options),
    }
    per_pose: dict[int, dict] = {}
    ok = np.nonzero(~np.isnan(held["rot"]))[0]
    if len(ok):
        z = ev.held_out_z(held["rot"][ok], held["trans"][ok], held["train_rot"][ok], held["train_trans"][ok])
        out["held_out_rot_rms_deg"] = _rms(held["rot"][ok])
        out["held_out_trans_rms_mm"] = _rms(held["trans"][ok])
        rot = np.array([e["rot_deg"] for e in deviations])
        trans = np.array([e["trans_mm"] for e in deviations])
        out["fold_deviation"] = {
            "transform": UNKNOWNS[a.configuration][0],
            "rot_rms_deg": _rms(rot),
            "rot_max_deg": float(rot.max()),
            "trans_rms_mm": _rms(trans),
            "trans_max_mm": float(trans.max()),
        }
        out["outlier_z"] = ev.OUTLIER_Z
        out["flagged"] = []
        for i, zi in zip(ok, z, strict=True):
            entry = {"held_out_rot_deg": float(held["rot"][i]), "held_out_trans_mm": float(held["trans"][i])}
            if not np.isnan(held["px"][i]):
                entry["held_out_reproj_rms_px"] = float(held["px"][i])
            entry["held_out_z"] = float(zi)
            per_pose[a.indices[i]] = entry
            if zi > ev.OUTLIER_Z:
                out["flagged"].append({"index": a.indices[i], **entry})
    out["folds"] = fold_rows
    return out, per_pose


def _convergence(doc: dict, data: _Data, options: solve_stage.SolveOptions, seed: int, source: str) -> dict:
    """Errors after solving on the first n poses of a seeded random order, for growing n."""
    n = len(data.arrays.indices)
    order = np.random.default_rng(seed).permutation(n)
    rows = []
    for size in ev.subset_sizes(n):
        try:
            X, Y, _ = _solve_subset(doc, data, order[:size], options, source)
        except HandeyeError as err:
            rows.append({"n_poses": size, "refused": str(err)})
            continue
        m = _measure(X, Y, data)
        row = {"n_poses": size, "loop_rot_rms_deg": _rms(m["loop_rot_deg"])}
        row["loop_trans_rms_mm"] = _rms(m["loop_trans_mm"])
        if "truth" in m:
            row["error_vs_truth"] = m["truth"]
        rows.append(row)
    return {
        "order": f"the first n poses of a random order (seed {seed}); loop residuals over all {n} poses",
        "resolved_with": _resolved_with(options),
        "rows": rows,
    }


def _comparison(
    doc: dict, data: _Data, base: solve_stage.SolveOptions, solvers: tuple[str, ...], source: str
) -> tuple[list[dict], list[float | None]]:
    """Each solver, with and without refinement (and vertical correction on 4-DOF), on all poses."""
    merged, _ = solve_stage.merged_constraints(doc, base.constraints)
    bare = {k: v for k, v in doc.items() if k != "constraints"}
    rows, timings = [], []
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
                    X, Y, calib = _solve_subset(bare if vc is False else doc, data, everything, opts, source)
                except HandeyeError as err:
                    rows.append({**row, "status": "refused", "message": str(err)})
                    timings.append(None)
                    break  # the refinement starts from the linear solve that was refused
                timings.append(time.perf_counter() - start)
                row["status"] = "ok"
                row.update(_summary_figures(_measure(X, Y, data)))
                ortho = calib["diagnostics"].get("raw_orthogonality")
                if ortho is not None:
                    row["raw_orthogonality"] = ortho
                rows.append(row)
    return rows, timings


def _scene(X: np.ndarray, Y: np.ndarray, data: _Data) -> Scene:
    P = data.arrays.base_T_flange
    if data.arrays.configuration is Configuration.eye_in_hand:
        cams, targets = P @ X, Y[None]
    else:
        cams, targets = X[None], P @ Y
    return Scene(
        base_T_flange=P, base_T_cam=cams, base_T_target=targets, board_outline_m=data.board_outline_m
    )


def run(
    calibration: dict,
    poseset: dict,
    *,
    names: dict[str, str],
    options: EvaluateOptions,
    provenance: dict,
    ground_truth: dict | None = None,
    plots: tuple[str, ...] = (),
) -> Evaluation:
    """Evaluate a validated calibration on a validated pose set.

    Parameters
    ----------
    calibration, poseset : dict
        The artefacts (``poseset`` as :func:`handeye_cli.io.posepairs.read_poses` gives it).
    names : dict
        ``calibration`` and ``poses`` (and ``ground_truth``): the inputs' names
        for the report and the messages.
    options : EvaluateOptions
        Cross-validation, solvers to compare, seed.
    provenance : dict
        The report's provenance.
    ground_truth : dict, optional
        A ``ground_truth`` artefact; else the pose set's ``reference``, if any.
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
    source = names["poses"]
    cfg = Configuration(calibration["configuration"])
    if Configuration(poseset["configuration"]) is not cfg:
        raise InputError(
            f"{names['calibration']}: a calibration for {cfg.value}, but {source} is {poseset['configuration']}"
        )
    x_key, y_key = UNKNOWNS[cfg]
    missing = [k for k in (x_key, y_key) if k not in calibration]
    if missing:
        raise InputError(
            f"{names['calibration']}: {cfg.value} needs {x_key} and {y_key}; missing {missing[0]}"
        )
    X = pose_from_dict(calibration[x_key], f"{names['calibration']}: {x_key}")
    Y = pose_from_dict(calibration[y_key], f"{names['calibration']}: {y_key}")
    data = _data(poseset, calibration, ground_truth, source)
    resolve = solve_options(calibration)
    m = _measure(X, Y, data)
    cv_scheme, _ = ev.parse_cv(options.cv)

    metrics: dict = {
        "configuration": cfg.value,
        "dof": data.dof,
        "solver": calibration["solver"],
        "n_poses": len(data.arrays.indices),
        "loop_rot_rms_deg": _rms(m["loop_rot_deg"]),
        "loop_rot_max_deg": float(m["loop_rot_deg"].max()),
        "loop_trans_rms_mm": _rms(m["loop_trans_mm"]),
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
    ortho = (calibration.get("diagnostics") or {}).get("raw_orthogonality")
    if ortho is not None:
        metrics["raw_orthogonality"] = ortho
    if "truth" in m:
        metrics["error_vs_truth"] = {"source": data.truth["source"], **m["truth"]}

    cv, held = ({}, {})
    if cv_scheme != "none":
        cv, held = _cross_validation(poseset, data, X, resolve, options.cv, options.seed, source)
    per_pose = []
    for i, index in enumerate(data.arrays.indices):
        row = {
            "index": index,
            "rot_deg": float(m["loop_rot_deg"][i]),
            "trans_mm": float(m["loop_trans_mm"][i]),
        }
        if m.get("reproj_px") and m["reproj_px"][i] is not None:
            row["reproj_rms_px"] = m["reproj_px"][i]
        row["repeat_mm"] = float(rp.deviation_mm[i])
        row.update(held.get(index, {}))
        per_pose.append(row)
    rows, timings = _comparison(poseset, data, resolve, options.solvers, source)

    report: dict = {
        "schema": schema_id("report"),
        "calibration": names["calibration"],
        "poses": source,
        **({"ground_truth": names["ground_truth"]} if "ground_truth" in names else {}),
        "metrics": metrics,
        "per_pose": per_pose,
    }
    if cv:
        report["cross_validation"] = cv
    if options.curve:
        report["convergence"] = _convergence(poseset, data, resolve, options.seed, source)
    if rows:
        report["comparison"] = rows
    if plots:
        report["plots"] = list(plots)
    report["provenance"] = provenance
    return Evaluation(report=report, timings_s=tuple(timings), scene=_scene(X, Y, data))


# --- text for people: stderr and Markdown -----------------------------------


def _fmt(value: float | None, digits: int) -> str:
    return "-" if value is None else f"{value:.{digits}f}"


def _truth_cells(row: dict, keys: tuple[str, str]) -> list[str]:
    e = row.get("error_vs_truth", {})
    cells = []
    for k in keys:
        cells += [_fmt(e[k]["rot_deg"], 3), _fmt(e[k]["trans_mm"], 2)] if k in e else ["-", "-"]
    return cells


def comparison_rows(report: dict, timings_s: tuple[float | None, ...]) -> tuple[list[str], list[list[str]]]:
    """Header and cells of the solver comparison (the paper's table), time included.

    Returns
    -------
    header : list of str
    rows : list of list of str
        One per comparison row; a refused row carries its message in the last cell.
    """
    cfg = Configuration(report["metrics"]["configuration"])
    x_key, y_key = UNKNOWNS[cfg]
    truth = any("error_vs_truth" in r for r in report.get("comparison", []))
    header = ["solver", "refine", "vert. corr."]
    if truth:
        header += [f"{x_key} deg", f"{x_key} mm", f"{y_key} deg", f"{y_key} mm"]
    header += ["loop deg", "loop mm", "reproj px", "repeat mm", "ortho", "time ms", "status"]
    out = []
    for row, t in zip(report.get("comparison", []), timings_s, strict=True):
        vc = row.get("vertical_correction")
        cells = [row["solver"], "-" if row["status"] != "ok" else ("yes" if row["refine"] else "no")]
        cells.append("n/a" if vc is None else ("yes" if vc else "no"))
        if row["status"] != "ok":
            cells += ["-"] * (len(header) - len(cells) - 1) + [f"refused: {row['message']}"]
            out.append(cells)
            continue
        if truth:
            cells += _truth_cells(row, (x_key, y_key))
        cells += [
            _fmt(row["loop_rot_rms_deg"], 3),
            _fmt(row["loop_trans_rms_mm"], 2),
            _fmt(row.get("reproj_rms_px"), 3),
            _fmt(row["repeat_positioning_mm"], 2),
            _fmt(row.get("raw_orthogonality"), 4),
            _fmt(None if t is None else 1e3 * t, 1),
            "ok",
        ]
        out.append(cells)
    return header, out


def comparison_table(report: dict, timings_s: tuple[float | None, ...]) -> str:
    """The solver comparison as a fixed-width text table for stderr."""
    header, rows = comparison_rows(report, timings_s)
    # the last column (status, or a refusal's message) is not padded
    width = [max(len(r[i]) for r in [header, *rows]) for i in range(len(header) - 1)] + [0]
    return "\n".join(
        "  ".join(c.ljust(w) for c, w in zip(r, width, strict=True)).rstrip() for r in [header, *rows]
    )


def summary(report: dict) -> str:
    """A few lines for stderr: the headline figures and the poses that stand out."""
    m = report["metrics"]
    lines = [
        f"{m['configuration']}, {m['dof']}-DOF, solver {m['solver']}, {m['n_poses']} poses",
        f"loop residual RMS: {m['loop_rot_rms_deg']:.3f} deg, {m['loop_trans_rms_mm']:.2f} mm "
        f"(max {m['loop_rot_max_deg']:.3f} deg, {m['loop_trans_max_mm']:.2f} mm)",
    ]
    if "reproj_rms_px" in m:
        lines.append(
            f"reprojection RMS through the chain: {m['reproj_rms_px']:.3f} px ({m['n_corners']} corners)"
        )
    rp = m["repeat_positioning"]
    lines.append(
        f"repeat positioning error ({rp['point']}): {rp['rms_mm']:.2f} mm RMS, {rp['max_mm']:.2f} mm max"
    )
    if "raw_orthogonality" in m:
        lines.append(f"raw rotation orthogonality |R^T R - I|: {m['raw_orthogonality']:.3g}")
    truth = m.get("error_vs_truth")
    for key, e in (truth or {}).items():
        if key != "source":
            lines.append(f"error vs {truth['source']}: {key} {e['rot_deg']:.3f} deg, {e['trans_mm']:.2f} mm")
    cv = report.get("cross_validation")
    if cv and "held_out_rot_rms_deg" in cv:
        lines.append(
            f"{cv['method']} held-out loop residual RMS: {cv['held_out_rot_rms_deg']:.3f} deg, "
            f"{cv['held_out_trans_rms_mm']:.2f} mm"
        )
        for f in cv["flagged"]:
            lines.append(
                f"  pose {f['index']} stands out: {f['held_out_rot_deg']:.3f} deg, "
                f"{f['held_out_trans_mm']:.2f} mm held out (robust z {f['held_out_z']:.1f})"
            )
    return "\n".join(lines)


def _md_table(header: list[str], rows: list[list[str]]) -> list[str]:
    return [
        "| " + " | ".join(header) + " |",
        "|" + "|".join("---" for _ in header) + "|",
        *("| " + " | ".join(c.replace("|", "\\|") for c in r) + " |" for r in rows),
    ]


def markdown(report: dict, timings_s: tuple[float | None, ...], plot_links: dict[str, str]) -> str:
    """The report for people: headline figures, per-pose table, cross-validation, comparison, plots.

    Parameters
    ----------
    report : dict
        From :func:`run`.
    timings_s : tuple
        :attr:`Evaluation.timings_s` (the Markdown shows time; the artefact does not).
    plot_links : dict
        Plot title -> path relative to the Markdown file.
    """
    m = report["metrics"]
    lines = [
        f"# Hand-eye calibration report: {report['calibration']}",
        "",
        f"Pose set `{report['poses']}`; {m['configuration']}, {m['dof']}-DOF robot, "
        f"solver `{m['solver']}`, {m['n_poses']} poses.",
        "",
        "## Summary",
        "",
        *(f"- {line}" for line in summary(report).splitlines()[1:] if not line.startswith("  ")),
        "",
    ]
    truth = m.get("error_vs_truth")
    if truth:
        keys = [k for k in truth if k != "source"]
        fields = list(truth[keys[0]])
        lines += [f"## Error vs {truth['source']}", ""]
        lines += _md_table(
            ["transform", *fields], [[k, *(f"{truth[k][f]:.4f}" for f in fields)] for k in keys]
        )
        lines.append("")
    held = any("held_out_z" in p for p in report["per_pose"])
    header = ["pose", "loop deg", "loop mm", "reproj px", "repeat mm"]
    header += ["held-out deg", "held-out mm", "robust z"] if held else []
    rows = []
    for p in report["per_pose"]:
        r = [str(p["index"]), _fmt(p["rot_deg"], 3), _fmt(p["trans_mm"], 2), _fmt(p.get("reproj_rms_px"), 3)]
        r.append(_fmt(p["repeat_mm"], 2))
        if held:
            r += [_fmt(p.get("held_out_rot_deg"), 3), _fmt(p.get("held_out_trans_mm"), 2)]
            r.append(_fmt(p.get("held_out_z"), 1))
        rows.append(r)
    lines += ["## Per pose", "", *_md_table(header, rows), ""]
    cv = report.get("cross_validation")
    if cv:
        lines += [f"## Cross-validation ({cv['method']})", ""]
        if "fold_deviation" in cv:
            d = cv["fold_deviation"]
            lines.append(
                f"Each fold re-solved with `{cv['resolved_with']['solver']}`"
                f"{' + refinement' if cv['resolved_with']['refine'] else ''}; its {d['transform']} lies "
                f"{d['rot_rms_deg']:.3f} deg / {d['trans_rms_mm']:.2f} mm (RMS) from the calibration's."
            )
            named = ", ".join(str(f["index"]) for f in cv["flagged"]) or "none"
            lines.append(f"Poses whose held-out error stands out (robust z > {cv['outlier_z']:g}): {named}.")
        for r in cv["folds"]:
            if "refused" in r:
                lines.append(f"- fold {r['fold']} (held out {r['held_out']}) refused: {r['refused']}")
        lines.append("")
    if report.get("comparison"):
        header, rows = comparison_rows(report, timings_s)
        lines += ["## Solver comparison", "", *_md_table(header, rows), ""]
    if plot_links:
        lines += ["## Plots", ""]
        for title, link in plot_links.items():
            lines += [f"![{title}]({link})", ""]
    return "\n".join(lines)
