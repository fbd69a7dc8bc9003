"""The second paper's method: constrained Sylvester form of ``A X = X B`` (docs/solvers.md#sylvester-solver).

``A X - X B = 0`` is a homogeneous Sylvester equation in the 4x4 ``X``. With
the last row of ``X`` fixed to ``[0 0 0 1]`` its residual is affine in the
12 remaining entries ``x = [vec R; t / L]`` and is exactly the Kronecker
system of section 3, ``sum_k |A_k X - X B_k|_F^2 = |M x - b|^2``
(translations divided by the length ``L`` so that the objective is the same
in metres and millimetres). The constraint ``R^T R = I`` is imposed by an
augmented Lagrangian

    Phi(x; Lam, mu) = f(x) + <Lam, R^T R - I> + mu / 2 |R^T R - I|_F^2,

minimised over the 12 entries by nonlinear conjugate gradients
(``scipy.optimize.minimize(method="CG")`` with the analytic gradient), with
multiplier updates ``Lam += mu (R^T R - I)`` and ``mu`` raised while the
violation falls too slowly. A plain Lagrangian's stationary point is a
saddle, which CG cannot find; the augmented one is a minimum for large
enough ``mu``. ``det R = +1`` is kept by the SO(3) start (Tsai-Lenz) and a
final projection, after which ``t`` is re-solved with ``R`` fixed.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from handeye_cli.core import se3
from handeye_cli.core.motions import relative_motions, y_from_x
from handeye_cli.core.names import Configuration
from handeye_cli.core.solve.classic import tsai
from handeye_cli.core.solve.kronecker import kronecker_system, length_scale, solve_translation

#: Stop when ``|R^T R - I|_F`` falls below this.
CONSTRAINT_TOL = 1e-12
#: Gradient tolerance of each CG run (max-abs gradient of the normalised objective).
CG_GTOL = 1e-13


def _pack(X: np.ndarray, L: float) -> np.ndarray:
    return np.concatenate([X[:3, :3].reshape(9, order="F"), X[:3, 3] / L])


def _unpack(x: np.ndarray, L: float) -> tuple[np.ndarray, np.ndarray]:
    return x[:9].reshape(3, 3, order="F"), x[9:] * L


def sylvester_residual(
    X: np.ndarray,
    base_T_flange: np.ndarray,
    cam_T_target: np.ndarray,
    configuration: Configuration,
    *,
    pairs: str = "all",
) -> float:
    """Mean over the motions of ``|A X - X B|_F^2`` with translations divided by ``L``.

    Parameters
    ----------
    X : ndarray, shape (4, 4)
        ``flange_T_cam`` (eye-in-hand) or ``base_T_cam`` (eye-to-hand), metres.
    base_T_flange, cam_T_target : ndarray, shape (N, 4, 4)
        The poses, metres.
    configuration : Configuration
        ``eye_in_hand`` or ``eye_to_hand``.
    pairs : {"all", "consecutive", "star"}
        Motion pairs.

    Returns
    -------
    float
        The objective minimised by :func:`solve_sylvester` (dimensionless).
    """
    A, B, _ = relative_motions(base_T_flange, cam_T_target, configuration, pairs)
    L = length_scale(A)
    M, b = kronecker_system(A, B, L)
    r = M @ _pack(np.asarray(X, dtype=float), L) - b
    return float(r @ r / len(A))


def solve_sylvester(
    base_T_flange: np.ndarray,
    cam_T_target: np.ndarray,
    configuration: Configuration,
    *,
    X0: np.ndarray | None = None,
    pairs: str = "all",
    max_outer: int = 30,
    mu0: float = 10.0,
) -> tuple[np.ndarray, np.ndarray, dict[str, Any]]:
    """Minimise the Sylvester residual on SE(3) by an augmented Lagrangian and CG (section 7).

    Parameters
    ----------
    base_T_flange : ndarray, shape (N, 4, 4)
        Flange in base per pose, metres.
    cam_T_target : ndarray, shape (N, 4, 4)
        Target in camera per pose, metres.
    configuration : Configuration
        ``eye_in_hand`` or ``eye_to_hand``.
    X0 : ndarray, shape (4, 4), optional
        Start (same frames as the result); default: Tsai-Lenz.
    pairs : {"all", "consecutive", "star"}
        Motion pairs.
    max_outer : int
        Maximum number of multiplier updates.
    mu0 : float
        Initial penalty weight (the objective is normalised per motion).

    Returns
    -------
    X : ndarray, shape (4, 4)
        ``flange_T_cam`` (eye-in-hand) or ``base_T_cam`` (eye-to-hand), metres.
    Y : ndarray, shape (4, 4)
        ``base_T_target`` (eye-in-hand) or ``flange_T_target`` (eye-to-hand),
        averaged over the poses.
    diagnostics : dict
        ``outer_iterations``, ``cg_iterations`` (summed), ``constraint_violation``
        (``|R^T R - I|_F`` before the final projection), ``penalty``,
        ``residual_start`` and ``residual`` (mean squared Sylvester residual).

    Raises
    ------
    UnsolvableError
        From the Tsai-Lenz start or when no motion translates.
    """
    from scipy.optimize import minimize

    configuration = Configuration(configuration)
    A, B, _ = relative_motions(base_T_flange, cam_T_target, configuration, pairs)
    L = length_scale(A)
    M, b = kronecker_system(A, B, L)
    n = len(A)
    if X0 is None:
        X0, _, _ = tsai(base_T_flange, cam_T_target, configuration, pairs=pairs)
    x = _pack(np.asarray(X0, dtype=float), L)
    I3 = np.eye(3)
    Lam = np.zeros((3, 3))
    mu = mu0

    def objective(z: np.ndarray) -> float:
        r = M @ z - b  # residual form: x^T H x - 2 g^T x + c cancels catastrophically near the optimum
        return float(r @ r / n)

    def phi(z: np.ndarray, Lam: np.ndarray, mu: float) -> tuple[float, np.ndarray]:
        R = z[:9].reshape(3, 3, order="F")
        C = R.T @ R - I3
        r = M @ z - b
        f = r @ r / n
        grad = 2.0 * (M.T @ r) / n
        # d<Lam, R^T R>/dR = 2 R Lam (Lam symmetric); d(mu/2 |C|^2)/dR = 2 mu R C
        grad[:9] += (2.0 * R @ (Lam + mu * C)).reshape(9, order="F")
        return f + np.sum(Lam * C) + 0.5 * mu * np.sum(C * C), grad

    def violation(z: np.ndarray) -> float:
        return float(se3.orthonormality_error(z[:9].reshape(3, 3, order="F")))

    residual_start = objective(x)
    cg_iterations = 0
    prev = violation(x)
    outer = 0
    while outer < max_outer:
        outer += 1
        res = minimize(
            phi, x, args=(Lam, mu), jac=True, method="CG", options={"gtol": CG_GTOL, "maxiter": 2000}
        )
        x = res.x
        cg_iterations += int(res.nit)
        R = x[:9].reshape(3, 3, order="F")
        C = R.T @ R - I3
        viol = violation(x)
        if viol < CONSTRAINT_TOL:
            break
        Lam = Lam + mu * C
        if viol > 0.25 * prev:
            mu *= 10.0
        prev = viol
    R_raw, _ = _unpack(x, L)
    R = se3.project_to_SO3(R_raw)
    t = solve_translation(A, B, R)
    X = se3.make_T(R, t)
    diagnostics = {
        "outer_iterations": outer,
        "cg_iterations": cg_iterations,
        "constraint_violation": violation(x),
        "penalty": float(mu),
        "residual_start": residual_start,
        "residual": objective(_pack(X, L)),
        "length_scale_m": L,
    }
    return X, y_from_x(X, base_T_flange, cam_T_target, configuration), diagnostics
