"""Units and conventions of pose pairs from other tools: flags applied, or found from the data.

* Length unit: ``--length-unit m|mm`` (``--camera-length-unit`` when the camera
  side differs); without it, each side's unit is read from the median length of
  its translations where that is unambiguous (a robot flange or a camera
  20 m or more from its reference is no calibration cell, 5 mm or less no
  millimetre one) and refused in between.
* Directions: ``--robot-poses flange_T_base`` and ``--camera-poses-are
  target_T_cam`` invert the poses; a per-pose covariance follows (first order).
* Configuration: when neither the file nor ``--configuration`` gives it, both
  are solved and the one whose chain closes (loop residuals at least
  :data:`CONFIG_RATIO` times smaller on rotation and on translation, on up to
  :data:`CONFIG_PAIRS` pairs spread over the set) is taken;
  otherwise the error says what to pass.
"""

from __future__ import annotations

import numpy as np

from handeye_cli.core import se3
from handeye_cli.errors import HandeyeError, InputError
from handeye_cli.model import Configuration

MM_PER_M = 1000.0
#: A median translation at least this long (in the file's numbers) is millimetres ...
MM_ABOVE = 20.0
#: ... and at most this long is metres; in between the unit must be given.
M_BELOW = 5.0
#: The configuration is found when the other one's loop residuals are this many times larger.
CONFIG_RATIO = 3.0
#: ... on at most this many pairs, evenly spread over the set.
CONFIG_PAIRS = 40


def length_scale(T: np.ndarray, given: str | None, side: str, source: str, flag: str) -> tuple[float, str]:
    """Metres per file unit for one side's poses, and how it was decided (in words).

    Parameters
    ----------
    T : ndarray, shape (N, 4, 4)
        The side's poses as in the file.
    given : {"m", "mm"} or None
        The unit from the command line.
    side : str
        ``robot`` or ``camera``, for the message.
    flag : str
        The option that sets it, named in the message.
    """
    if given is not None:
        if given not in ("m", "mm"):
            raise InputError(f"{source}: {flag} {given!r}: expected m or mm")
        return (1.0 if given == "m" else 1.0 / MM_PER_M), f"{side} translations in {given} ({flag})"
    median = float(np.median(np.linalg.norm(T[:, :3, 3], axis=1)))
    if median >= MM_ABOVE:
        return 1.0 / MM_PER_M, (
            f"{side} translations read as mm (median length {median:.4g}: in metres that is no robot cell; "
            f"{flag} m to override)"
        )
    if median <= M_BELOW:
        return 1.0, f"{side} translations in m (median length {median:.4g})"
    raise InputError(
        f"{source}: {side} translations have a median length of {median:.4g}: metres or millimetres? "
        f"pass {flag} m or {flag} mm"
    )


def check_cov(value: object, name: str) -> np.ndarray:
    """A 6x6 covariance of ``[rotvec rad, translation]``: finite, symmetric (symmetrised), PSD."""
    try:
        S = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as err:
        raise InputError(f"{name}: expected a 6x6 matrix of numbers") from err
    if S.shape != (6, 6):
        raise InputError(f"{name}: expected a 6x6 covariance (rotvec rad, then translation), got {S.shape}")
    if not np.all(np.isfinite(S)):
        raise InputError(f"{name}: non-finite value (NaN or inf)")
    scale = max(float(np.max(np.abs(S))), np.finfo(float).tiny)
    if np.max(np.abs(S - S.T)) > 1e-9 * scale:
        raise InputError(f"{name}: covariance is not symmetric")
    S = 0.5 * (S + S.T)
    if np.min(np.linalg.eigvalsh(S)) < -1e-9 * scale:
        raise InputError(f"{name}: covariance is not positive semi-definite")
    return S


def inversion_jacobian(T: np.ndarray) -> np.ndarray:
    """d eps / d delta for ``inv(T @ exp_se3(delta)) = inv(T) @ exp_se3(eps)``, first order, (6, 6).

    With ``T = [R, t]``: ``eps_rot = -R w`` and ``eps_t = -R v - [t]x R w``.
    """
    R, t = T[:3, :3], T[:3, 3]
    tx = np.array([[0.0, -t[2], t[1]], [t[2], 0.0, -t[0]], [-t[1], t[0], 0.0]])
    J = np.zeros((6, 6))
    J[:3, :3] = -R
    J[3:, :3] = -tx @ R
    J[3:, 3:] = -R
    return J


def convert(T: np.ndarray, covs: list | None, scale: float, invert: bool) -> tuple[np.ndarray, list | None]:
    """Poses in metres, inverted when asked, with their covariances carried along (first order).

    Parameters
    ----------
    T : ndarray, shape (N, 4, 4)
        As in the file.
    covs : list of (6, 6) ndarray or None, or None
        Per pose, of the right perturbation, translation in the file's unit.
    scale : float
        Metres per file unit.
    invert : bool
        The file holds the inverse of the pose wanted.
    """
    out = se3.make_T(T[:, :3, :3], T[:, :3, 3] * scale)
    if invert:
        out_inv = se3.invert_T(out)
    else:
        out_inv = out
    if covs is None:
        return out_inv, None
    S = np.diag([1.0, 1.0, 1.0, scale, scale, scale])
    new: list[np.ndarray | None] = []
    for k, cov in enumerate(covs):
        if cov is None:
            new.append(None)
            continue
        c = S @ cov @ S
        if invert:
            J = inversion_jacobian(out[k])
            c = J @ c @ J.T
        new.append(0.5 * (c + c.T))
    return out_inv, new


def find_configuration(
    base_T_flange: np.ndarray, cam_T_target: np.ndarray, source: str
) -> tuple[Configuration, str]:
    """The configuration whose chain closes, or an InputError saying what to pass.

    Both readings are solved (Kronecker) and their loop residuals compared;
    eye-to-hand read as eye-in-hand is the robot poses inverted, so the
    answer holds only for the robot and camera conventions as read (the
    message says so).
    """
    from handeye_cli.core.solve import solve

    hint = "pass --configuration eye_in_hand or --configuration eye_to_hand"
    if len(base_T_flange) < 3:
        raise InputError(f"{source}: no configuration in the file; {hint}")
    # the two readings differ by tens of times on real sets: a spread subset decides, at a fraction
    # of the cost of a solve on hundreds of pairs
    take = np.unique(np.linspace(0, len(base_T_flange) - 1, min(len(base_T_flange), CONFIG_PAIRS)).round())
    P, C = base_T_flange[take.astype(int)], cam_T_target[take.astype(int)]
    loops = {}
    for cfg in Configuration:
        try:
            d = solve(P, C, cfg, solver="kronecker").diagnostics
            loops[cfg] = (float(d["loop_rot_rms_deg"]), float(d["loop_trans_rms_mm"]))
        except HandeyeError:
            loops[cfg] = (np.inf, np.inf)
    eih, eth = loops[Configuration.eye_in_hand], loops[Configuration.eye_to_hand]
    words = (
        f"loop residual {eih[0]:.3g} deg / {eih[1]:.3g} mm as eye_in_hand, "
        f"{eth[0]:.3g} deg / {eth[1]:.3g} mm as eye_to_hand"
    )
    for cfg, mine, other in (
        (Configuration.eye_in_hand, eih, eth),
        (Configuration.eye_to_hand, eth, eih),
    ):
        if np.all(np.isfinite(mine)) and all(o >= CONFIG_RATIO * m for m, o in zip(mine, other, strict=True)):
            return cfg, (
                f"configuration {cfg.value}, found from the data ({words}; for the robot and camera "
                "poses as read); --configuration to override"
            )
    raise InputError(
        f"{source}: no configuration in the file and the data do not decide it ({words}); {hint}"
    )
