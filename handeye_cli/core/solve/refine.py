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

import numpy as np

from handeye_cli.core import se3
from handeye_cli.core.chain import cam_T_target, perturb
from handeye_cli.core.names import Configuration
from handeye_cli.core.solve.crlb import PairProblem, whitening  # noqa: F401 (re-exported)
from handeye_cli.core.solve.refine_model import (  # noqa: F401 (re-exported)
    _CAM_GROUPS,
    CAM_MODELS,
    Linearised,
    _components,
    height_row,
    linearise,
)
from handeye_cli.core.solve.vertical import VerticalConstraint
from handeye_cli.errors import InputError, UnsolvableError

LOSSES: tuple[str, ...] = ("linear", "soft_l1", "huber", "cauchy")

#: Smallest sigma taken from the data, as a fraction of the stated one (noise-free poses).
MIN_SIGMA_FRACTION = 1e-3
#: A pose whose whitened residual exceeds this many times ``f_scale`` (in MAD scales) gets weight 0.
OUTLIER_FACTOR = 3.0
#: Default bend of the robust loss, in MAD scales of the per-pose RMS whitened residual: 2.0 is a
#: chi-square(6) of 24, p = 5e-4 for a pose of the model.
F_SCALE = 2.0
#: Gauss-Newton stops when every parameter moves by less than this fraction of its sigma.
STEP_RTOL = 1e-6
#: With the noise estimated, X and Y have settled when they move by less than this fraction of their sigma
#: between iterations and their sigmas change by less than this fraction.
SETTLED_FRACTION = 0.01
MAX_ITERATIONS = 100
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
    diagnostics: dict
    noise: object = None
    weights: np.ndarray | None = None


def _covariance(Q: dict, theta: dict) -> np.ndarray:
    S = sum(theta[g] ** 2 * Q[g] for g in Q)
    return 0.5 * (S + np.swapaxes(S, 1, 2))


def robust_weights(r: np.ndarray, loss: str, f_scale: float) -> tuple[np.ndarray, float]:
    """Per-pose weights from whitened residuals ``r`` (N, k), and the data's scale (from the median norm)."""
    n = r.shape[0]
    if loss == "linear":
        return np.ones(n), 1.0
    # the scale from each pose's whitened norm, not from the pooled components: a component the data
    # hold exactly (noise-free rotations, a sigma at its floor) would put the pooled median near zero
    # and weigh every pose out. For Gaussian residuals, |r_i|^2 is chi-square with k degrees of freedom,
    # whose median is k (1 - 2 / (9 k))^3 (Wilson-Hilferty).
    k = r.shape[1]
    u = np.linalg.norm(r, axis=1) / np.sqrt(k)
    from handeye_cli.core.solve.variance import median

    scale = median(u) / (1.0 - 2.0 / (9.0 * k)) ** 1.5
    if not scale > MIN_SIGMA_FRACTION:
        # below the sigmas' floor: the residuals are round-off (noise-free poses), nothing to weigh
        return np.ones(n), scale
    u = u / scale
    z = (u / f_scale) ** 2
    if loss == "huber":
        w = np.where(z <= 1.0, 1.0, 1.0 / np.sqrt(np.maximum(z, 1.0)))
    elif loss == "soft_l1":
        w = 1.0 / np.sqrt(1.0 + z)
    else:
        w = 1.0 / (1.0 + z)
    return np.where(u > OUTLIER_FACTOR * f_scale, 0.0, w), scale


def _normal(lin: Linearised, Pw: np.ndarray, w: np.ndarray):
    """``N = sum w J^T S^-1 J`` (+ height) and ``b = sum w J^T S^-1 e``."""
    JtP = w[:, None, None] * (np.swapaxes(lin.J, 1, 2) @ Pw)
    N = (JtP @ lin.J).sum(0)
    b = (JtP @ lin.e[..., None]).sum(0)[:, 0]
    if lin.height is not None:
        N = N + np.outer(lin.height_grad, lin.height_grad)
        b = b + lin.height_grad * lin.height
    return N, b


def _cost(e: np.ndarray, Pw: np.ndarray, w: np.ndarray, height: float | None) -> float:
    quad = np.sum(w * np.sum(e * (Pw @ e[..., None])[..., 0], axis=1))
    return float(quad + (height**2 if height is not None else 0.0))


def update_components(lin, Q, theta, Pw, w, N_inv, given, floors) -> tuple[dict, dict, dict]:
    """One Foerstner step of every variance component (module docstring); the new sigmas, redundancies, estimated."""
    from handeye_cli.core.solve.variance import MAX_NEWTON_POWER, MIN_REDUNDANCY, NEWTON_RANGE

    Pe = w[:, None] * (Pw @ lin.e[..., None])[..., 0]  # w P e per pose
    PJ = w[:, None, None] * (Pw @ lin.J)  # w P J per pose
    new, redundancy, estimated = dict(theta), {}, {}
    for g, Qg in Q.items():
        Sg = theta[g] ** 2 * Qg
        omega = float(np.sum(Pe * (Sg @ Pe[..., None])[..., 0]))
        rows = float(
            np.sum(w * np.sum(Pw * np.swapaxes(Sg, 1, 2), axis=(1, 2)))
        )  # the component's rows' worth
        r = rows - float(np.sum(N_inv * (np.swapaxes(PJ, 1, 2) @ Sg @ PJ).sum(0)))
        redundancy[g] = r
        if r < MIN_REDUNDANCY:
            new[g], estimated[g] = given[g], False
            continue
        ratio = omega / r
        power = (
            min(0.5 * (1.0 + rows / r), MAX_NEWTON_POWER) if 1 / NEWTON_RANGE < ratio < NEWTON_RANGE else 1.0
        )
        new[g], estimated[g] = max(theta[g] * ratio ** (0.5 * power), floors[g]), True
    return new, redundancy, estimated


def _check(loss, dof, f_scale, sigmas, constraint):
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


def _given(per_pose, cam_model, cam_sigma_deg, cam_sigma_mm, robot_sigma_deg, robot_sigma_mm) -> dict:
    start = {0: np.radians(cam_sigma_deg), 3: cam_sigma_mm / 1e3}
    given = {"cam_scale": 1.0} if per_pose else {g: start[k] for g, k, _ in _CAM_GROUPS[cam_model]}
    given.update({"robot_rad": np.radians(robot_sigma_deg), "robot_m": robot_sigma_mm / 1e3})
    return given


class _Solver:
    """The iteration state of :func:`refine`: X, Y, the sigmas and the robust weights, updated together."""

    def __init__(
        self, P, C, configuration, X0, Y0, dof, constraint, source, cam_cov, given, loss, f_scale, cam_model
    ):
        self.P, self.C_inv, self.cfg, self.cam_R, self.cam_model = (
            P,
            se3.invert_T(C),
            configuration,
            C[:, :3, :3],
            cam_model,
        )
        self.X, self.Y, self.dof, self.constraint, self.source = X0, Y0, dof, constraint, source
        self.cam_cov, self.given, self.loss, self.f_scale = cam_cov, given, loss, f_scale
        self.theta = dict(given)
        self.floors = {g: MIN_SIGMA_FRACTION * v for g, v in given.items()}
        self.w = np.ones(P.shape[0])
        self.scale = 1.0
        self.lam = 1e-6

    def linearise(self, X, Y) -> Linearised:
        return linearise(self.P, self.C_inv, self.cfg, X, Y, self.dof, self.constraint, self.source)

    def weigh(self, lin: Linearised):
        """The residuals' inverse covariances at the current sigmas and their robust weights."""
        Q = _components(lin, self.cam_cov, self.cam_model, self.dof, self.cam_R)
        L = np.linalg.cholesky(_covariance(Q, self.theta))
        L_inv = np.linalg.inv(L)
        Pw = np.swapaxes(L_inv, 1, 2) @ L_inv
        self.w, self.scale = robust_weights(np.einsum("nij,nj->ni", L_inv, lin.e), self.loss, self.f_scale)
        return Q, Pw

    def step(self, lin: Linearised, Pw: np.ndarray, N: np.ndarray, N_inv: np.ndarray) -> float:
        """One Levenberg-Marquardt step at fixed weights; returns the largest move over its sigma."""
        _, b = _normal(lin, Pw, self.w)
        cost0 = _cost(lin.e, Pw, self.w, lin.height)
        D = np.diag(np.diag(N))
        delta = np.zeros(12)
        for _ in range(30):
            try:
                delta = -np.linalg.solve(N + self.lam * D, b)
            except np.linalg.LinAlgError:
                delta = np.zeros(12)
            X, Y = perturb(self.X, delta[:6]), perturb(self.Y, delta[6:])
            e = se3.log_se3(self.C_inv @ cam_T_target(self.cfg, X, Y, self.P))
            h = height_row(self.constraint, self.source, self.P, X, Y)[0] if self.dof == 4 else None
            if _cost(e, Pw, self.w, h) <= cost0 or not np.any(delta):
                self.X, self.Y, self.lam = X, Y, max(self.lam / 10.0, 1e-12)
                break
            self.lam *= 10.0
        else:
            delta = np.zeros(12)
        sd = np.sqrt(np.abs(np.diag(N_inv)))
        return float(np.max(np.abs(delta) / np.where(sd > 0, sd, 1.0)))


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
        linearised block jackknife's to it (``diagnostics``: ``jackknife_factor``, ``covariance_model``,
        ``covariance_jackknife``).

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
    s = _Solver(
        P, C, configuration, X0, Y0, dof, constraint, source, cam_cov, given, loss, f_scale, cam_model
    )
    redundancy, estimated = {g: float("nan") for g in given}, dict.fromkeys(given, False)
    settled, status, sd_before = 0, 0, None
    for iteration in range(1, MAX_ITERATIONS + 1):  # noqa: B007 (reported)
        lin = s.linearise(s.X, s.Y)
        Q, Pw = s.weigh(lin)
        N, _ = _normal(lin, Pw, s.w)
        N_inv = np.linalg.pinv(N)
        theta = s.theta
        if estimate_noise:  # the sigmas at the current X, Y; the step below uses the previous ones
            s.theta, redundancy, estimated = update_components(lin, Q, theta, Pw, s.w, N_inv, given, s.floors)
        moved = s.step(lin, Pw, N, N_inv)
        sd = np.sqrt(np.abs(np.diag(N_inv)))
        change = (
            0.0
            if sd_before is None
            else float(np.max(np.abs(sd / np.where(sd_before > 0, sd_before, 1) - 1)))
        )
        sd_before = sd
        # X and Y no longer move and their sigmas no longer change (a split of the noise between the camera
        # and the robot that the data cannot see may still drift: it moves neither), twice in a row
        settled = settled + 1 if moved < SETTLED_FRACTION and change < SETTLED_FRACTION else 0
        if settled >= 2 and (moved < STEP_RTOL or estimate_noise):
            status = 1
            break
    Q, Pw = s.weigh(s.linearise(s.X, s.Y))
    for _ in range(10):  # the minimum at the final sigmas and weights, to STEP_RTOL of its sigma
        lin = s.linearise(s.X, s.Y)
        N, _ = _normal(lin, Pw, s.w)
        if s.step(lin, Pw, N, np.linalg.pinv(N)) < STEP_RTOL:
            break
    lin = s.linearise(s.X, s.Y)
    Q, Pw = s.weigh(lin)
    N, _ = _normal(lin, Pw, s.w)
    eig = np.linalg.eigvalsh(N)
    if not eig[0] > 1e-14 * eig[-1]:
        raise UnsolvableError("refine: the information of X and Y is singular (4-DOF: give the height)")
    cov_model = np.linalg.inv(N)
    cov_jackknife = jackknife_covariance(lin, Pw, s.w, JACKKNIFE_BLOCKS)
    factor = jackknife_factor(cov_model, cov_jackknife)
    cov = max(factor, 1.0) * cov_model if covariance == "model_or_jackknife" else cov_model
    sd = np.sqrt(np.diag(cov))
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
        "jackknife_factor": factor,
        "covariance_jackknife": cov_jackknife,
        "constraint": None
        if dof == 6
        else {"source": source, "value_m": getattr(constraint, source), "sigma_m": constraint.sigma_m},
    }
    S_P = _robot_covariance(dof, s.theta)
    xi = -np.einsum("ij,nkj,nkl,nl->ni", S_P, lin.J_P, Pw, lin.e)  # best robot correction given X, Y
    corrections = xi if dof == 6 else np.concatenate([np.zeros((n, 2)), xi[:, 3:4], xi[:, :3]], axis=1)
    return RefineResult(
        X=s.X,
        Y=s.Y,
        covariance=cov,
        sigma_X_deg=np.degrees(sd[:3]),
        sigma_X_mm=1e3 * sd[3:6],
        sigma_Y_deg=np.degrees(sd[6:9]),
        sigma_Y_mm=1e3 * sd[9:12],
        robot_corrections=corrections,
        diagnostics=diagnostics,
        noise=noise,
        weights=s.w,
    )


def jackknife_covariance(lin: Linearised, Pw: np.ndarray, w: np.ndarray, blocks: int) -> np.ndarray:
    """The delete-a-block jackknife covariance of X and Y, linearised at the solution (one 12x12 solve a block).

    ``G`` blocks of consecutive poses (a pose per block when there are fewer than ``blocks``); without
    block b the estimate moves by ``delta_b = inv(N - N_b) g_b``, ``g_b = sum_(i in b) w_i J_i^T inv(S_i) e_i``,
    and the covariance is ``(G-1)/G sum_b (delta_b - mean)(delta_b - mean)^T``. Right whatever the noise's
    covariance, and with errors correlated between neighbouring poses (a stream), as long as the blocks are
    independent; the model's ``inv(N)`` is right only if every ``S_i`` is and the poses are independent.
    """
    JtP = w[:, None, None] * (np.swapaxes(lin.J, 1, 2) @ Pw)
    g, Ni = (JtP @ lin.e[..., None])[..., 0], JtP @ lin.J
    N, _ = _normal(lin, Pw, w)
    groups = np.array_split(np.arange(g.shape[0]), min(blocks, g.shape[0]))
    d = np.stack([np.linalg.pinv(N - Ni[b].sum(0)) @ g[b].sum(0) for b in groups])
    d = d - d.mean(0)
    return (len(groups) - 1.0) / len(groups) * (d.T @ d)


def jackknife_factor(cov_model: np.ndarray, cov_jackknife: np.ndarray) -> float:
    """``trace(inv(cov_model) cov_jackknife) / 12``: the mean ratio of the two, 1 when the model holds."""
    return float(np.trace(np.linalg.solve(cov_model, cov_jackknife)) / cov_model.shape[0])


def _robot_covariance(dof: int, theta: dict) -> np.ndarray:
    r, m = theta["robot_rad"] ** 2, theta["robot_m"] ** 2
    return np.diag([r, r, r, m, m, m] if dof == 6 else [m, m, m, r])
