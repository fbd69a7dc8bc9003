"""`make bench`: every solver's error against the Cramer-Rao bound, per robot family (issue 11).

For each family (6-DOF eye-in-hand and eye-to-hand, 4-DOF eye-to-hand and
eye-in-hand with the height given to 1 mm, 6-DOF eye-in-hand with 5 % gross
outliers after `filter`'s RANSAC), 10, 20 and 50 poses and ``BENCH_CRLB_SEEDS``
seeds (default :data:`SEEDS`): pose-level Gaussian noise of known sigmas (camera 0.05 deg /
0.5 mm, robot 0.02 deg / 0.2 mm per axis), the bound of that noise at the true
geometry (:func:`handeye_cli.core.solve.crlb.cramer_rao_bound`), and for the
default (`handeye solve`'s own pose-pair path), every linear solver of ours and
every OpenCV method on the same pairs, the ratio

    median over seeds of |error of X|  /  median over seeds of the median |error| at the bound

(the median norm of a Gaussian of the bound's 3x3 block, sampled), rotation and
translation. "default, per seed" is the steadier statistic
``sqrt(mean over seeds of e^T B^-1 e / 3)`` per block, each seed's error in units
of its own bound ``B`` (1 for an efficient estimator, whatever the geometry of
each draw). NEES is the default's mean ``e^T C^-1 e / 12`` over seeds (1 is right).
With gross outliers the bound is that of the clean poses: a camera pose off by degrees says nothing
about X, so no estimator, even one told which poses are bad, can do better.

The realistic table (:func:`bench_crlb_realistic`) simulates whole sessions of the sample scenarios
(0.3 px corners through PnP); its bound is at the pose set's PnP covariances, with the robot's degrees
of freedom as `solve` finds them in the motion and, on 4-DOF, the height given with its sigma (drawn
with it, as the pose-level table does).
Run alone: ``python bench/bench_crlb.py``.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

#: Seeds per cell. The median statistic of an efficient estimator scatters: above 1.1x in 11 % of cells
#: at 40 seeds, 3 % at 100 (docs/solvers.md#how-the-bound-is-benchmarked); the per-seed one in 6 % and 0.6 %.
SEEDS = 100
NOISE = {
    "cam_rot_noise_deg": 0.05,
    "cam_trans_noise_mm": 0.5,
    "robot_rot_noise_deg": 0.02,
    "robot_trans_noise_mm": 0.2,
}
SIGMAS = {"cam_sigma_deg": 0.05, "cam_sigma_mm": 0.5, "robot_sigma_deg": 0.02, "robot_sigma_mm": 0.2}
HEIGHT_SIGMA_M = 1e-3
#: sylvester (augmented Lagrangian + CG) costs 2 s a case here, more than the rest together:
#: BENCH_CRLB_SYLVESTER=1 adds it.
OURS = ("kronecker", "tsai", "park", "horaud", "andreff", "daniilidis", "shah", "li") + (
    ("sylvester",) if os.environ.get("BENCH_CRLB_SYLVESTER") == "1" else ()
)
OPENCV = ("tsai", "park", "horaud", "andreff", "daniilidis")
FAMILIES = (
    ("6-DOF eye-in-hand", "eye_in_hand", 6, False),
    ("6-DOF eye-to-hand", "eye_to_hand", 6, False),
    ("4-DOF eye-to-hand, height given", "eye_to_hand", 4, False),
    ("4-DOF eye-in-hand, height given", "eye_in_hand", 4, False),
    ("6-DOF eye-in-hand, 5 % gross outliers, after filter", "eye_in_hand", 6, True),
)


def _x_error(X, X_true) -> tuple[float, float]:
    from handeye_cli.core import se3

    return float(np.degrees(se3.rotation_distance(X[:3, :3], X_true[:3, :3]))), float(
        1e3 * np.linalg.norm(X[:3, 3] - X_true[:3, 3])
    )


def _bound_medians(cov: np.ndarray, rng: np.random.Generator) -> tuple[float, float]:
    """Median norm of X's rotation (deg) and translation (mm) error of a Gaussian of the bound."""
    out = []
    for sl, unit in ((slice(0, 3), np.degrees(1.0)), (slice(3, 6), 1e3)):
        z = rng.multivariate_normal(np.zeros(3), cov[sl, sl], size=4000)
        out.append(float(unit * np.median(np.linalg.norm(z, axis=1))))
    return out[0], out[1]


def _gross(rng, C: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """5 % of the camera poses (at least one) off by 2-5 deg and 10-30 mm in random directions."""
    from handeye_cli.core import se3

    C = C.copy()
    n_bad = max(1, round(0.05 * len(C)))
    bad = rng.choice(len(C), size=n_bad, replace=False)
    for i in bad:
        axis = rng.normal(size=3)
        d = rng.normal(size=3)
        rot = np.radians(rng.uniform(2, 5)) * axis / np.linalg.norm(axis)
        C[i] = C[i] @ se3.make_T(se3.matrix_from_rotvec(rot), rng.uniform(0.01, 0.03) * d / np.linalg.norm(d))
    return C, bad


def _default(P, C, cfg, constraint):
    """`handeye solve` on pose pairs: Kronecker, then the stage's own refinement with its defaults."""
    from handeye_cli.core.solve import solve
    from handeye_cli.stages.solve import SolveOptions
    from handeye_cli.stages.solve_refine import refine_pose_pairs

    start = solve(P, C, cfg, constraints=constraint)
    arrays = SimpleNamespace(
        base_T_flange=P, cam_T_target=C, configuration=cfg, cov_cam_T_target=None, indices=list(range(len(P)))
    )
    out = refine_pose_pairs(arrays, start, SolveOptions(), constraint)
    cov = np.zeros((12, 12))
    cov[:6, :6], cov[6:, 6:] = out["sigmas"][0]["covariance"], out["sigmas"][1]["covariance"]
    return out["X"], out["Y"], cov


def _case(family, n: int, seed: int) -> dict:
    from handeye_cli.core import se3
    from handeye_cli.core.filter.ransac import ransac_frames
    from handeye_cli.core.solve import VerticalConstraint, solve
    from handeye_cli.core.solve.crlb import cramer_rao_bound
    from handeye_cli.core.solve.opencv import opencv_hand_eye
    from handeye_cli.model import Configuration
    from tests.core.synth import make_scene

    _, cfg_name, dof, outliers = family
    cfg = Configuration(cfg_name)
    rng = np.random.default_rng(1000 * n + seed)
    sc = make_scene(rng, cfg, n=n, dof=dof, **NOISE)
    truth = make_scene(np.random.default_rng(1000 * n + seed), cfg, n=n, dof=dof)
    constraint = None
    if dof == 4:
        key = "target_height_m" if cfg is Configuration.eye_to_hand else "target_z_in_base_m"
        value = getattr(sc, key) + HEIGHT_SIGMA_M * rng.normal()
        constraint = VerticalConstraint(**{key: value, "sigma_m": HEIGHT_SIGMA_M})
    P, C = sc.base_T_flange, sc.cam_T_target
    clean = np.ones(n, dtype=bool)
    if outliers:
        C, bad = _gross(rng, C)
        clean[bad] = False
        keep = ransac_frames(P, C, cfg, rng=np.random.default_rng(seed), dof=dof).inliers
        P, C = P[keep], C[keep]
    # a gross outlier's camera pose says nothing about X: the bound is that of the clean poses (what an
    # estimator told which poses are bad could reach), not of all n as if every one were clean
    bound = cramer_rao_bound(
        truth.base_T_flange[clean],
        truth.cam_T_target[clean],
        cfg,
        truth.X,
        truth.Y,
        dof=dof,
        constraint=constraint,
        **SIGMAS,
    )
    row: dict = {"bound": _bound_medians(bound.covariance, rng)}
    t0 = time.perf_counter()
    X, Y, cov = _default(P, C, cfg, constraint)
    row["time_s"] = time.perf_counter() - t0
    row["default"] = _x_error(X, sc.X)
    e = np.concatenate(
        [
            se3.rotvec_from_matrix(X[:3, :3] @ sc.X[:3, :3].T),
            X[:3, 3] - sc.X[:3, 3],
            se3.rotvec_from_matrix(Y[:3, :3] @ sc.Y[:3, :3].T),
            Y[:3, 3] - sc.Y[:3, 3],
        ]
    )
    row["nees"] = float(e @ np.linalg.solve(cov, e)) / 12.0
    # X's error in units of this seed's own bound, per block: 1 on average for an efficient estimator
    row["efficiency"] = _efficiency(X, sc.X, bound.covariance)
    for m in OURS:
        try:
            row[m] = _x_error(solve(P, C, cfg, solver=m, constraints=constraint).X, sc.X)
        except Exception:  # refused (a 4-DOF robot for a 6-DOF solver): reported as such
            row[m] = None
    for m in OPENCV:
        try:
            Xo = opencv_hand_eye(P, C, cfg, m)
            row["cv_" + m] = _x_error(Xo, sc.X) if np.all(np.isfinite(Xo)) else (np.nan, np.nan)
        except Exception:
            row["cv_" + m] = (np.nan, np.nan)
    return row


def _normalised(rows: list[dict]) -> str:
    """``sqrt(mean over seeds of e^T B^-1 e / 3)`` of the default, rotation / translation (B: the seed's bound)."""
    rot, trans = np.sqrt(np.mean([r["efficiency"] for r in rows], axis=0))
    return f"{rot:.2f} / {trans:.2f}"


def _ratio(rows: list[dict], key: str) -> str:
    vals = [r[key] for r in rows]
    if any(v is None for v in vals):
        return "refused"
    err = np.array(vals, dtype=float)
    if np.any(~np.isfinite(err)):
        return "NaN"
    bound = np.median([r["bound"] for r in rows], axis=0)
    rot, trans = np.median(err, axis=0) / bound
    return f"{rot:.2f} / {trans:.2f}"


#: Sessions of the sample scenarios through `simulate` (0.3 px corners through PnP, robot 0.2 mm / 0.02 deg).
REALISTIC = (
    ("6-DOF eye-in-hand (sample eih_arm6_stereo)", "eih_arm6_stereo"),
    ("4-DOF eye-to-hand, height given (sample e2h_parallel4)", "e2h_parallel4"),
)
#: Seeds per realistic cell (each simulates a session: about 1 s).
REALISTIC_SEEDS = 40


def _efficiency(X, X_true, bound_cov) -> list[float]:
    from handeye_cli.core import se3

    e = np.r_[se3.rotvec_from_matrix(X[:3, :3] @ X_true[:3, :3].T), X[:3, 3] - X_true[:3, 3]]
    return [
        float(e[sl] @ np.linalg.solve(bound_cov[sl, sl], e[sl])) / 3.0 for sl in (slice(0, 3), slice(3, 6))
    ]


def _sibling(name: str):
    """``bench/<name>.py`` loaded by file (from the tests, ``bench`` is the folder, not bench.py)."""
    import importlib.util

    key = f"_handeye_bench_{name}"
    if key not in sys.modules:
        spec = importlib.util.spec_from_file_location(key, Path(__file__).with_name(f"{name}.py"))
        assert spec is not None and spec.loader is not None
        module = importlib.util.module_from_spec(spec)
        sys.modules[key] = module
        spec.loader.exec_module(module)
    return sys.modules[key]


def _realistic_case(scenario: str, n: int, seed: int) -> dict:
    """One simulated session: the default on the bare pose pairs (a table from another tool) and with the pose
    set's PnP covariances, against the bound of those covariances (a plug-in bound at the measured poses)."""
    from dataclasses import replace

    from handeye_cli.core.solve import VerticalConstraint, solve
    from handeye_cli.core.solve.crlb import cramer_rao_bound
    from handeye_cli.core.solve.opencv import opencv_hand_eye
    from handeye_cli.stages.solve import SolveOptions
    from handeye_cli.stages.solve_refine import refine_pose_pairs

    a, X_true, Y_true, constraints = _sibling("bench")._poses(scenario, n, seed=seed, covariances=True)
    # the height and its sigma, not target_flat: the bound's model has Y's rotation free
    given = {k: v for k, v in (constraints or {}).items() if k != "target_flat"}
    constraint = VerticalConstraint(**given) if given else None
    P, C, cfg = a.base_T_flange, a.cam_T_target, a.configuration
    start = solve(P, C, cfg, constraints=constraint)
    # the robot's degrees of freedom as `solve` decides them from the motion: a 6-DOF arm's pose set may
    # carry a height too (eih_arm6_stereo: the board on the table), which only a 4-DOF model uses
    dof = start.dof
    constraint = constraint if dof == 4 else None
    if constraint is not None:
        # the scenario's height is the truth exactly: given so, the estimate would beat a bound that counts
        # it as a measurement of its sigma; draw it with that sigma, as the pose-level table does
        key = constraint.given()[0]
        noisy = getattr(constraint, key) + constraint.sigma_m * np.random.default_rng(10_000 + seed).normal()
        constraint = replace(constraint, **{key: noisy})
        start = solve(P, C, cfg, constraints=constraint)
    bound = cramer_rao_bound(
        P, C, cfg, X_true, Y_true, robot_sigma_deg=0.02, robot_sigma_mm=0.2,
        cam_covariances=a.cov_cam_T_target, dof=dof, constraint=constraint,
    )  # fmt: skip
    row: dict = {"bound": _bound_medians(bound.covariance, np.random.default_rng(seed))}
    for key, arrays in (("table", replace(a, cov_cam_T_target=None)), ("covariances", a)):
        X = refine_pose_pairs(arrays, start, SolveOptions(), constraint)["X"]
        row[key] = _x_error(X, X_true)
        row[key + "_eff"] = _efficiency(X, X_true, bound.covariance)
    row["kronecker"] = _x_error(start.X, X_true)
    best = []
    for m in OPENCV:
        Xo = opencv_hand_eye(P, C, cfg, m)
        best.append(_x_error(Xo, X_true) if np.all(np.isfinite(Xo)) else (np.inf, np.inf))
    row["opencv_best"] = min(best)
    return row


def bench_crlb_realistic(seeds: int | None = None, sizes=(10, 20, 50)) -> None:
    seeds = seeds or int(os.environ.get("BENCH_CRLB_SEEDS", str(REALISTIC_SEEDS)))
    print(f"## The same with realistic noise: `simulate` sessions, 0.3 px corners through PnP, {seeds} seeds")
    print(
        "## (bound: the pose set's PnP covariances; table = pose pairs without them, as from another tool)\n"
    )
    cols = ["family", "poses", "default, table", "per seed", "default, with covariances", "per seed"]
    cols += ["kronecker", "best OpenCV (by rotation)"]
    print("| " + " | ".join(cols) + " |")
    print("|" + "---|" * len(cols))
    for label, scenario in REALISTIC:
        for n in sizes:
            rows = [_realistic_case(scenario, n, s) for s in range(seeds)]
            cells = [label, str(n)]
            for key in ("table", "covariances"):
                rot, trans = np.sqrt(np.mean([r[key + "_eff"] for r in rows], axis=0))
                cells += [_ratio(rows, key), f"{rot:.2f} / {trans:.2f}"]
            cells += [_ratio(rows, "kronecker"), _ratio(rows, "opencv_best")]
            print("| " + " | ".join(cells) + " |", flush=True)
    print()


def bench_crlb(seeds: int | None = None, sizes=(10, 20, 50)) -> None:
    seeds = seeds or int(os.environ.get("BENCH_CRLB_SEEDS", str(SEEDS)))
    print(f"## Error of X / Cramer-Rao bound (rotation / translation), median over {seeds} seeds")
    print(
        "## (camera 0.05 deg / 0.5 mm, robot 0.02 deg / 0.2 mm per axis; default = `handeye solve` on pose pairs)\n"
    )
    cols = ["family", "poses", "default", "default, per seed", "NEES/12", "default s", *OURS]
    cols += [f"OpenCV {m}" for m in OPENCV]
    print("| " + " | ".join(cols) + " |")
    print("|" + "---|" * len(cols))
    for family in FAMILIES:
        for n in sizes:
            rows = [_case(family, n, s) for s in range(seeds)]
            cells = [family[0], str(n), _ratio(rows, "default"), _normalised(rows)]
            cells.append(f"{np.mean([r['nees'] for r in rows]):.2f}")
            cells.append(f"{np.median([r['time_s'] for r in rows]):.3f}")
            cells += [_ratio(rows, m) for m in OURS] + [_ratio(rows, "cv_" + m) for m in OPENCV]
            print("| " + " | ".join(cells) + " |", flush=True)
    print()
    bench_crlb_realistic()


if __name__ == "__main__":
    bench_crlb()
