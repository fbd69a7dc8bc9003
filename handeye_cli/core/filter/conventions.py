"""Conventions and units: inverted poses, a swapped configuration, millimetres for metres (section 5)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from handeye_cli.core import se3
from handeye_cli.core.filter._common import (
    CONVENTION_RATIO,
    MM_PER_M,
    PITCH_SIGNAL_RTOL,
    RESIDUAL_FLOOR,
    UNIT_RATIO_TOL,
    _robot_dof,
    _solve_motions,
)
from handeye_cli.core.filter.observability import SV_FAILURE, nontrivial_check
from handeye_cli.core.filter.pairs import motion_pairs
from handeye_cli.core.motions import check_pose_pairs, relative_motions, screw_invariants
from handeye_cli.core.names import Configuration
from handeye_cli.core.solve import loop_residuals
from handeye_cli.errors import InputError

#: A flange or a camera this far or more (metres) from its reference is no calibration cell: millimetres.
MM_SUSPECT_M = 20.0
#: The transform fixed to the world is at least this many times longer than the one fixed to the hand.
HAND_WORLD_RATIO = 2.0
#: The options that fix each mistake (``detect``, ``filter`` and ``solve`` take them).
ROBOT_FLAG = "--robot-poses flange_T_base"
CAMERA_FLAG = "--camera-poses-are target_T_cam"
LENGTH_FLAG = "--length-unit mm"
CAMERA_LENGTH_FLAG = "--camera-length-unit mm"
_HAND = {
    Configuration.eye_in_hand: "camera (flange_T_cam)",
    Configuration.eye_to_hand: "board (flange_T_target)",
}
_WORLD = {
    Configuration.eye_in_hand: "board (base_T_target)",
    Configuration.eye_to_hand: "camera (base_T_cam)",
}


@dataclass(frozen=True)
class ConventionReading:
    """One reading of the poses and how well the chain fits it.

    Attributes
    ----------
    robot_inverted : bool
        The robot poses were inverted (read as ``flange_T_base``).
    camera_inverted : bool
        The camera poses were inverted (read as ``target_T_cam``).
    description : str
        The reading in words.
    residual : float
        Normalised robot-world residual of the chain solved for this reading: RMS over frames of
        ``sqrt(angle^2 + (|t| / L)^2)`` of the loop residual (angle in radians, ``L = RMS |t_A|``);
        inf when the reading cannot be solved.
    loop_rot_rms_deg : float
        RMS loop rotation, degrees (inf when unsolved).
    loop_trans_rms_mm : float
        RMS loop translation, millimetres (inf when unsolved).
    hand_offset_m : float
        ``|t|`` of the solved transform fixed to the hand (eye-in-hand ``flange_T_cam``, eye-to-hand
        ``flange_T_target``), metres; NaN when unsolved.
    world_offset_m : float
        ``|t|`` of the solved transform fixed to the world (``base_T_target``, ``base_T_cam``), metres.
    """

    robot_inverted: bool
    camera_inverted: bool
    description: str
    residual: float
    loop_rot_rms_deg: float
    loop_trans_rms_mm: float
    hand_offset_m: float = float("nan")
    world_offset_m: float = float("nan")

    @property
    def hand_is_shorter(self) -> bool:
        """The hand-mounted transform is at most ``1 / HAND_WORLD_RATIO`` of the world one, as on every
        cell (a camera or board on the flange sits closer to it than the base to the board or camera)."""
        return bool(self.world_offset_m >= HAND_WORLD_RATIO * self.hand_offset_m)


@dataclass(frozen=True, eq=False)
class ConventionDiagnosis:
    """Outcome of :func:`diagnose_conventions`.

    Attributes
    ----------
    readings : tuple of ConventionReading
        The four readings, best (lowest residual) first. They fit in two pairs that no residual
        can separate: as given and both inverted (``A_i X = Y B_i`` inverted on both sides is
        ``A_i Y = X B_i``: X and Y swap), robot inverted and camera inverted (likewise); the
        order within a pair is noise.
    pitch_ratio : float or None
        Median ratio of camera to robot translation along the screw axes (1 when the units agree,
        1000 for a camera in mm); None when no motion translates along its axis.
    unit_note : str
        The unit check in words.
    camera_in_front_fraction : float
        Fraction of frames whose ``cam_T_target`` puts the target in front of the camera
        (``t_z > 0``, camera z forward, docs/frames.md#frames).
    camera_cheirality : str
        What that says about the camera poses, which decides between the two readings of a pair:
        ``"as given"`` (every target in front of the camera, and every inverted pose has the
        camera behind the board, ``t_z < 0`` in the target frame, as with OpenCV's boards whose
        z points away from the camera), ``"inverted"`` (every target behind the camera: those
        are ``target_T_cam``), or ``"undecided"`` (mixed signs, or a board z towards the camera).
    mistakes : tuple of str
        Codes of the likely mistakes: ``camera_in_mm``, ``robot_in_mm``, ``length_units``,
        ``robot_inverted``, ``camera_inverted``, ``robot_or_camera_inverted``, ``both_inverted``;
        empty when the data read as given.
    verdict : str
        ``"as given"``; ``"undetermined: ..."`` when no reading can be solved (no mistake is claimed,
        :func:`nontrivial_check` says why); or the likely mistakes in words with the residuals.
    """

    readings: tuple[ConventionReading, ...]
    pitch_ratio: float | None
    unit_note: str
    camera_in_front_fraction: float
    camera_cheirality: str
    mistakes: tuple[str, ...]
    verdict: str

    @property
    def ok(self) -> bool:
        """True when the data read as given (no mistake found)."""
        return not self.mistakes


def _pitch_ratio(A: np.ndarray, B: np.ndarray) -> float | None:
    """Median ``pitch_B / pitch_A`` over motions with a usable pitch (section 5), or None."""
    inv = screw_invariants(A, B)
    rms_a = np.sqrt(np.mean(np.sum(A[:, :3, 3] ** 2, axis=-1)))
    rms_b = np.sqrt(np.mean(np.sum(B[:, :3, 3] ** 2, axis=-1)))
    use = (
        inv.has_axis
        & ~inv.near_half_turn
        & (np.abs(inv.pitch_a_m) > PITCH_SIGNAL_RTOL * rms_a)
        & (np.abs(inv.pitch_b_m) > PITCH_SIGNAL_RTOL * rms_b)
    )
    if not use.any():
        return None
    return float(np.median(inv.pitch_b_m[use] / inv.pitch_a_m[use]))


def _near(value: float, target: float) -> bool:
    return target / UNIT_RATIO_TOL <= value <= target * UNIT_RATIO_TOL


def _reading(
    poses: dict[bool, tuple[np.ndarray, np.ndarray]],
    motions: dict[bool, tuple[np.ndarray, np.ndarray]],
    configuration: Configuration,
    dof: int,
    robot_inv: bool,
    camera_inv: bool,
) -> ConventionReading:
    """The reading's fit; ``poses[inverted] = (P, C)`` and ``motions[inverted] = (A, B)`` as given or
    inverted, formed once for the four readings (each side's motions depend on its own poses only)."""
    words = {
        (False, False): "as given",
        (True, False): "robot poses inverted",
        (False, True): "camera poses inverted",
        (True, True): "robot and camera poses inverted",
    }[(robot_inv, camera_inv)]
    P_r, C_r = poses[robot_inv][0], poses[camera_inv][1]
    fit = _solve_motions(P_r, C_r, motions[robot_inv][0], motions[camera_inv][1], configuration, dof)
    if fit is None:
        return ConventionReading(robot_inv, camera_inv, words, np.inf, np.inf, np.inf)
    rot_deg, trans_mm = loop_residuals(fit[0], fit[1], P_r, C_r, configuration)
    hand, world = (fit[0], fit[1]) if configuration is Configuration.eye_in_hand else (fit[1], fit[0])
    L = fit[2]
    residual = float(np.sqrt(np.mean(np.radians(rot_deg) ** 2 + (trans_mm / 1e3 / L) ** 2)))
    return ConventionReading(
        robot_inverted=robot_inv,
        camera_inverted=camera_inv,
        description=words,
        residual=residual,
        loop_rot_rms_deg=float(np.sqrt(np.mean(rot_deg**2))),
        loop_trans_rms_mm=float(np.sqrt(np.mean(trans_mm**2))),
        hand_offset_m=float(np.linalg.norm(hand[:3, 3])),
        world_offset_m=float(np.linalg.norm(world[:3, 3])),
    )


def diagnose_conventions(
    base_T_flange: np.ndarray,
    cam_T_target: np.ndarray,
    configuration: Configuration,
    *,
    dof: int | None = None,
    pairs: np.ndarray | None = None,
) -> ConventionDiagnosis:
    """Find inverted poses, a swapped configuration or millimetres for metres (docs/invariants-and-conventions.md).

    The screw invariants cannot tell conventions apart: inverting every
    robot pose, every camera pose, or swapping the configuration leaves each
    angle and pitch identical (and eye-in-hand read as eye-to-hand is exactly
    the robot poses inverted: ``P Y = X C`` is ``inv(P) X C = Y``). So each
    of the four readings (robot poses as given or inverted, times camera
    poses as given or inverted) is solved (scaled Kronecker, section 3) and
    its normalised robot-world residual ``A_i X = Y B_i`` compared: the true
    reading fits to the noise level.

    Section 5 says the others do not; two of them always fit as well.
    Inverting both sides of ``A_i X = Y B_i`` gives ``A_i^-1 Y = X B_i^-1``,
    the same chain with X and Y swapped, so the readings fit in pairs: as
    given with both inverted, and robot inverted with camera inverted. The
    residuals pick the pair (one side inverted when the given reading's
    residual is ``CONVENTION_RATIO`` times the better one-side reading's,
    and above rounding); the cheirality of the camera poses picks within
    it: a detected target lies in front of the camera (``cam_T_target``
    ``t_z > 0``, camera z forward), so camera poses with the target behind
    the camera in every frame are inverted, and camera poses with the target
    in front and the camera behind the board (OpenCV's board z points away
    from the camera) are not. Otherwise the verdict names both candidates.

    The length unit shows in the pitches, which the conventions do not
    change: camera over robot translation along the screw axes is 1 when
    the units agree and 1000 when the camera poses are in millimetres (on a
    4-DOF robot this needs a change of height). A side found in millimetres
    is rescaled before the readings are compared. Degrees for radians is
    checked at parsing, not here.

    Parameters
    ----------
    base_T_flange : ndarray, shape (N, 4, 4)
        Flange in base per frame as given, metres.
    cam_T_target : ndarray, shape (N, 4, 4)
        Target in camera per frame as given, metres.
    configuration : Configuration
        ``eye_in_hand`` or ``eye_to_hand`` as given.
    dof : {6, 4}, optional
        Robot model; ``None`` detects 4 when every rotation is about base z.
    pairs : ndarray, shape (M, 2), int, optional
        The frame pairs of the motions; default :func:`handeye_cli.core.filter.pairs.motion_pairs` (a
        caller that solves next passes the pairs it solves with, chosen once). Past ``SAMPLE_FRAMES``
        frames the readings are solved on an evenly spaced sample of them (its own pairs,
        ``SAMPLE_PAIRS_PER_FRAME`` per frame), the cheirality checked on every frame.

    Returns
    -------
    ConventionDiagnosis
        Readings ranked by residual, the pitch ratio, the camera cheirality, the mistakes found
        and the verdict in words (the caller turns a mistake into exit code 2).

    Raises
    ------
    InputError
        On malformed poses or a bad ``dof``.
    """
    configuration = Configuration(configuration)
    P, C, sampled = _checked_sample(base_T_flange, cam_T_target)
    dof_used, _, _ = _robot_dof(P, dof)
    if pairs is None or sampled is not None:
        pairs = motion_pairs(
            P, configuration, per_frame=SAMPLE_PAIRS_PER_FRAME if sampled is not None else None
        )
    pairs = np.asarray(pairs, dtype=int)
    A, B, _ = relative_motions(P, C, configuration, pairs)
    ratio = _pitch_ratio(A, B)
    P, C, unit_note, mistakes = _units(P, C, ratio)
    parts: list[str] = [unit_note] if mistakes else []
    if mistakes:  # a side rescaled to metres: its motions with it
        A, B, _ = relative_motions(P, C, configuration, pairs)
    P_inv, C_inv = se3.invert_T(P), se3.invert_T(C)
    poses = {False: (P, C), True: (P_inv, C_inv)}
    motions = {False: (A, B), True: relative_motions(P_inv, C_inv, configuration, pairs)[:2]}
    readings = {
        (r, c): _reading(poses, motions, configuration, dof_used, r, c)
        for r in (False, True)
        for c in (False, True)
    }
    C_all = (
        C if sampled is None else np.asarray(cam_T_target, dtype=float)
    )  # every frame's side of the camera
    in_front = float(np.mean(C_all[:, 2, 3] > 0))
    board_z = -np.einsum("ni,ni->n", C_all[:, :3, 2], C_all[:, :3, 3])  # z of the camera in the target frame
    if in_front == 0.0:
        cheirality = "inverted"
    elif in_front == 1.0 and np.all(board_z < 0):
        cheirality = "as given"
    else:
        cheirality = "undecided"
    geometric = [
        f
        for f in nontrivial_check(P, C, configuration, dof=dof_used, pairs=pairs).failures  # type: ignore[arg-type]
        if not f.startswith(SV_FAILURE)
    ]
    if geometric:
        # a degenerate motion lets every reading fit as well as the noise allows: no reading can be preferred
        parts.append(f"undetermined: the readings of the conventions cannot be told apart: {geometric[0]}")
    else:
        _inversions(readings, configuration, cheirality, mistakes, parts)
    return ConventionDiagnosis(
        readings=tuple(sorted(readings.values(), key=lambda rd: rd.residual)),
        pitch_ratio=ratio,
        unit_note=unit_note,
        camera_in_front_fraction=in_front,
        camera_cheirality=cheirality,
        mistakes=tuple(mistakes),
        verdict="; ".join(parts) if parts else "as given",
    )


#: Larger sets are diagnosed on this many evenly spaced frames: the readings differ by orders of magnitude
#: in residual, which a thousand frames show as well as a hundred thousand (four solves of these in 0.2 s).
SAMPLE_FRAMES = 1000
#: ... each in this many motion pairs (3,000 motions: the readings are told apart by orders of magnitude, and
#: four Kronecker solves of 10,000 motions were a second of a 100,000-pose check).
SAMPLE_PAIRS_PER_FRAME = 3


def _checked_sample(
    base_T_flange: np.ndarray, cam_T_target: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """The poses checked (:func:`check_pose_pairs`), or past ``SAMPLE_FRAMES`` frames an evenly spaced
    sample of them (and its indices); a bad pose in the sample is named by its index in the whole set."""
    P, C = np.asarray(base_T_flange), np.asarray(cam_T_target)
    n = P.shape[0] if P.ndim == 3 else 0
    if n <= SAMPLE_FRAMES or P.shape != (n, 4, 4) or C.shape != P.shape:
        return (*check_pose_pairs(base_T_flange, cam_T_target), None)
    pick = np.unique(np.linspace(0, n - 1, SAMPLE_FRAMES).round().astype(int))
    try:
        P, C = check_pose_pairs(P[pick], C[pick])
    except InputError:
        check_pose_pairs(base_T_flange, cam_T_target)  # the message with the index in the whole set
        raise
    return P, C, pick


def _median_length(T: np.ndarray) -> float:
    return float(np.median(np.linalg.norm(T[:, :3, 3], axis=-1)))


def _in_m(T: np.ndarray) -> np.ndarray:
    return se3.make_T(T[:, :3, :3], T[:, :3, 3] / MM_PER_M)


def _units(
    P: np.ndarray, C: np.ndarray, ratio: float | None
) -> tuple[np.ndarray, np.ndarray, str, list[str]]:
    """The poses in metres where a side looks like millimetres, the unit check in words, the mistakes.

    The pitch ratio compares the sides; the lengths themselves catch both sides in millimetres (ratio
    1) and a side in millimetres where no pitch is usable: a flange or a camera ``MM_SUSPECT_M`` or
    more from its reference is no calibration cell.
    """
    robot_m, camera_m = _median_length(P), _median_length(C)
    lengths = f"median lengths {robot_m:.4g} (robot) and {camera_m:.4g} (camera) in metres"
    robot_far, camera_far = robot_m >= MM_SUSPECT_M, camera_m >= MM_SUSPECT_M
    if ratio is not None and _near(ratio, MM_PER_M) or ratio is None and camera_far and not robot_far:
        how = f"pitch ratio camera/robot {ratio:.1f} along the screw axes" if ratio is not None else lengths
        note = (
            f"camera translations look like millimetres given for metres ({how}); pass {CAMERA_LENGTH_FLAG}"
        )
        return P, _in_m(C), note, ["camera_in_mm"]
    if ratio is not None and _near(ratio, 1.0 / MM_PER_M) or ratio is None and robot_far and not camera_far:
        how = (
            f"pitch ratio robot/camera {1.0 / ratio:.1f} along the screw axes"
            if ratio is not None
            else lengths
        )
        note = f"robot translations look like millimetres given for metres ({how}); pass {LENGTH_FLAG}"
        return _in_m(P), C, note, ["robot_in_mm"]
    if (ratio is None or _near(ratio, 1.0)) and robot_far and camera_far:
        note = (
            f"robot and camera translations both look like millimetres given for metres ({lengths}: no "
            f"calibration cell); pass {LENGTH_FLAG}"
        )
        return _in_m(P), _in_m(C), note, ["all_in_mm"]
    if ratio is None:
        note = "units not checked: no motion translates along its rotation axis (on a 4-DOF robot: no change of height)"
        return P, C, note, []
    if _near(ratio, 1.0):
        return P, C, f"units agree (pitch ratio camera/robot {ratio:.3f} along the screw axes)", []
    note = (
        f"robot and camera translations disagree by a factor {ratio:.4g} along the screw axes; "
        f"check the length units of both ({LENGTH_FLAG.split()[0]}, {CAMERA_LENGTH_FLAG.split()[0]})"
    )
    return P, C, note, ["length_units"]


def _inversions(
    readings: dict[tuple[bool, bool], ConventionReading],
    configuration: Configuration,
    cheirality: str,
    mistakes: list[str],
    parts: list[str],
) -> None:
    """Add the inversion found, if any: the residuals pick the pair of readings, the cheirality of the
    camera poses within it and, where it cannot, the lengths of the two solved transforms."""
    given, both = readings[False, False], readings[True, True]
    robot, camera = readings[True, False], readings[False, True]
    one_side = min(robot.residual, camera.residual)
    other = (
        Configuration.eye_to_hand if configuration is Configuration.eye_in_hand else Configuration.eye_in_hand
    )
    swapped = f"or the set-up is {other.value}, not {configuration.value}"
    fixed = " after the unit fix" if mistakes and mistakes[0] != "length_units" else ""
    contrast = f"residual {one_side:.1e} vs {given.residual:.2g} as given{fixed}"
    by_size = (
        f"the {_HAND[configuration]} solves {robot.hand_offset_m:.3g} m from the flange reading the robot "
        f"poses inverted, {camera.hand_offset_m:.3g} m reading the camera poses inverted"
    )
    if given.residual > max(CONVENTION_RATIO * one_side, RESIDUAL_FLOOR):
        # one side is inverted; the residuals cannot say which, the target's side of the camera can
        if cheirality == "undecided" and robot.hand_is_shorter != camera.hand_is_shorter:
            cheirality = "as given" if robot.hand_is_shorter else "inverted"
            reason = f"; {by_size}"
        else:
            reason = ""
        if cheirality == "inverted":
            mistakes.append("camera_inverted")
            why = reason or ": the target lies behind the camera in every frame"
            parts.append(
                f"camera poses look inverted (target_T_cam given for cam_T_target{why}): {contrast}; "
                f"pass {CAMERA_FLAG}"
            )
        elif cheirality == "as given":
            mistakes.append("robot_inverted")
            why = reason or (
                "; the camera poses put the target in front of the camera and the camera behind the board, "
                "so they read as cam_T_target"
            )
            parts.append(
                f"robot poses look inverted (flange_T_base given for base_T_flange), {swapped} ({why[2:]}): "
                f"{contrast}; pass {ROBOT_FLAG}"
            )
        else:
            mistakes.append("robot_or_camera_inverted")
            parts.append(
                "robot or camera poses look inverted (flange_T_base given for base_T_flange, or "
                f"target_T_cam for cam_T_target; both fit equally), {swapped}: {contrast}; pass "
                f"{ROBOT_FLAG} or {CAMERA_FLAG}"
            )
    elif np.isfinite(given.residual) and (
        cheirality == "inverted"
        or cheirality == "undecided"
        and both.hand_is_shorter
        and not given.hand_is_shorter
    ):
        mistakes.append("both_inverted")
        why = (
            "the target lies behind the camera in every frame"
            if cheirality == "inverted"
            else f"as given the {_HAND[configuration]} solves {given.hand_offset_m:.3g} m from the flange and "
            f"the {_WORLD[configuration]} {given.world_offset_m:.3g} m from the base, the two swapped"
        )
        parts.append(
            "robot and camera poses both look inverted (flange_T_base given for base_T_flange and "
            f"target_T_cam for cam_T_target): {why}, and only inverting both sides keeps the chain "
            f"consistent (residual {both.residual:.1e} either way); pass {ROBOT_FLAG} and {CAMERA_FLAG}"
        )
    elif not np.isfinite(given.residual) and not np.isfinite(one_side):
        parts.append("undetermined: no reading of the poses could be solved (see nontrivial_check)")
