"""Maximum-likelihood refinement of X and Y from pose pairs (docs/solvers.md#pose-pairs-only).

The errors-in-variables model: camera poses ``C_i`` with Gaussian noise (per-axis
sigmas, or a 6x6 covariance per pose over the right perturbation ``[rotvec, t]``,
``cov_cam_T_target`` of PnP), reported robot poses ``P_i`` with Gaussian noise
(``[w, d]`` in base, a left perturbation; x, y, z and yaw on a 4-DOF robot), and
on 4-DOF the known height with its own sigma. The residual of pose i is

    e_i = log(inv(C_i) C_pred_i),   C_pred_i = inv(X) P_i Y  or  inv(P_i X) Y     ([rotvec, t])

The robot's noise is not estimated pose by pose (6 unknowns per pose): it is
propagated into the covariance of the residual it moves,

    S_i = Sigma_C,i + J_P,i Sigma_P J_P,i^T,     J_P,i = d e_i / d (robot correction of pose i)

so the unknowns are only X and Y (12). Minimising ``sum_i e_i^T inv(S_i) e_i``
(plus the height row) is the profile likelihood of the full model, with every
robot correction eliminated in closed form: to first order it is the same estimate
and the same covariance as the joint refinement over ``12 + 6 N`` parameters, at
the cost of a 12-parameter Gauss-Newton step. The Jacobians are analytic
(adjoints of the chain; :func:`linearise`).

Noise from the data (``estimate_noise``): the covariance ``S_i`` is linear in the
variance components (one factor on the given camera covariances, or the camera's
variances in its own frame, ``cam_model``: tilt about x, y and roll about the optical
axis, lateral and depth translation, or one rotation and one translation variance;
and the robot's), which are re-estimated every
iteration by Foerstner's rule ``theta_k <- theta_k Omega_k / r_k`` with
``Omega_k = e^T P S_k P e`` and ``r_k = trace(R S_k)``, ``R = P - P J inv(N) J^T P``
(:func:`update_components`).

Robust: with a loss other than ``linear`` each pose gets an iteratively reweighted
weight from its whitened residual ``|L_i^-1 e_i| / sqrt(6)`` in units of the
data's own scale (the median of those norms over its Gaussian value): the loss bends at
``f_scale`` scales, and a pose beyond ``OUTLIER_FACTOR * f_scale`` gets weight 0
(a gross outlier is dropped, not averaged in).

The covariance of X and Y is ``inv(N)``, ``N = sum_i w_i J_i^T inv(S_i) J_i`` (plus the
height row), left perturbations ``R = exp(dr) R_hat``, ``t = t_hat + dt``; with
``covariance="model_or_jackknife"`` it is scaled up to the linearised block jackknife's
where that is larger (:func:`jackknife_covariance`: poses sharing errors with their neighbours).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from handeye_cli.core import se3
from handeye_cli.core.chain import perturb
from handeye_cli.core.names import Configuration
from handeye_cli.core.solve import axis_sigmas
from handeye_cli.core.solve.crlb import PairProblem, whitening  # noqa: F401 (re-exported)
from handeye_cli.core.solve.refine_model import (  # noqa: F401 (re-exported)
    _CAM_GROUPS,
    CAM_MODELS,
    MIN_SIGMA_FRACTION,
    OUTLIER_FACTOR,
    Linearised,
    _components,
    component_terms,
    component_terms_factored,
    data_covariance,
    height_row,
    jackknife_blocks,
    jackknife_covariance,
    jackknife_factor,
    jackknife_spread,
    linearise,
    normal_equations,
    residual_covariance,
    residual_poses,
    robust_weights,
    robust_weights_of_norms,
    sandwich_covariance,
    spd_inverse,
    update_components,
    weighted_cost,
    weighted_products,
    whitened_norms,
)
from handeye_cli.core.solve.vertical import VerticalConstraint

if TYPE_CHECKING:
    from handeye_cli.core.solve.variance import ComponentEstimate
from handeye_cli.errors import InputError, UnsolvableError

LOSSES: tuple[str, ...] = ("linear", "soft_l1", "huber", "cauchy")

#: Default bend of the robust loss, in MAD scales of the per-pose RMS whitened residual: 2.0 is a
#: chi-square(6) of 24, p = 5e-4 for a pose of the model.
F_SCALE = 2.0
#: Gauss-Newton stops when every parameter moves by less than this fraction of its sigma.
STEP_RTOL = 1e-6
#: With the noise estimated, X and Y have settled when they move by less than this fraction of their sigma
#: between iterations and their sigmas change by less than this fraction.
SETTLED_FRACTION = 0.01
MAX_ITERATIONS = 100
#: Larger sets start from this many evenly spaced poses (iterated to convergence, noise and weights with
#: them), then take at most ``FULL_ITERATIONS`` Gauss-Newton steps on every pose: a step over 100,000 poses
#: is a second, and 20 to 100 of them (the variance components converge linearly) would be minutes.
SUBSAMPLE_POSES = 3000
FULL_ITERATIONS = 4
#: ... stopping when X and Y move by less than this fraction of their sigma (and the sigmas change by less).
FULL_SETTLED_FRACTION = 0.05
#: Up to this many poses the data's covariance is the block jackknife's, beyond it the block sandwich's
#: (:func:`data_covariance`; docs/large-sets.md#the-reported-covariance).
SANDWICH_MIN_POSES = 1000
#: Blocks of consecutive poses in the jackknife covariance: the mean ratio over 12 parameters from 20 blocks
#: has a relative sd of sqrt(2 / (19 * 12)) = 0.09, so a model that holds is inflated by little.
JACKKNIFE_BLOCKS = 20


@dataclass(frozen=True, eq=False)
class RefineResult:
    """Outcome of :func:`refine`.

    Attributes
    ----------
    X, Y : ndarray, shape (4, 4)
        As in :class:`handeye_cli.core.solve.HandEyeResult`, metres.
    covariance : ndarray, shape (12, 12)
        Of ``[dr_X (rad), dt_X (m), dr_Y (rad), dt_Y (m)]``, left perturbations.
    sigma_X_deg, sigma_X_mm, sigma_Y_deg, sigma_Y_mm : ndarray, shape (3,)
        1-sigma per axis of the left frame of X and of Y.
    robot_corrections : ndarray, shape (N, 6)
        ``[w (rad), d (m)]`` per pose, in base (the best estimate given X and Y);
        ``w = (0, 0, yaw)`` on 4-DOF.
    weights : ndarray, shape (N,)
        Robust weight of each pose (1 without a robust loss; 0: dropped as an outlier).
    diagnostics : dict
        ``cost``, ``iterations``, ``status``, ``chi2_per_dof``, ``loss``, ``f_scale``,
        ``robust_scale``, ``n_downweighted``, ``n_dropped``, ``dof``, ``constraint``.
    noise : ComponentEstimate or None
        The variance components with ``estimate_noise`` (groups ``cam_scale``, or ``cam_rad`` and
        ``cam_m``, or ``cam_rad_tilt``, ``cam_rad_roll``, ``cam_m_lateral``, ``cam_m_depth``;
        ``robot_rad``, ``robot_m``), else None.
    """

    X: np.ndarray
    Y: np.ndarray
    covariance: np.ndarray
    sigma_X_deg: np.ndarray
    sigma_X_mm: np.ndarray
    sigma_Y_deg: np.ndarray
    sigma_Y_mm: np.ndarray
    robot_corrections: np.ndarray
    diagnostics: dict[str, Any]
    noise: ComponentEstimate | None = None
    weights: np.ndarray | None = None


def _covariance(Q: dict[str, np.ndarray], theta: dict[str, float]) -> np.ndarray:
    S = sum(theta[g] ** 2 * Q[g] for g in Q)
    return np.asarray(0.5 * (S + np.swapaxes(S, 1, 2)))


_normal = normal_equations
_cost = weighted_cost


def _check(
    loss: str, dof: int, f_scale: float, sigmas: dict[str, float], constraint: VerticalConstraint | None
) -> tuple[VerticalConstraint | None, str | None]:
    if loss not in LOSSES:
        raise InputError(f"loss: expected one of {', '.join(LOSSES)}, got {loss!r}")
    if dof not in (4, 6):
        raise InputError(f"dof: expected 4 or 6, got {dof!r}")
    for name, value in {**sigmas, "f_scale": f_scale}.items():
        if not (np.isfinite(value) and value > 0):
            raise InputError(f"{name}: expected a positive number, got {value}")
    if dof == 4:
        constraint = constraint or VerticalConstraint()
        if not constraint.given() or not constraint.sigma_m:
            raise InputError("4-DOF refinement needs the height and its sigma (e.g. --constraint-sigma-mm)")
        return constraint, constraint.given()[0]
    return constraint, None


def _given(
    per_pose: bool,
    cam_model: str,
    cam_sigma_deg: float,
    cam_sigma_mm: float,
    robot_sigma_deg: float,
    robot_sigma_mm: float,
) -> dict[str, float]:
    start = {0: np.radians(cam_sigma_deg), 3: cam_sigma_mm / 1e3}
    given = {"cam_scale": 1.0} if per_pose else {g: start[k] for g, k, _ in _CAM_GROUPS[cam_model]}
    given.update({"robot_rad": np.radians(robot_sigma_deg), "robot_m": robot_sigma_mm / 1e3})
    return given


class _Solver:
    """The iteration state of :func:`refine`: X, Y, the sigmas and the robust weights, updated together."""

    def __init__(  # noqa: PLR0913 (the iteration's whole state)
        self,
        P: np.ndarray,
        C: np.ndarray,
        configuration: Configuration,
        X0: np.ndarray,
        Y0: np.ndarray,
        dof: int,
        constraint: VerticalConstraint | None,
        source: str | None,
        cam_cov: np.ndarray | None,
        loss: str,
        f_scale: float,
        cam_model: str,
    ) -> None:
        self.P, self.C_inv, self.cfg, self.cam_R = P, se3.invert_T(C), configuration, C[:, :3, :3]
        self.X, self.Y, self.dof, self.constraint, self.source = X0, Y0, dof, constraint, source
        self.cam_cov, self.loss, self.f_scale, self.cam_model = cam_cov, loss, f_scale, cam_model
        self.theta: dict[str, float] = {}
        self.w = np.ones(P.shape[0])
        self.scale = 1.0
        self.lam = 1e-6
        self.at: tuple[np.ndarray, np.ndarray, tuple[np.ndarray, np.ndarray]] | None = None  # X, Y, (E, e)

    def linearise(self, near: Linearised | None = None) -> Linearised:
        """The residuals and Jacobians at the current X and Y. ``near``: a linearisation at a point less than
        ``FULL_SETTLED_FRACTION`` sigma away, whose Jacobians are kept (they change by that step over the
        lever arms, parts per million), with the residuals the last step formed here."""
        # the residuals at the current X and Y when the last step computed them (a pass over the poses fewer)
        at = self.at if self.at is not None and self.at[0] is self.X and self.at[1] is self.Y else None
        if near is not None and at is not None:
            h, g = (
                height_row(self.constraint, self.source or "", self.P, self.X, self.Y)
                if self.dof == 4
                else (None, None)
            )
            return Linearised(e=at[2][1], J=near.J, J_P=near.J_P, height=h, height_grad=g)
        return linearise(
            self.P, self.C_inv, self.cfg, self.X, self.Y, self.dof, self.constraint, self.source,
            E_e=None if at is None else at[2],
        )  # fmt: skip

    def weigh(self, lin: Linearised) -> np.ndarray:
        """The residuals' inverse covariances at the current sigmas; sets the robust weights from them."""
        Pw = spd_inverse(
            residual_covariance(lin, self.cam_cov, self.cam_model, self.dof, self.cam_R, self.theta)
        )
        self.w, self.scale = robust_weights_of_norms(whitened_norms(lin.e, Pw), 6, self.loss, self.f_scale)
        return Pw

    def step(self, lin: Linearised, Pw: np.ndarray, N: np.ndarray, b: np.ndarray, N_inv: np.ndarray) -> float:
        """One Levenberg-Marquardt step at fixed weights; returns the largest move over its sigma."""
        cost0 = _cost(lin.e, Pw, self.w, lin.height)
        D = np.diag(np.diag(N))
        delta = np.zeros(12)
        sd = np.sqrt(np.abs(np.diag(N_inv)))
        sd = np.where(sd > 0, sd, 1.0)
        for _ in range(30):
            try:
                delta = -np.linalg.solve(N + self.lam * D, b)
            except np.linalg.LinAlgError:
                delta = np.zeros(12)
            X, Y = perturb(self.X, delta[:6]), perturb(self.Y, delta[6:])
            E, e = residual_poses(self.C_inv, self.cfg, X, Y, self.P)
            h = height_row(self.constraint, self.source or "", self.P, X, Y)[0] if self.dof == 4 else None
            # a move below STEP_RTOL of its sigma is taken whatever the cost: its change is round-off (a
            # noise-free set at its optimum), and damping it again and again would only repeat the pass
            tiny = float(np.max(np.abs(delta) / sd)) < STEP_RTOL
            if tiny or _cost(e, Pw, self.w, h) <= cost0 or not np.any(delta):
                self.X, self.Y, self.lam = X, Y, max(self.lam / 10.0, 1e-12)
                self.at = (X, Y, (E, e))
                break
            self.lam *= 10.0
        else:
            delta = np.zeros(12)
        return float(np.max(np.abs(delta) / sd))


def _subsample(n: int) -> np.ndarray | None:
    """Evenly spaced poses for the start of a large set (every part of a stream), or None when small."""
    if n <= SUBSAMPLE_POSES:
        return None
    return np.unique(np.linspace(0, n - 1, SUBSAMPLE_POSES).round().astype(int))


def _continue_from(s: _Solver, start: RefineResult, given: dict[str, float]) -> set[str]:
    """Start the solver at the subsample's X, Y and noise; the components frozen there stay frozen."""
    s.X, s.Y = start.X, start.Y
    if start.noise is None:
        return set()
    s.theta = dict(start.noise.sigmas)
    estimated = start.noise.estimated
    return {g for g, v in s.theta.items() if v != given[g] and not estimated[g]}


def refine(
    base_T_flange: np.ndarray,
    cam_T_target: np.ndarray,
    configuration: Configuration,
    X0: np.ndarray,
    Y0: np.ndarray,
    *,
    cam_sigma_deg: float,
    cam_sigma_mm: float,
    robot_sigma_deg: float,
    robot_sigma_mm: float,
    dof: int = 6,
    constraint: VerticalConstraint | None = None,
    loss: str = "linear",
    f_scale: float = F_SCALE,
    cam_covariances: np.ndarray | None = None,
    estimate_noise: bool = False,
    cam_model: str = "isotropic",
    covariance: str = "model",
) -> RefineResult:
    """Refine X and Y by maximum likelihood with the robot's noise in the residual's covariance (module docstring).

    Parameters
    ----------
    base_T_flange, cam_T_target : ndarray, shape (N, 4, 4)
        Flange in base as reported, target in camera, metres.
    configuration : Configuration
        ``eye_in_hand`` or ``eye_to_hand``.
    X0, Y0 : ndarray, shape (4, 4)
        Start, e.g. from :func:`handeye_cli.core.solve.solve`.
    cam_sigma_deg, cam_sigma_mm : float
        1-sigma per axis of the camera pose; not used where ``cam_covariances`` are given.
    robot_sigma_deg, robot_sigma_mm : float
        1-sigma per axis of the reported robot pose (yaw only on 4-DOF).
    dof : {6, 4}
        Robot degrees of freedom; 4 needs ``constraint``.
    constraint : VerticalConstraint, optional
        4-DOF: the known height and its ``sigma_m``, a prior of that sigma.
    loss : {"linear", "soft_l1", "huber", "cauchy"}
        Robust loss on each pose's whitened residual (module docstring).
    f_scale : float
        Where the robust loss bends, in the data's scales (:func:`robust_weights`).
    cam_covariances : ndarray, shape (N, 6, 6), optional
        Covariance of each camera pose over the right perturbation ``[rotvec (rad), t (m)]``.
    estimate_noise : bool
        Estimate the camera's and the robot's noise from the residuals; the given values are the start.
    cam_model : {"isotropic", "camera_axes"}
        The camera's noise without ``cam_covariances``: one rotation and one translation sigma, or
        tilt / roll and lateral / depth sigmas in the camera frame (all start at the given sigmas).
    covariance : {"model", "model_or_jackknife"}
        The reported covariance: ``inv(N)``, or ``max(1, k) inv(N)`` with ``k`` the mean ratio of the
        data's own covariance to it (:func:`data_covariance`: the linearised block jackknife up to
        ``SANDWICH_MIN_POSES`` poses, the block sandwich beyond; ``diagnostics``: ``jackknife_factor``,
        ``covariance_check``, ``covariance_model``, ``covariance_jackknife``).

    Raises
    ------
    InputError
        On a non-positive sigma, an unknown loss or dof, bad covariances, or a
        4-DOF refinement without a height and its sigma.
    UnsolvableError
        When the information of X and Y is singular at the solution.
    """
    from handeye_cli.core.solve.variance import ComponentEstimate

    configuration = Configuration(configuration)
    sigmas = {
        "cam_sigma_deg": cam_sigma_deg,
        "cam_sigma_mm": cam_sigma_mm,
        "robot_sigma_deg": robot_sigma_deg,
        "robot_sigma_mm": robot_sigma_mm,
    }
    constraint, source = _check(loss, dof, f_scale, sigmas, constraint)
    P, C = np.asarray(base_T_flange, dtype=float), np.asarray(cam_T_target, dtype=float)
    n = P.shape[0]
    cam_cov = None
    if cam_covariances is not None:
        whitening(cam_covariances, "cam_covariances")  # checks shape and definiteness
        cam_cov = 0.5 * (cam_covariances + np.swapaxes(cam_covariances, 1, 2))
        if cam_cov.shape[0] != n:
            raise InputError(f"cam_covariances: expected one per pose ({n}), got {cam_cov.shape[0]}")
    if covariance not in ("model", "model_or_jackknife"):
        raise InputError(f"covariance: expected model or model_or_jackknife, got {covariance!r}")
    if cam_model not in CAM_MODELS:
        raise InputError(f"cam_model: expected one of {', '.join(CAM_MODELS)}, got {cam_model!r}")
    given = _given(
        cam_cov is not None, cam_model, cam_sigma_deg, cam_sigma_mm, robot_sigma_deg, robot_sigma_mm
    )
    s = _Solver(P, C, configuration, X0, Y0, dof, constraint, source, cam_cov, loss, f_scale, cam_model)
    s.theta = dict(given)
    floors = {g: MIN_SIGMA_FRACTION * v for g, v in given.items()}
    frozen: set[str] = set()
    redundancy, estimated = {g: float("nan") for g in given}, dict.fromkeys(given, False)
    max_iterations, pick = MAX_ITERATIONS, _subsample(n)
    start = None
    if pick is not None:
        # a large set: iterate to the optimum, its sigmas and weights on an evenly spaced subsample, then
        # a few Gauss-Newton steps on every pose from there (each full step one pass over the poses)
        start = refine(
            P[pick], C[pick], configuration, X0, Y0, **sigmas, dof=dof, constraint=constraint, loss=loss,
            f_scale=f_scale, cam_covariances=None if cam_cov is None else cam_cov[pick],
            estimate_noise=estimate_noise, cam_model=cam_model, covariance="model",
        )  # fmt: skip
        max_iterations, frozen = FULL_ITERATIONS, _continue_from(s, start, given)
    settled, status, sd_before, iteration = 0, 0, None, 0
    for iteration in range(1, max_iterations + 1):  # noqa: B007 (reported)
        lin = s.linearise()
        Pw = s.weigh(lin)
        products = weighted_products(lin, Pw, s.w)
        N, b = _normal(lin, Pw, s.w, products)
        N_inv = np.linalg.pinv(N)
        if estimate_noise:  # the sigmas at the current X, Y; the step below uses the previous ones
            terms = component_terms_factored(
                lin, cam_cov, cam_model, dof, s.cam_R, s.theta, Pw, s.w, N_inv, products
            )
            s.theta, redundancy, estimated = update_components(
                lin, None, s.theta, Pw, s.w, N_inv, given, floors, frozen, terms=terms
            )
        moved = s.step(lin, Pw, N, b, N_inv)
        sd = np.sqrt(np.abs(np.diag(N_inv)))
        change = (
            0.0
            if sd_before is None
            else float(np.max(np.abs(sd / np.where(sd_before > 0, sd_before, 1) - 1)))
        )
        sd_before = sd
        # X and Y no longer move and their sigmas no longer change (a split of the noise between the camera
        # and the robot that the data cannot see may still drift: it moves neither), twice in a row
        tol = SETTLED_FRACTION if start is None else FULL_SETTLED_FRACTION
        settled = settled + 1 if moved < tol and change < tol else 0
        if settled >= (2 if start is None else 1) and (
            moved < STEP_RTOL or estimate_noise or start is not None
        ):
            status = 1
            break
    polish = (
        start is None or not status
    )  # a large set settled: its last step moved < FULL_SETTLED_FRACTION sigma
    if start is not None:
        status = int(status and start.diagnostics["status"])
        iteration += start.diagnostics["iterations"]
    if polish:  # the minimum at the final sigmas and weights, to STEP_RTOL of its sigma
        lin = s.linearise()
        Pw = s.weigh(lin)
        for _ in range(10):
            N, b = _normal(lin, Pw, s.w)
            if s.step(lin, Pw, N, b, np.linalg.pinv(N)) < (
                STEP_RTOL if start is None else FULL_SETTLED_FRACTION
            ):
                break
            lin = s.linearise()
    # a large set that settled: the last iteration's Jacobians, 0.05 sigma away, with the residuals here
    lin = s.linearise(near=lin if not polish else None)
    Pw = s.weigh(lin)
    products = weighted_products(lin, Pw, s.w)
    N, _ = _normal(lin, Pw, s.w, products)
    eig = np.linalg.eigvalsh(N)
    if not eig[0] > 1e-14 * eig[-1]:
        raise UnsolvableError("refine: the information of X and Y is singular (4-DOF: give the height)")
    cov_model = np.linalg.inv(N)
    check, cov_data = data_covariance(lin, Pw, s.w, N, JACKKNIFE_BLOCKS, SANDWICH_MIN_POSES, products)
    factor = jackknife_factor(cov_model, cov_data)
    cov = max(factor, 1.0) * cov_model if covariance == "model_or_jackknife" else cov_model
    noise = None
    if estimate_noise:
        noise = ComponentEstimate(
            sigmas={g: float(v) for g, v in s.theta.items()},
            given={g: float(v) for g, v in given.items()},
            redundancy=redundancy,
            estimated=estimated,
            iterations=iteration,
            converged=bool(status),
        )
    cost = _cost(lin.e, Pw, s.w, lin.height)
    m = 6.0 * float(np.sum(s.w > 0)) + (1 if dof == 4 else 0) - 12
    diagnostics = {
        "cost": 0.5 * cost,
        "iterations": iteration,
        "nfev": iteration,
        "status": status,
        "chi2_per_dof": cost / m if m > 0 else float("nan"),
        "loss": loss,
        "f_scale": float(f_scale),
        "robust_scale": float(s.scale),
        "n_downweighted": int(np.sum(s.w < 1.0)),
        "n_dropped": int(np.sum(s.w == 0.0)),
        "dof": dof,
        "covariance": covariance,
        "covariance_model": cov_model,
        "covariance_check": check,
        "jackknife_factor": factor,
        "covariance_jackknife": cov_data,
        "start": "all poses" if pick is None else f"{len(pick)} evenly spaced poses, then {n}",
        "constraint": None
        if constraint is None or source is None
        else {"source": source, "value_m": getattr(constraint, source), "sigma_m": constraint.sigma_m},
    }
    # the best robot correction given X and Y: -Sigma_P J_P^T inv(S) e, Sigma_P diagonal
    S_P = np.diag(_robot_covariance(dof, s.theta))
    xi = -S_P * np.einsum("nkj,nk->nj", lin.J_P, np.einsum("nkl,nl->nk", Pw, lin.e))
    corrections = xi if dof == 6 else np.concatenate([np.zeros((n, 2)), xi[:, 3:4], xi[:, :3]], axis=1)
    return RefineResult(
        X=s.X,
        Y=s.Y,
        covariance=cov,
        **axis_sigmas(cov),
        robot_corrections=corrections,
        diagnostics=diagnostics,
        noise=noise,
        weights=s.w,
    )


def _robot_covariance(dof: int, theta: dict[str, float]) -> np.ndarray:
    r, m = theta["robot_rad"] ** 2, theta["robot_m"] ** 2
    return np.diag([r, r, r, m, m, m] if dof == 6 else [m, m, m, r])
