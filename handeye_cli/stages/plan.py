"""`handeye plan`: scenario in, the calibration poses to visit out (no files touched here).

The scenario's ``truth`` is read as the rough camera and board poses, its
``errors`` as the expected noise and its ``constraints`` as the height a
4-DOF solve will be given (docs/four-dof.md#what-the-user-gives).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from handeye_cli.convert import UNKNOWNS, robot_to_dict, scenario_from_dict
from handeye_cli.core import plan as core
from handeye_cli.core import se3
from handeye_cli.core import simulate as sim
from handeye_cli.core.solve import VerticalConstraint
from handeye_cli.errors import InputError, UnsolvableError
from handeye_cli.model import pose_to_dict, schema_id
from handeye_cli.stages.solve import CONSTRAINT_OPTIONS, SolveOptions, merged_constraints

#: Seeded streams: the random baseline draws as `handeye simulate` does (its poses stream), the plan apart.
_STREAM_RANDOM, _STREAM_PLAN = range(2)

_METHOD = (
    "linearised reprojection refinement at the scenario's rough X and Y (docs/solvers.md#planning): "
    "every camera's corners and the robot priors, robot corrections marginalised"
)


@dataclass(frozen=True, kw_only=True)
class PlanOptions:
    """What the user asked for, in the units of the command line's options."""

    poses: int | None = None  # None: the scenario's robot.n_poses
    candidates: int = 400
    seed: int = 0
    margin_px: float = 8.0
    max_view_angle_deg: float = 60.0
    corner_sigma_px: float | None = None  # None: the scenario's errors, else the defaults
    robot_sigma_mm: float | None = None
    robot_sigma_deg: float | None = None


def _noise(errors: sim.ErrorSpec, options: PlanOptions) -> tuple[dict, str]:
    """Corner and robot sigmas: the options, else the scenario's errors, else solve's defaults."""
    defaults = SolveOptions()
    values = {
        "corner_sigma_px": (options.corner_sigma_px, errors.corner_noise_px, sim.ErrorSpec().corner_noise_px),
        "robot_sigma_mm": (options.robot_sigma_mm, 1e3 * errors.robot_noise_m, defaults.robot_sigma_mm),
        "robot_sigma_deg": (
            options.robot_sigma_deg,
            float(np.rad2deg(errors.robot_noise_rad)),
            defaults.robot_sigma_deg,
        ),
    }
    scenario_keys = {
        "corner_sigma_px": "corner_noise_px",
        "robot_sigma_mm": "robot_noise_mm",
        "robot_sigma_deg": "robot_noise_deg",
    }
    out, sources = {}, []
    for name, (given, scenario, default) in values.items():
        if given is not None:
            out[name], where = float(given), f"--{name.replace('_', '-')}"
        elif scenario > 0:
            out[name], where = float(scenario), f"errors.{scenario_keys[name]} of the scenario"
        else:
            out[name], where = float(default), "default"
        sources.append(f"{name}: {where}")
    return out, "; ".join(sources)


def _constraint(doc: dict) -> tuple[VerticalConstraint | None, str]:
    """The height a 4-DOF solve will be given (with solve's default sigma), and where its sigma came from."""
    merged, _ = merged_constraints(doc, None)
    fields = {k: merged[k] for k in CONSTRAINT_OPTIONS if k in merged}
    given_sigma = (doc.get("constraints") or {}).get("sigma_m") is not None
    where = "constraints.sigma_m of the scenario" if given_sigma else "default"
    return (VerticalConstraint(**fields) if fields else None), where


def _robot(rb: sim.RobotSpec) -> dict:
    robot = robot_to_dict(rb)
    if rb.kind != "parallel4":  # an arm's plan is drawn in the view cone around the board
        robot["workspace"] = {
            "view_distance_range_m": [float(v) for v in rb.distance_range_m],
            "view_tilt_max_deg": float(np.rad2deg(rb.tilt_max_rad)),
        }
    return robot


def abc_deg(R: np.ndarray) -> list[float]:
    """KUKA A, B, C of a rotation, ``R = Rz(A) Ry(B) Rx(C)``, degrees (the ``kuka`` pose preset).

    The inverse of what the ``kuka`` preset reads (io/readers/controllers.py): both use se3's Euler
    converters, tested against SciPy's.
    """
    return [float(v) for v in np.rad2deg(se3.euler_from_matrix(R, "ZYX"))]


def yaw_deg(R: np.ndarray) -> float:
    """Yaw of a 4-DOF flange rotation ``Rz(yaw) R0``: its x axis in the base xy plane, degrees."""
    return float(np.rad2deg(np.arctan2(R[1, 0], R[0, 0])))


def _sigmas(name: str, cov: np.ndarray) -> dict:
    sd = np.sqrt(np.diag(cov))
    return {
        "name": name,
        "rot_sigma_deg": [float(v) for v in np.degrees(sd[:3])],
        "trans_sigma_mm": [float(v) for v in 1e3 * sd[3:6]],
    }


def run(doc: dict, *, source: str, options: PlanOptions, provenance: dict) -> dict:
    """Plan the poses for a validated scenario document; return the plan document.

    Raises
    ------
    InputError
        Bad options, a 4-DOF scenario without the height constraint.
    UnsolvableError
        When the workspace shows the board in too few poses, or the plan cannot determine X.
    """
    try:
        sc = scenario_from_dict(doc, source)
    except InputError as err:  # the board and camera checks know no file name: say which it was
        if str(err).startswith(source):
            raise
        raise InputError(f"{source}: {err}") from err
    rb = sc.robot
    n = rb.n_poses if options.poses is None else options.poses
    noise_values, noise_source = _noise(sc.errors, options)
    noise = core.PlanNoise(
        corner_sigma_px=noise_values["corner_sigma_px"],
        robot_sigma_m=noise_values["robot_sigma_mm"] / 1e3,
        robot_sigma_rad=float(np.deg2rad(noise_values["robot_sigma_deg"])),
    )
    constraint, height_source = _constraint(doc)
    try:
        plan = core.plan_poses(
            sc,
            n,
            np.random.default_rng([options.seed, _STREAM_PLAN]),
            noise,
            constraint=constraint,
            n_candidates=options.candidates,
            margin_px=options.margin_px,
            max_view_angle_deg=options.max_view_angle_deg,
        )
    except UnsolvableError as err:
        raise UnsolvableError(f"{source}: {err}") from err
    dof = plan.check.dof
    poses = []
    for i, (P, ideal) in enumerate(zip(plan.base_T_flange, plan.ideal_base_T_flange, strict=True)):
        x, y, z = (float(v) for v in 1e3 * P[:3, 3])
        entry: dict = {"index": i, "base_T_flange": pose_to_dict(P), "x_mm": x, "y_mm": y, "z_mm": z}
        if dof == 4:
            entry["yaw_deg"] = yaw_deg(P[:3, :3])
        else:
            entry["abc_deg"] = abc_deg(P[:3, :3])
            entry["rotvec_deg"] = [float(v) for v in np.rad2deg(se3.rotvec_from_matrix(P[:3, :3]))]
        after = float(plan.x_trans_sigma_mm_after[i])
        entry.update(
            {
                "ideal_mm": [float(v) for v in 1e3 * ideal[:3, 3]],
                "view_angle_deg": float(plan.view_angle_deg[i]),
                "border_px": float(plan.border_px[i]),
                "x_trans_sigma_mm_after": after if np.isfinite(after) else None,
            }
        )
        poses.append(entry)

    x_key, y_key = UNKNOWNS[sc.configuration]
    x_sig = _sigmas(x_key, plan.covariance[:6, :6])
    noise_doc: dict = {**noise_values, "source": noise_source}
    if dof == 4:
        # plan_poses refuses a 4-DOF scenario without the height; merged_constraints gives solve's sigma
        assert constraint is not None and constraint.sigma_m is not None
        noise_doc["height_sigma_mm"] = 1e3 * float(constraint.sigma_m)
        noise_doc["source"] += f"; height_sigma_mm: {height_source}"
    predicted: dict = {
        **x_sig,
        "transforms": [x_sig, _sigmas(y_key, plan.covariance[6:, 6:])],
        "method": _METHOD,
        "noise": noise_doc,
    }
    baseline = _random_baseline(sc, n, options.seed, noise, constraint, dof)
    if baseline is not None:
        predicted["random_baseline"] = baseline
    bound = pose_pair_crlb(sc, plan.base_T_flange, plan.cam_T_target, noise, constraint, dof)
    if bound is not None:
        predicted["pose_pair_crlb"] = bound
    chk = plan.check
    checks = {
        "candidates": {
            "ideal": n,
            "drawn": plan.n_drawn,
            "not_in_view": plan.n_not_in_view,
            "view_angle": plan.n_view_angle,
            "usable": plan.n_drawn - plan.n_not_in_view - plan.n_view_angle,
        },
        "solvability": {
            "ok": bool(chk.ok),
            "robot_type": chk.robot_type,
            "dof": int(chk.dof),
            "clear_motions": int(chk.n_clear_motions),
            "height_change_rms_mm": float(chk.height_change_rms_mm) if dof == 4 else None,
            "singular_values": [float(v) for v in chk.singular_values],
            "condition_number": float(chk.condition_number) if np.isfinite(chk.condition_number) else None,
            "smallest_relative_sv": float(chk.smallest_relative),
            "failures": list(chk.failures),
        },
    }
    return {
        "schema": schema_id("plan"),
        "configuration": sc.configuration.value,
        "robot": _robot(rb),
        "poses": poses,
        "predicted": predicted,
        "checks": checks,
        "provenance": provenance,
    }


def pose_pair_crlb(
    sc: sim.Scenario,
    base_T_flange: np.ndarray,
    cam_T_target: np.ndarray,
    noise: core.PlanNoise,
    constraint: VerticalConstraint | None,
    dof: int,
) -> dict | None:
    """Cramer-Rao bound of X from these poses' pose pairs (cam0's PnP covariance at the corner sigma).

    None when the bound cannot be formed (an unobservable direction).
    """
    from handeye_cli.core.detect_pnp_refine import _jacobian
    from handeye_cli.core.solve.crlb import cramer_rao_bound

    obj, cam = sc.board.object_points(), sc.cameras[0]
    covariances = []
    for C in cam_T_target:
        J = _jacobian(C, obj, cam.project(se3.apply_T(C, obj)), cam)
        covariances.append(noise.corner_sigma_px**2 * np.linalg.inv(J.T @ J))
    try:
        b = cramer_rao_bound(
            base_T_flange, cam_T_target, sc.configuration, sc.X, sc.Y,
            robot_sigma_deg=float(np.rad2deg(noise.robot_sigma_rad)), robot_sigma_mm=1e3 * noise.robot_sigma_m,
            cam_covariances=np.array(covariances), dof=dof, constraint=constraint,
        )  # fmt: skip
    except (UnsolvableError, InputError):
        return None
    return {
        "name": UNKNOWNS[sc.configuration][0],
        "rot_sigma_deg": [float(v) for v in b.sigma_X_deg],
        "trans_sigma_mm": [float(v) for v in b.sigma_X_mm],
        "rot_deg": b.rot_X_deg,
        "trans_mm": b.trans_X_mm,
        "method": "Cramer-Rao bound of the pose pairs (core/solve/crlb.py), cam0's PnP covariance per pose",
    }


def _random_baseline(
    sc: sim.Scenario,
    n: int,
    seed: int,
    noise: core.PlanNoise,
    constraint: VerticalConstraint | None,
    dof: int,
) -> dict | None:
    """The predicted sigma of the n random stops `handeye simulate --seed` draws; None if it finds too few."""
    random_sc = dataclasses.replace(sc, robot=dataclasses.replace(sc.robot, n_poses=n))
    try:
        stops = sim.robot_stops(random_sc, np.random.default_rng([seed, _STREAM_RANDOM]))
        cov = core.predicted_covariance(random_sc, stops, noise, dof=dof, constraint=constraint)
    except UnsolvableError:
        return None
    sig = _sigmas(UNKNOWNS[sc.configuration][0], cov[:6, :6])
    return {
        "n_poses": n,
        "rot_sigma_deg": sig["rot_sigma_deg"],
        "trans_sigma_mm": sig["trans_sigma_mm"],
        "source": f"the random stops of `handeye simulate --seed {seed}`, same noise and method",
    }


def csv_text(plan: dict) -> str:
    """The poses as a CSV a controller can run, base frame, mm and deg.

    4-DOF: ``index,x_mm,y_mm,z_mm,yaw_deg``; arms:
    ``index,x_mm,y_mm,z_mm,a_deg,b_deg,c_deg`` (KUKA A, B, C, ``R = Rz(A) Ry(B) Rx(C)``).
    """
    dof = plan["robot"]["dof"]
    header = ["index", "x_mm", "y_mm", "z_mm"] + (["yaw_deg"] if dof == 4 else ["a_deg", "b_deg", "c_deg"])
    lines = [",".join(header)]
    for p in plan["poses"]:
        angles = [p["yaw_deg"]] if dof == 4 else p["abc_deg"]
        cells = [
            str(p["index"]),
            *(f"{p[k]:.4f}" for k in ("x_mm", "y_mm", "z_mm")),
            *(f"{a:.6f}" for a in angles),
        ]
        lines.append(",".join(cells))
    return "\n".join(lines) + "\n"


def summary(plan: dict) -> str:
    """A few lines for stderr: how many poses, the predicted error, against random poses."""
    pred = plan["predicted"]
    chk = plan["checks"]
    c = chk["candidates"]
    rot = ", ".join(f"{v:.3f}" for v in pred["rot_sigma_deg"])
    trans = ", ".join(f"{v:.2f}" for v in pred["trans_sigma_mm"])
    lines = [
        f"{len(plan['poses'])} poses planned ({plan['robot']['type']}, {plan['configuration']}) from "
        f"{c['usable']} usable of {c['drawn']} candidates ({c['not_in_view']} not in full view, "
        f"{c['view_angle']} too oblique)",
        f"predicted 1-sigma of {pred['name']}: rot [{rot}] deg, trans [{trans}] mm",
    ]
    base = pred.get("random_baseline")
    if base:
        norm = float(np.linalg.norm(pred["trans_sigma_mm"]))
        lines.append(
            f"  vs {base['n_poses']} random poses: trans [{', '.join(f'{v:.2f}' for v in base['trans_sigma_mm'])}] "
            f"mm (norm {norm:.2f} vs {float(np.linalg.norm(base['trans_sigma_mm'])):.2f} mm)"
        )
    crlb = pred.get("pose_pair_crlb")
    if crlb:
        lines.append(
            f"Cramer-Rao bound of {crlb['name']} from these poses' pose pairs: {crlb['rot_deg']:.4f} deg, "
            f"{crlb['trans_mm']:.3f} mm (RMS error of the best estimator without corners)"
        )
    sol = chk["solvability"]
    lines.append(f"solvable: smallest relative singular value {sol['smallest_relative_sv']:.3g}")
    return "\n".join(lines)
