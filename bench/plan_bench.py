"""Planned against random calibration motion in simulation: the first paper's comparison, measured here.

4-DOF eye-to-hand (sample scenario e2h_parallel4). For every seed, the
simulator's random stops and `handeye plan`'s poses are both simulated at
the pose level (robot noise as the scenario states, corners with
``observe_corners`` noise, PnP) and solved the same way: Kronecker with the
vertical correction, the height from the scenario's constraints.
"""

from __future__ import annotations

import dataclasses
import statistics
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

#: Seeds of the comparison.
SEEDS = range(10)
#: Longest pose sequence tried when counting the poses needed, and the fixed count compared.
MAX_POSES, FIXED_POSES = 30, 15
#: The accuracy to reach: X rotation error (deg) and translation error (mm) both below.
TARGET_DEG, TARGET_MM = 0.1, 1.0


def _observe(sc, base_T_flange: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Reported robot poses and cam0's PnP board poses for the true flange poses ``base_T_flange``."""
    from handeye_cli.core import simulate as sim

    robot = dataclasses.replace(sc.robot, poses=base_T_flange, n_poses=len(base_T_flange))
    session = sim.simulate_session(dataclasses.replace(sc, robot=robot), rng)
    P = np.stack([sim.reported_pose_at(session, f.stamp_ns) for f in session.frames])
    C = np.stack(
        [sim.observe_corners(session, f, sc.cameras[0], rng)["cam_T_target"] for f in session.frames]
    )
    return P, C


def _errors(sc, P: np.ndarray, C: np.ndarray, constraint) -> tuple[float, float]:
    """X rotation (deg) and translation (mm) error of the Kronecker + vertical solve; inf if it fails."""
    from handeye_cli.core import se3
    from handeye_cli.core.solve import solve
    from handeye_cli.errors import HandeyeError

    try:
        X = solve(P, C, sc.configuration, constraints=constraint, dof=4).X
    except HandeyeError:  # too few poses to determine X: not reached
        return float("inf"), float("inf")
    rot = float(np.rad2deg(se3.rotation_distance(X[:3, :3], sc.X[:3, :3])))
    return rot, float(1e3 * np.linalg.norm(X[:3, 3] - sc.X[:3, 3]))


def _needed(sc, P: np.ndarray, C: np.ndarray, constraint) -> int | None:
    """The fewest first poses from which on every longer prefix meets the target, or None."""
    needed = None
    for n in range(len(P), 2, -1):  # from the whole sequence down to the first failure
        rot, trans = _errors(sc, P[:n], C[:n], constraint)
        if not (rot < TARGET_DEG and trans < TARGET_MM):
            break
        needed = n
    return needed


def _fmt_needed(values: list[int | None]) -> str:
    reached = [v for v in values if v is not None]
    # an unreached seed counts as more than the sequence for the median
    median = statistics.median([MAX_POSES + 1 if v is None else v for v in values])
    median_text = f"> {MAX_POSES}" if median > MAX_POSES else f"{median:g}"
    span = f"{min(reached)} to {max(reached)}" if reached else "-"
    return f"{median_text} | {span} | {len(reached)}/{len(values)}"


def bench_plan() -> None:
    """Print the Markdown table: poses needed for the target accuracy and the error with 15 poses."""
    from handeye_cli.convert import scenario_from_dict
    from handeye_cli.core import plan as planner
    from handeye_cli.core import simulate as sim
    from handeye_cli.core.solve import VerticalConstraint
    from handeye_cli.io.artefact import read_artefact

    doc = read_artefact(ROOT / "sample_data/e2h_parallel4/scenario.yaml", "scenario")
    sc = scenario_from_dict(doc, "scenario.yaml")
    constraint = VerticalConstraint(**doc["constraints"])
    er = sc.errors
    noise = planner.PlanNoise(
        corner_sigma_px=er.corner_noise_px, robot_sigma_m=er.robot_noise_m, robot_sigma_rad=er.robot_noise_rad
    )
    rows: dict[str, dict[str, list]] = {
        m: {"needed": [], "rot": [], "trans": [], "sigma": []} for m in ("random", "planned")
    }
    for seed in SEEDS:
        long_sc = dataclasses.replace(sc, robot=dataclasses.replace(sc.robot, n_poses=MAX_POSES))
        # the first 15 of the random sequence are the 15 stops `handeye simulate --seed` draws
        random_poses = sim.robot_stops(long_sc, np.random.default_rng([seed, 0]))
        sequences = {
            "random": (random_poses, random_poses[:FIXED_POSES]),
            "planned": tuple(
                planner.plan_poses(
                    sc, n, np.random.default_rng([seed, 1]), noise, constraint=constraint
                ).base_T_flange
                for n in (MAX_POSES, FIXED_POSES)
            ),
        }
        for motion, (sequence, fixed) in sequences.items():
            P, C = _observe(sc, sequence, np.random.default_rng([seed, 2]))
            rows[motion]["needed"].append(_needed(sc, P, C, constraint))
            P, C = _observe(sc, fixed, np.random.default_rng([seed, 3]))
            rot, trans = _errors(sc, P, C, constraint)
            rows[motion]["rot"].append(rot)
            rows[motion]["trans"].append(trans)
            cov = planner.predicted_covariance(sc, fixed, noise, dof=4, constraint=constraint)
            rows[motion]["sigma"].append(1e3 * float(np.sqrt(np.trace(cov[3:6, 3:6]))))

    print("## Planned against random motion, 4-DOF eye-to-hand (sample scenario e2h_parallel4, simulated:")
    print(
        f"## {er.corner_noise_px:g} px corners, {1e3 * er.robot_noise_m:g} mm / "
        f"{np.rad2deg(er.robot_noise_rad):g} deg robot; Kronecker + vertical correction; {len(SEEDS)} seeds)\n"
    )
    print(
        f"| motion | poses from which X error stays < {TARGET_MM:g} mm and < {TARGET_DEG:g} deg (median) | range | "
        f"reached within {MAX_POSES} | X rot error, {FIXED_POSES} poses (deg, median) | "
        f"X trans error, {FIXED_POSES} poses (mm, median) | predicted refined X trans 1-sigma, "
        f"{FIXED_POSES} poses (mm, median) |"
    )
    print("|---|---|---|---|---|---|---|")
    for motion, r in rows.items():
        print(
            f"| {motion} | {_fmt_needed(r['needed'])} | {statistics.median(r['rot']):.3f} | "
            f"{statistics.median(r['trans']):.2f} | {statistics.median(r['sigma']):.2f} |"
        )
    print()


if __name__ == "__main__":
    bench_plan()
