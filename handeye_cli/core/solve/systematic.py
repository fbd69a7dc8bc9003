"""Systematic robot error: global models of the reported poses (docs/solvers.md#systematic-robot-models).

The controller's reported pose ``P'_i`` differs from the true ``P_i`` by a
global model with a few parameters, the same for every pose:

* ``"none"``: ``P'_i = P_i``;
* ``"scale"``: a translation scale per base axis, ``t' = (I + S) t`` with
  ``S = diag(s_x, s_y, s_z)`` (the simulator's ``robot_scale``);
* ``"affine"``: ``t' = (I + A) t`` with a full 3x3 ``A`` (row-major, 9 parameters);
* ``"yaw_scale"`` (4-DOF only): ``R'_i = Rz((1 + s_yaw) yaw_i) R0`` (the
  simulator's ``robot_yaw_scale``);
* ``"scale+yaw_scale"`` (4-DOF only): both.

The parameters are the simulator's, so :meth:`SystematicModel.true_poses`
undoes its injection exactly. A constant offset of every pose is not a
parameter: it is absorbed into X or Y and cannot be seen (section 9).

Where they are estimated, and why there: in the robot-world form the
translation models enter linearly (``t = (I + S)^-1 t'`` multiplies nothing
unknown once the rotations are fixed), so :func:`analyse_systematic` runs a
linear stage beside X and Y: the least-squares problem of the robot-world
residual linearised at the linear solution. It gives a start, the singular
values and the observability of every parameter from the motion. The final
estimate is made as extra parameters of the corner bundle
(:func:`handeye_cli.core.solve.bundle.bundle_adjust`), because only there
are the residuals whitened by their real noise (corner pixels and the robot
prior), so the sigmas are honest, and because the yaw scale is not linear in
the rotation rows (``R_P R_Y`` is bilinear in the yaw and ``R_Y``).

Observability: a parameter is only estimated along directions whose effect on
the residual X and Y cannot absorb. A scale along an axis the robot never
moves along is a constant offset, absorbed by X or Y; on a 4-DOF robot the
antisymmetric z part of ``A`` (turning the reported translations about base
z) is absorbed by turning X and Y. Such directions are reported in words and
held at zero.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from handeye_cli.core import chain, se3
from handeye_cli.core.names import Configuration
from handeye_cli.errors import InputError

SYSTEMATIC_MODELS: tuple[str, ...] = ("none", "scale", "affine", "yaw_scale", "scale+yaw_scale")

#: A parameter direction is observable when the part of its effect that X and Y cannot absorb is at
#: least this fraction of its whole effect (relative singular value after the Schur complement).
OBSERVABLE_RTOL = 1e-2
#: Singular values of the column-normalised X-Y Jacobian below this fraction of the largest are its
#: null space (the 4-DOF height, section 4): they do not absorb anything.
XY_RANK_RTOL = 1e-7
#: Central-difference step of the linear stage's Jacobian (rad, m, unitless).
FD_STEP = 1e-6

_AXES = "xyz"
_PARAMETERS = {
    "none": (),
    "scale": ("s_x", "s_y", "s_z"),
    "affine": tuple(f"A_{r}{c}" for r in _AXES for c in _AXES),
    "yaw_scale": ("s_yaw",),
    "scale+yaw_scale": ("s_x", "s_y", "s_z", "s_yaw"),
}
_MEANING = {
    "s_x": "translation scale along base x",
    "s_y": "translation scale along base y",
    "s_z": "translation scale along base z",
    "s_yaw": "yaw scale",
}


@dataclass(frozen=True)
class SystematicModel:
    """A global error model of the reported robot poses (module docstring).

    Attributes
    ----------
    name : str
        One of :data:`SYSTEMATIC_MODELS`.
    parameter_names : tuple of str
        ``s_x, s_y, s_z`` (scale, unitless), ``A_xx ... A_zz`` (affine,
        row-major, unitless), ``s_yaw`` (yaw scale, unitless).
    """

    name: str
    parameter_names: tuple[str, ...]

    @property
    def size(self) -> int:
        """Number of parameters."""
        return len(self.parameter_names)

    def true_poses(self, base_T_flange: np.ndarray, params: np.ndarray) -> np.ndarray:
        """Undo the model: the true poses from the reported ones.

        Parameters
        ----------
        base_T_flange : ndarray, shape (N, 4, 4)
            Flange in base as reported, metres.
        params : ndarray, shape (size,)
            Model parameters, unitless (order of ``parameter_names``).

        Returns
        -------
        ndarray, shape (N, 4, 4)
            Flange in base with the model removed: ``t = (I + S)^-1 t'`` (or
            ``(I + A)^-1 t'``) and ``yaw = yaw' / (1 + s_yaw)``, metres.
        """
        P = np.asarray(base_T_flange, dtype=float)
        p = np.asarray(params, dtype=float)
        if self.size == 0:
            return P.copy()
        R, t = P[:, :3, :3], P[:, :3, 3]
        if self.name == "affine":
            t = np.linalg.solve(np.eye(3) + p.reshape(3, 3), t.T).T
        elif self.name in ("scale", "scale+yaw_scale"):
            t = t / (1.0 + p[:3])
        if self.name in ("yaw_scale", "scale+yaw_scale"):
            # R' = Rz(yaw') R0: the first column of R' is Rz(yaw') e_x for flange z up or down
            yaw = np.arctan2(R[:, 1, 0], R[:, 0, 0])
            R = se3.Rz(yaw / (1.0 + p[-1]) - yaw) @ R
        return se3.make_T(R, t)


def systematic_model(name: str, dof: int) -> SystematicModel:
    """The model called ``name``, checked against the robot's degrees of freedom.

    Parameters
    ----------
    name : str
        One of :data:`SYSTEMATIC_MODELS`.
    dof : {6, 4}
        Robot degrees of freedom.

    Returns
    -------
    SystematicModel

    Raises
    ------
    InputError
        On an unknown name, or a yaw scale on a 6-DOF robot (its rotations are
        not one yaw angle).
    """
    if name not in SYSTEMATIC_MODELS:
        raise InputError(f"systematic: expected one of {', '.join(SYSTEMATIC_MODELS)}, got {name!r}")
    if "yaw_scale" in name and dof != 4:
        raise InputError(
            f"systematic {name!r}: a yaw scale applies to 4-DOF robots only; use scale or affine"
        )
    return SystematicModel(name=name, parameter_names=_PARAMETERS[name])


@dataclass(frozen=True, eq=False)
class SystematicAnalysis:
    """Linear stage of the systematic model: observability and estimate (module docstring).

    Attributes
    ----------
    model : SystematicModel
        The model analysed.
    X, Y : ndarray, shape (4, 4)
        X and Y re-estimated beside the parameters (the linearised solve),
        metres; as in :class:`handeye_cli.core.solve.HandEyeResult`.
    values : ndarray, shape (size,)
        Linear estimate of the parameters, unitless; zero along unobservable directions.
    sigmas : ndarray, shape (size,)
        1-sigma from the scatter of the robot-world residual (unweighted rows,
        rotations times the length scale), unitless; NaN where not observable.
    observable : ndarray, shape (size,), bool
        Whether the parameter has an observable part (not lying, to 99 %, in
        the unobservable directions).
    relative_singular_values : ndarray, shape (size,)
        Singular values of the parameters' column-normalised effect after
        removing what X and Y absorb (Schur complement), descending, in [0, 1].
    singular_values_m : ndarray, shape (size,)
        The same without the normalisation: metres of RMS robot-world
        residual per unit parameter over all poses, descending.
    basis : ndarray, shape (size, n_observable)
        Observable directions: the parameters are ``basis @ z``.
    unobservable : list of str
        Each unobservable direction in words.
    length_scale_m : float
        Length by which rotation residuals are multiplied (RMS camera-target distance), metres.
    """

    model: SystematicModel
    X: np.ndarray
    Y: np.ndarray
    values: np.ndarray
    sigmas: np.ndarray
    observable: np.ndarray
    relative_singular_values: np.ndarray
    singular_values_m: np.ndarray
    basis: np.ndarray
    unobservable: list[str]
    length_scale_m: float


def _loop_residual(
    X: np.ndarray, Y: np.ndarray, P: np.ndarray, C: np.ndarray, configuration: Configuration, L: float
) -> np.ndarray:
    """Robot-world loop ``[L rotvec, translation]`` per pose (section 8), flattened, metres."""
    if configuration is Configuration.eye_to_hand:
        E = se3.invert_T(P @ Y) @ X @ C
    else:
        E = se3.invert_T(Y) @ P @ X @ C
    log = se3.log_se3(E)
    log[:, :3] *= L
    return log.ravel()


def _column_space(J: np.ndarray) -> np.ndarray:
    """Orthonormal basis of the column space of ``J``, shape (rows, rank), rank cut at ``XY_RANK_RTOL``."""
    U, sv, _ = np.linalg.svd(J / np.linalg.norm(J, axis=0), full_matrices=False)
    return U[:, sv > XY_RANK_RTOL * sv[0]]


def _describe(direction: np.ndarray, model: SystematicModel, base_T_flange: np.ndarray) -> str:
    """Words for an unobservable parameter direction (unit vector in parameter space)."""
    j = int(np.argmax(np.abs(direction)))
    name = model.parameter_names[j]
    if abs(direction[j]) > 0.99 and name in _MEANING:
        if name == "s_yaw":
            yaw = np.arctan2(base_T_flange[:, 1, 0], base_T_flange[:, 0, 0])
            spread = f"the reported yaw varies by only {np.degrees(np.std(yaw)):.2f} deg RMS"
        else:
            spread_mm = 1e3 * np.std(base_T_flange[:, _AXES.index(name[-1]), 3])
            spread = f"the robot moves along base {name[-1]} by only {spread_mm:.2f} mm RMS"
        return f"{name} ({_MEANING[name]}): unobservable, {spread}; X and Y absorb it; not estimated"
    terms = " ".join(
        f"{c:+.2f} {n}" for c, n in zip(direction, model.parameter_names, strict=True) if abs(c) > 0.05
    )
    return f"{terms}: unobservable, X and Y absorb this combination; held at zero"


def analyse_systematic(
    base_T_flange: np.ndarray,
    cam_T_target: np.ndarray,
    configuration: Configuration,
    X: np.ndarray,
    Y: np.ndarray,
    model: SystematicModel,
    *,
    n_passes: int = 2,
) -> SystematicAnalysis:
    """Observability and linear estimate of a systematic model beside X and Y (section 9).

    The robot-world loop residual (rotation times the RMS camera distance
    ``L``, so every row is in metres) is linearised in left perturbations of
    X and Y and in the model parameters (central differences). The
    parameters' columns minus their projection on the X-Y columns (the Schur
    complement) measure what the motion can see: their column-normalised
    singular values below :data:`OBSERVABLE_RTOL` are unobservable directions.
    The linearised least-squares problem over X, Y and the observable
    directions is then solved ``n_passes`` times (Gauss-Newton), which for the
    translation models is the linear robot-world solve of section 9.

    Parameters
    ----------
    base_T_flange : ndarray, shape (N, 4, 4)
        Flange in base as reported, metres.
    cam_T_target : ndarray, shape (N, 4, 4)
        Target in cam0 per pose (PnP), metres.
    configuration : Configuration
        ``eye_in_hand`` or ``eye_to_hand``.
    X, Y : ndarray, shape (4, 4)
        Linear solution without the model (``solve``), metres.
    model : SystematicModel
        From :func:`systematic_model`.
    n_passes : int
        Gauss-Newton passes of the linearised solve.

    Returns
    -------
    SystematicAnalysis
        Values, sigmas, singular values, observable basis and the words for
        what is not observable.

    Raises
    ------
    InputError
        For the ``"none"`` model, which has nothing to analyse.
    """
    if model.size == 0:
        raise InputError(
            "systematic 'none' has no parameters to analyse; choose scale, affine or a yaw scale"
        )
    configuration = Configuration(configuration)
    P = np.asarray(base_T_flange, dtype=float)
    C = np.asarray(cam_T_target, dtype=float)
    n_par = model.size
    L = float(np.sqrt(np.mean(np.sum(C[:, :3, 3] ** 2, axis=1))))

    def residual(theta: np.ndarray, X0: np.ndarray, Y0: np.ndarray) -> np.ndarray:
        P_true = model.true_poses(P, theta[12:])
        return _loop_residual(
            chain.perturb(X0, theta[:6]), chain.perturb(Y0, theta[6:12]), P_true, C, configuration, L
        )

    def jacobian(theta: np.ndarray, X0: np.ndarray, Y0: np.ndarray) -> np.ndarray:
        cols = []
        for j in range(theta.size):
            step = np.zeros_like(theta)
            step[j] = FD_STEP
            cols.append((residual(theta + step, X0, Y0) - residual(theta - step, X0, Y0)) / (2 * FD_STEP))
        return np.stack(cols, axis=1)

    J = jacobian(np.zeros(12 + n_par), X, Y)
    Q = _column_space(J[:, :12])
    J_perp = J[:, 12:] - Q @ (Q.T @ J[:, 12:])  # what X and Y cannot absorb (Schur complement)
    D = np.linalg.norm(J[:, 12:], axis=0)
    D = np.where(D > 0, D, 1.0)
    _, rel_sv, Vt = np.linalg.svd(J_perp / D, full_matrices=False)
    abs_sv = np.linalg.svd(J_perp, compute_uv=False)
    keep = rel_sv > OBSERVABLE_RTOL
    basis = Vt[keep].T / D[:, None]
    unobs = Vt[~keep].T  # normalised coordinates, orthonormal columns
    words = [_describe(v / D / np.linalg.norm(v / D), model, P) for v in unobs.T]
    observable = np.sum(unobs**2, axis=1) < 0.99
    basis[~observable] = 0.0  # held at exactly zero, not at the rounding error of the SVD

    X1, Y1, z = np.asarray(X, dtype=float), np.asarray(Y, dtype=float), np.zeros(basis.shape[1])
    for _ in range(n_passes):
        theta = np.concatenate([np.zeros(12), basis @ z])
        M = np.hstack([(J := jacobian(theta, X1, Y1))[:, :12], J[:, 12:] @ basis])
        norms = np.linalg.norm(M, axis=0)
        # the 4-DOF height (section 4) is in the null space of M: keep its start, never step along it
        step = np.linalg.lstsq(M / norms, -residual(theta, X1, Y1), rcond=XY_RANK_RTOL)[0] / norms
        X1, Y1 = chain.perturb(X1, step[:6]), chain.perturb(Y1, step[6:12])
        z = z + step[12:]
    theta = np.concatenate([np.zeros(12), basis @ z])
    r = residual(theta, X1, Y1)
    J = jacobian(theta, X1, Y1)
    Q = _column_space(J[:, :12])
    J_perp_b = (J[:, 12:] - Q @ (Q.T @ J[:, 12:])) @ basis
    sigmas = np.full(n_par, np.nan)
    if basis.shape[1]:
        # unweighted rows: the variance comes from the scatter of the residual itself
        variance = r @ r / max(r.size - Q.shape[1] - basis.shape[1], 1)
        cov_z = variance * np.linalg.inv(J_perp_b.T @ J_perp_b)
        sigmas = np.where(observable, np.sqrt(np.diag(basis @ cov_z @ basis.T)), np.nan)
    return SystematicAnalysis(
        model=model,
        X=X1,
        Y=Y1,
        values=basis @ z,
        sigmas=sigmas,
        observable=observable,
        relative_singular_values=rel_sv,
        singular_values_m=abs_sv,
        basis=basis,
        unobservable=words,
        length_scale_m=L,
    )
