"""`handeye solve`: pose set in, calibration document out (no files touched here)."""

from __future__ import annotations

from dataclasses import dataclass
from weakref import WeakKeyDictionary

import numpy as np

from handeye_cli.convert import UNKNOWNS, pose_with_matrix
from handeye_cli.core.se3 import rotation_distance
from handeye_cli.core.solve import VerticalConstraint, loop_residuals, solve
from handeye_cli.errors import HandeyeError, InputError
from handeye_cli.io.views import PoseSet
from handeye_cli.model import Configuration, pose_from_dict, pose_to_dict, schema_id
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
    """Robot poses and cam0 board poses of every frame that cam0 observed (InputError if none)."""
    return PoseSet.from_doc(doc, source)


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


def run(
    doc: dict, *, source: str, options: SolveOptions, provenance: dict, arrays: PoseSet | None = None
) -> dict:
    """Solve a validated pose set; return the calibration document (``arrays``: its view, if decoded).

    Raises
    ------
    InputError, UnsolvableError
        From the solver's checks, with the motion or option to add.
    """
    arrays = arrays if arrays is not None and arrays.raw is doc else pose_arrays(doc, source)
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
    sources = {f["index"]: {"source": f["source"]} for f in doc["frames"] if "source" in f}  # file, or topic
    out["residuals"] = [
        {"index": i, "rot_deg": r, "trans_mm": t, **sources.get(i, {})}
        for i, r, t in zip(arrays.indices, rot_deg.tolist(), trans_mm.tolist(), strict=True)
    ]
    out["observability"] = _observability(diag, result.dof)
    out["uncertainty"] = _uncertainty(cfg, refinement, vc)
    if refinement is not None:
        out["robot_corrections"] = refinement["robot_corrections"]
        if "reproj_rms_px" in refinement:
            out["reproj_rms_px"] = refinement["reproj_rms_px"]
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
        out["diagnostics"]["error_vs_reference"] = _reference_errors(doc["reference"], {x_key: X, y_key: Y})
    out["diagnostics"] = {k: v for k, v in out["diagnostics"].items() if v is not None}
    out["provenance"] = provenance
    return out


def _reference_errors(reference: dict, solved: dict[str, np.ndarray]) -> dict:
    """Rotation and translation error of each solved transform against a given reference."""
    out: dict = {"source": reference.get("source", "reference of the pose set")}
    for key, T in solved.items():
        if key in reference:
            R = pose_from_dict(reference[key], f"reference.{key}")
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


def check_conventions(doc: dict, source: str, dof: int | None = None, pairs: str = "all") -> PoseSet:
    """`filter`'s convention diagnosis, for a pose set that has not been through it (a pose-pair table).

    Returns the pose set's view, for :func:`run` (decoded once), with the motion pairs of ``pairs``
    (the solve's) shared with it.

    Raises
    ------
    InputError
        When another reading of the poses (inverted, mm for m) fits clearly better: the
        mistake, the option that fixes it, and ``--no-convention-check``.
    """
    from handeye_cli.core.filter import diagnose_conventions

    arrays = pose_arrays(doc, source)
    if len(arrays.indices) < 3:
        return arrays  # too few for the diagnosis; the solver says what is missing
    dof = dof if dof is not None else doc.get("dof")
    chosen = _motion_pairs(arrays, pairs)
    diag = diagnose_conventions(
        arrays.base_T_flange,
        arrays.cam_T_target,
        arrays.configuration,
        dof=dof,
        pairs=chosen if isinstance(chosen, np.ndarray) else None,
    )
    if diag.ok:
        return arrays
    fixes = [CONVENTION_FIXES[m] for m in diag.mistakes if m in CONVENTION_FIXES]
    hint = f"; pass {' and '.join(fixes)}" if fixes and "--" not in diag.verdict else ""
    raise InputError(f"{source}: {diag.verdict}{hint} (or --no-convention-check to solve as given)")


MAX_DISTANCE_M = 20.0


def check_distances(calib: dict, source: str, max_distance_m: float | None = MAX_DISTANCE_M) -> None:
    """Refuse a calibration whose camera or board lies beyond any real set-up (units or conventions).

    Raises
    ------
    InputError
        Naming the input, the transform, its distance and ``--max-distance-m``.
    """
    if not max_distance_m:
        return
    for key in UNKNOWNS[Configuration(calib["configuration"])]:
        distance = float(np.linalg.norm(calib[key]["translation_m"]))
        if distance > max_distance_m:
            raise InputError(
                f"{source}: the solution puts {key} {distance:.1f} m away, beyond --max-distance-m "
                f"{max_distance_m:g}: the poses' length units or conventions look wrong (give "
                "--max-distance-m to accept it)"
            )
