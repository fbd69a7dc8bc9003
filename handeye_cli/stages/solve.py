"""`handeye solve`: pose set in, calibration document out (no files touched here)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from weakref import WeakKeyDictionary

import numpy as np

from handeye_cli.convert import UNKNOWNS, pose_with_matrix
from handeye_cli.core.se3 import rotation_distance
from handeye_cli.core.solve import VerticalConstraint, loop_residuals, solve
from handeye_cli.errors import HandeyeError, InputError
from handeye_cli.io.views import Calibration, PoseSet
from handeye_cli.model import Configuration, pose_to_dict, schema_id
from handeye_cli.stages.solve_refine import noise_report, refine_corners, refine_pose_pairs  # noqa: F401 (re-exported)
from handeye_cli.stages.solve_text import noise_words, ros_static_transform, summary  # noqa: F401 (re-exported)

#: Constraint keys of the pose set (docs/four-dof.md#what-the-user-gives) and the CLI options that override them.
CONSTRAINT_OPTIONS = {
    "target_height_m": "--target-height-mm",
    "target_z_in_base_m": "--target-z-in-base-mm",
    "camera_z_on_flange_m": "--camera-z-on-flange-mm",
    "sigma_m": "--constraint-sigma-mm",
    "target_flat": "--target-flat",
}


#: 1-sigma of a height given without one (a caliper or CAD number), m; reported where used.
DEFAULT_HEIGHT_SIGMA_M = 0.0005


@dataclass(frozen=True, kw_only=True)
class SolveOptions:
    """What the user asked for; lengths in metres, angles in degrees as the CLI gives them."""

    solver: str = "kronecker"
    dof: int | None = None
    pairs: str = "all"
    constraints: dict | None = None  # overrides of the pose set's constraints, metres
    refine: bool | None = None  # None: refine (pose pairs: maximum likelihood; corners: the bundle)
    robot_sigma_mm: float = 0.2
    robot_sigma_deg: float = 0.02
    cam_sigma_mm: float | None = None
    cam_sigma_deg: float | None = None
    loss: str | None = None  # None: POSE_PAIR_LOSS on pose pairs, linear in the corner bundle
    corner_sigma_px: float | None = None  # None: from the PnP residuals
    estimate_rig: bool = False
    systematic: str = "none"
    estimate_noise: bool = True  # variance components from the residuals; False trusts the sigmas given
    covariance: str | None = None  # corner bundle: None is solve_refine.CORNER_COVARIANCE (frame jackknife)


#: The reference camera's view of a pose set, as arrays: the pose set's view (handeye_cli.io.views).
PoseArrays = PoseSet


def pose_arrays(doc: dict, source: str) -> PoseSet:
    """Robot poses and cam0 board poses of every frame that cam0 observed (InputError if none); of a table
    just read, from the arrays its frames were built from (the same numbers: docs/large-sets.md#reading)."""
    from handeye_cli.io.posepairs import gc_paused, pose_set_view

    with gc_paused():  # a large set's frames: no collection walking them while they are decoded
        return pose_set_view(doc, source)


#: The motion pairs of a large pose set, chosen once for the convention check and the solve.
_PAIRS: WeakKeyDictionary[PoseSet, np.ndarray] = WeakKeyDictionary()


def _motion_pairs(arrays: PoseSet, pairs: str) -> str | np.ndarray:
    """``pairs`` as the solver takes it: past ``ALL_PAIRS_MAX_FRAMES`` poses, ``all`` is the bounded set of
    :func:`handeye_cli.core.filter.pairs.motion_pairs`, formed once per pose set (seconds at 100,000 poses)."""
    from handeye_cli.core.filter.pairs import ALL_PAIRS_MAX_FRAMES, motion_pairs

    if pairs != "all" or len(arrays.indices) <= ALL_PAIRS_MAX_FRAMES:
        return pairs
    if arrays not in _PAIRS:
        _PAIRS[arrays] = motion_pairs(arrays.base_T_flange, arrays.configuration)
    return _PAIRS[arrays]


def merged_constraints(doc: dict, overrides: dict | None) -> tuple[dict, dict]:
    """The pose set's constraints with the command line's on top, and where each came from."""
    merged = {k: v for k, v in (doc.get("constraints") or {}).items() if v is not None}
    source = {k: f"{k} of the pose set" for k in merged}
    for key, value in (overrides or {}).items():
        if value is not None:
            merged[key] = value
            source[key] = CONSTRAINT_OPTIONS[key]
    heights = ("target_height_m", "target_z_in_base_m", "camera_z_on_flange_m")
    if "sigma_m" not in merged and any(k in merged for k in heights):
        # a height needs its accuracy to enter the refinement and the uncertainty; say it was assumed
        merged["sigma_m"] = DEFAULT_HEIGHT_SIGMA_M
        source["sigma_m"] = f"default {DEFAULT_HEIGHT_SIGMA_M * 1e3:g} mm (--constraint-sigma-mm)"
    return merged, source


def _constraint(merged: dict) -> VerticalConstraint | None:
    fields = {k: merged[k] for k in CONSTRAINT_OPTIONS if k in merged}
    return VerticalConstraint(**fields) if fields else None


def run(poses: PoseSet, *, options: SolveOptions, provenance: dict) -> Calibration:
    """Solve a pose set (its view: decoded once, its source naming it); return the calibration's view
    (``to_dict()`` to write it).

    Raises
    ------
    InputError, UnsolvableError
        From the solver's checks, with the motion or option to add.
    """
    arrays, doc, source = poses, poses.raw, poses.source
    cfg = arrays.configuration
    merged, constraint_source = merged_constraints(doc, options.constraints)
    constraint = _constraint(merged)
    dof = options.dof if options.dof is not None else doc.get("dof")
    try:
        result = solve(
            arrays.base_T_flange,
            arrays.cam_T_target,
            cfg,
            solver=options.solver,
            constraints=constraint,
            dof=dof,
            pairs=_motion_pairs(arrays, options.pairs),
        )
        with_corners = has_corners(doc)
        refine = True if options.refine is None else options.refine
        if refine and with_corners:
            refinement = refine_corners(doc, source, arrays, result, options, constraint)
        elif refine:
            refinement = refine_pose_pairs(arrays, result, options, constraint)
        else:
            refinement = None
    except HandeyeError as err:  # the maths knows no file names: say which input it was
        if str(err).startswith(source):
            raise
        raise type(err)(f"{source}: {err}") from err
    X, Y = (refinement["X"], refinement["Y"]) if refinement else (result.X, result.Y)
    diag = dict(result.diagnostics)
    rot_deg, trans_mm = loop_residuals(X, Y, arrays.base_T_flange, arrays.cam_T_target, cfg)
    x_key, y_key = UNKNOWNS[cfg]
    out: dict = {
        "schema": schema_id("calibration"),
        "configuration": cfg.value,
        "solver": options.solver + ("+refine" if refinement else ""),
        "dof": int(result.dof),
        x_key: pose_with_matrix(X),
        y_key: pose_with_matrix(Y),
    }
    if doc.get("cameras"):
        out["cameras"] = doc["cameras"]
    vc = diag.pop("vertical_correction", None)
    if vc is not None and not vc.get("applied") and "not used" not in vc.get("reason", ""):
        vc = None  # 6-DOF without a height given: nothing to say about a height (issue 10 item 7)
    if vc is not None:
        vc = dict(vc)
        if vc.get("source") in constraint_source:
            vc["given_by"] = constraint_source[vc["source"]]
        if "sigma_m" in constraint_source:
            vc["sigma_given_by"] = constraint_source["sigma_m"]
        out["vertical_correction"] = vc
    # the corner bundle's per-frame entries stay complete: `evaluate` reads their robust weights
    corner_bundle = refinement is not None and with_corners
    pick = None if corner_bundle else listed_poses(rot_deg, trans_mm)
    out["residuals"] = _residual_entries(doc, arrays.indices, rot_deg, trans_mm, pick)
    out["observability"] = _observability(diag, result.dof)
    out["uncertainty"] = _uncertainty(cfg, refinement, vc)
    if refinement is not None:
        out["robot_corrections"] = _correction_entries(refinement["robot_corrections"], arrays.indices, pick)
        if "reproj_rms_px" in refinement:
            out["reproj_rms_px"] = refinement["reproj_rms_px"]
    if pick is not None:
        out["per_pose"] = _per_pose_summary(rot_deg, trans_mm, refinement, len(pick))
    rig = None
    if refinement is not None and "cam0_T_cams" in refinement and len(out.get("cameras", [])) > 1:
        out["cameras"] = _rig_cameras(out["cameras"], refinement["cam0_T_cams"], options.estimate_rig)
        rig = "estimated by the refinement" if options.estimate_rig else "given (fixed in the refinement)"
    out["diagnostics"] = {
        "raw_orthogonality": diag.get("raw_orthogonality"),
        "loop_rot_rms_deg": float(np.sqrt(np.mean(rot_deg**2))),
        "loop_trans_rms_mm": float(np.sqrt(np.mean(trans_mm**2))),
        "n_poses": len(arrays.indices),
        "pairs": options.pairs,
        "rig": rig,
        **({"refinement": refinement["summary"]} if refinement else {}),
    }
    if doc.get("reference"):
        out["diagnostics"]["error_vs_reference"] = _reference_errors(
            doc["reference"], arrays.reference, {x_key: X, y_key: Y}
        )
    out["diagnostics"] = {k: v for k, v in out["diagnostics"].items() if v is not None}
    out["provenance"] = provenance
    return Calibration.from_doc(out, source)


#: A pose-pair calibration lists every pose's loop residual and robot correction up to this many poses; a
#: larger set (a robot stream) lists the ``WORST_POSES`` of largest loop residual and summarises every pose in
#: ``per_pose`` (docs/large-sets.md#the-calibration-file): 100,000 poses would be a million YAML scalars.
PER_POSE_MAX = 1000
WORST_POSES = 100


def listed_poses(rot_deg: np.ndarray, trans_mm: np.ndarray) -> np.ndarray | None:
    """Positions of the poses a calibration lists: None (every pose) up to ``PER_POSE_MAX`` poses, else the
    ``WORST_POSES`` of largest loop residual (rotation and translation each over its RMS), in pose order."""
    if rot_deg.size <= PER_POSE_MAX:
        return None
    score = (rot_deg / max(_rms(rot_deg), 1e-300)) ** 2 + (trans_mm / max(_rms(trans_mm), 1e-300)) ** 2
    return np.sort(np.argpartition(-score, WORST_POSES - 1)[:WORST_POSES])


def _rms(v: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(v))))


def _residual_entries(
    doc: dict, indices: list[int], rot_deg: np.ndarray, trans_mm: np.ndarray, pick: np.ndarray | None
) -> list[dict]:
    """``residuals``: index, loop rotation and translation and the frame's source (file or topic) of each pose
    listed."""
    rows = range(len(indices)) if pick is None else pick.tolist()
    frames = doc["frames"]
    listed = {indices[k] for k in rows}
    sources = {f["index"]: f["source"] for f in frames if "source" in f and f["index"] in listed}
    rot, trans = rot_deg[rows].tolist(), trans_mm[rows].tolist()
    return [
        {
            "index": indices[k],
            "rot_deg": r,
            "trans_mm": t,
            **({"source": sources[indices[k]]} if indices[k] in sources else {}),
        }
        for k, r, t in zip(rows, rot, trans, strict=True)
    ]


def _correction_entries(
    corrections: list[dict] | np.ndarray, indices: list[int], pick: np.ndarray | None
) -> list[dict]:
    """``robot_corrections`` of the poses listed: the corner bundle's entries, or the pose-pair refinement's
    ``(N, 6)`` rows ``[rot_deg (3), trans_mm (3)]`` as entries."""
    if not isinstance(corrections, np.ndarray):
        return corrections if pick is None else [corrections[k] for k in pick.tolist()]
    rows = corrections if pick is None else corrections[pick]
    chosen = indices if pick is None else [indices[k] for k in pick.tolist()]
    return [
        {"index": i, "rot_deg": r, "trans_mm": t}
        for i, r, t in zip(chosen, rows[:, :3].tolist(), rows[:, 3:].tolist(), strict=True)
    ]


def _statistics(v: np.ndarray) -> dict:
    q50, q95 = np.percentile(v, [50, 95]) if v.size else (float("nan"), float("nan"))
    return {"rms": _rms(v), "median": float(q50), "p95": float(q95), "max": float(np.max(v))}


def _per_pose_summary(
    rot_deg: np.ndarray, trans_mm: np.ndarray, refinement: dict | None, listed: int
) -> dict:
    """``per_pose`` of a set larger than ``PER_POSE_MAX``: what is listed, and statistics over every pose."""
    out: dict = {
        "n_poses": int(rot_deg.size),
        "listed": listed,
        "limit": PER_POSE_MAX,
        "selection": f"the {listed} poses of largest loop residual (rotation and translation each over its "
        f"RMS), in pose order; every pose up to {PER_POSE_MAX} poses",
        "loop_rot_deg": _statistics(rot_deg),
        "loop_trans_mm": _statistics(trans_mm),
    }
    if refinement is not None:  # the pose-pair refinement's (N, 6) rows [rot_deg, trans_mm]
        corrections = refinement["robot_corrections"]
        out["robot_correction_rot_deg"] = _statistics(np.linalg.norm(corrections[:, :3], axis=1))
        out["robot_correction_trans_mm"] = _statistics(np.linalg.norm(corrections[:, 3:], axis=1))
    return out


def _reference_errors(
    reference: dict, known: Mapping[str, np.ndarray], solved: dict[str, np.ndarray]
) -> dict:
    """Rotation and translation error of each solved transform against the reference (``known``: decoded)."""
    out: dict = {"source": reference.get("source", "reference of the pose set")}
    for key, T in solved.items():
        if key in known:
            R = known[key]
            out[key] = {
                "rot_deg": float(np.rad2deg(rotation_distance(T[:3, :3], R[:3, :3]))),
                "trans_mm": float(1e3 * np.linalg.norm(T[:3, 3] - R[:3, 3])),
                "z_mm": float(1e3 * (T[2, 3] - R[2, 3])),
            }
    return out


_OBSERVABILITY_KEYS = (
    "singular_values",
    "condition_number",
    "rank",
    "degenerate_directions",
    "axis_spread_deg",
    "common_axis_in_base",
    "flange_z",
    "height_change_rms_mm",
    "unobservable_direction",
)


def _observability(diag: dict, dof: int) -> dict:
    obs = {"dof": int(dof), "robot": "4-DOF (all rotations about one vertical axis)" if dof == 4 else "6-DOF"}
    obs.update({k: diag[k] for k in _OBSERVABILITY_KEYS if k in diag})
    return obs


def _uncertainty(cfg: Configuration, refinement: dict | None, vc: dict | None) -> dict:
    x_key, y_key = UNKNOWNS[cfg]
    unc: dict = {}
    if refinement is not None:
        unc["method"] = refinement["summary"]["method"]
        unc["transforms"] = refinement["sigmas"]
    else:
        unc["method"] = "none: the linear solvers give no covariance; drop --no-refine"
    if refinement is not None and refinement.get("noise"):
        unc["noise"] = refinement["noise"]
    if vc is not None and vc.get("applied"):
        unc["unobservable"] = [
            f"{x_key} height along base z: not seen by the motion; fixed by {vc.get('source')} "
            f"with 1-sigma {1e3 * (vc.get('sigma_m') or 0.0):.3g} mm"
        ]
    return unc


def has_corners(doc: dict) -> bool:
    """Corners, board points and intrinsics: what the reprojection refinement needs."""
    return bool(
        doc.get("object_points_m")
        and doc.get("cameras")
        and all("corners_px" in f["observations"][0] for f in doc["frames"])
    )


def _rig_cameras(cameras: list[dict], cam0_T_cams, estimated: bool) -> list[dict]:
    """The cameras with the rig's cam0_T_camK as refined, when it was estimated (docs/frames.md#rigs)."""
    cams = [dict(c) for c in cameras]
    if estimated:
        for cam, T in zip(cams[1:], cam0_T_cams[1:], strict=True):
            cam["cam0_T_cam"] = pose_to_dict(T)
    return cams


CONVENTION_FIXES = {
    "length_units": "--length-unit mm",
    "robot_inverted": "--robot-poses flange_T_base",
    "camera_inverted": "--camera-poses-are target_T_cam",
    "both_inverted": "--robot-poses flange_T_base --camera-poses-are target_T_cam",
    "robot_or_camera_inverted": "--robot-poses flange_T_base or --camera-poses-are target_T_cam",
}


def check_conventions(arrays: PoseSet, dof: int | None = None, pairs: str = "all") -> None:
    """`filter`'s convention diagnosis, for a pose set that has not been through it (a pose-pair table).

    The motion pairs of ``pairs`` (the solve's) are formed once, shared with :func:`run` on the same view.

    Raises
    ------
    InputError
        When another reading of the poses (inverted, mm for m) fits clearly better: the
        mistake, the option that fixes it, and ``--no-convention-check``.
    """
    from handeye_cli.core.filter import diagnose_conventions

    if len(arrays.indices) < 3:
        return  # too few for the diagnosis; the solver says what is missing
    dof = dof if dof is not None else arrays.raw.get("dof")
    chosen = _motion_pairs(arrays, pairs)
    diag = diagnose_conventions(
        arrays.base_T_flange,
        arrays.cam_T_target,
        arrays.configuration,
        dof=dof,
        pairs=chosen if isinstance(chosen, np.ndarray) else None,
    )
    if diag.ok:
        return
    fixes = [CONVENTION_FIXES[m] for m in diag.mistakes if m in CONVENTION_FIXES]
    hint = f"; pass {' and '.join(fixes)}" if fixes and "--" not in diag.verdict else ""
    raise InputError(f"{arrays.source}: {diag.verdict}{hint} (or --no-convention-check to solve as given)")


MAX_DISTANCE_M = 20.0


def check_distances(calib: Calibration, max_distance_m: float | None = MAX_DISTANCE_M) -> None:
    """Refuse a calibration whose camera or board lies beyond any real set-up (units or conventions).

    Raises
    ------
    InputError
        Naming the input, the transform, its distance and ``--max-distance-m``.
    """
    if not max_distance_m:
        return
    for key, T in zip((calib.x_key, calib.y_key), calib.unknowns(), strict=True):
        distance = float(np.linalg.norm(T[:3, 3]))
        if distance > max_distance_m:
            raise InputError(
                f"{calib.source}: the solution puts {key} {distance:.1f} m away, beyond --max-distance-m "
                f"{max_distance_m:g}: the poses' length units or conventions look wrong (give "
                "--max-distance-m to accept it)"
            )
