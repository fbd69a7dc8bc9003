"""Robot poses as controllers report them, to ``base_T_flange`` in metres (docs/recordings.md).

=================  ==========================  ======  ==============================================
preset             columns                     length  orientation
=================  ==========================  ======  ==============================================
``kuka``           x y z a b c                 mm      deg, ``R = Rz(A) Ry(B) Rx(C)``
``fanuc``          x y z w p r                 mm      deg, fixed axes X-Y-Z: ``R = Rz(R) Ry(P) Rx(W)``
``yaskawa``        x y z w p r                 mm      as ``fanuc`` (Yaskawa's Rx Ry Rz are the same)
``abb``            x y z q1 q2 q3 q4           mm      quaternion, w first
``ur``             x y z rx ry rz              m       rotation vector, rad
``scara``          x y z u                     mm      ``R = Rz(u)``, deg
``visp``           tx ty tz tux tuy tuz        m       theta-u rotation vector, rad (``vpPoseVector``)
``ros``            x y z qx qy qz qw           m       quaternion x, y, z, w
``generic``        x y z a1 a2 a3              any     Euler angles, any sequence, deg or rad
=================  ==========================  ======  ==============================================

Degrees read as radians (or the reverse) is the commonest wrong calibration,
and it can only happen where angles arrive as Euler angles or rotation
vectors, so it is checked there: a rotation vector longer than pi is in
degrees, and Euler angles of a degree preset that all lie within +-3.2 yet
spread widely over many rows are in radians.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from handeye_cli.core import se3
from handeye_cli.errors import InputError

#: Length units -> metres.
LENGTH_UNITS = {"m": 1.0, "cm": 1e-2, "mm": 1e-3}
#: Angle units -> radians.
ANGLE_UNITS = {"rad": 1.0, "deg": np.pi / 180.0}

# The radians-for-degrees check: Euler angles of a degree preset all within this bound (|pi| plus
# rounding) ...
_RADIAN_BOUND = 3.2
# ... over at least this many rows ...
_RADIAN_MIN_ROWS = 4
# ... spreading at least this much in some column: 0.2 rad is 11 deg of motion, while 0.2 deg is
# too little rotation for any calibration, so real degree data never looks like this.
_RADIAN_MIN_SPREAD = 0.2
# A rotation vector's norm is at most pi; allow what a controller's rounding adds.
_ROTVEC_SLACK = 1e-3


@dataclass(frozen=True)
class Preset:
    """A controller's pose convention."""

    columns: tuple[str, ...]  # CSV header names, in order
    length_unit: str  # key of LENGTH_UNITS
    rotation: str  # "euler", "rotvec", "quat_xyzw", "quat_wxyz", "yaw"
    angle_unit: str = "rad"  # key of ANGLE_UNITS, for euler / rotvec / yaw
    euler_seq: str = ""  # matrix_from_euler sequence (upper: intrinsic, lower: extrinsic)


PRESETS: dict[str, Preset] = {
    "kuka": Preset(("x", "y", "z", "a", "b", "c"), "mm", "euler", "deg", "ZYX"),
    # fixed axes x then y then z: R = Rz(R) Ry(P) Rx(W)
    "fanuc": Preset(("x", "y", "z", "w", "p", "r"), "mm", "euler", "deg", "xyz"),
    "yaskawa": Preset(("x", "y", "z", "w", "p", "r"), "mm", "euler", "deg", "xyz"),
    "abb": Preset(("x", "y", "z", "q1", "q2", "q3", "q4"), "mm", "quat_wxyz"),
    "ur": Preset(("x", "y", "z", "rx", "ry", "rz"), "m", "rotvec"),
    "scara": Preset(("x", "y", "z", "u"), "mm", "yaw", "deg"),
    "visp": Preset(("tx", "ty", "tz", "tux", "tuy", "tuz"), "m", "rotvec"),
    "ros": Preset(("x", "y", "z", "qx", "qy", "qz", "qw"), "m", "quat_xyzw"),
}
#: Columns of the generic form.
GENERIC_COLUMNS = ("x", "y", "z", "a1", "a2", "a3")


def preset_for(
    name: str, *, euler_seq: str = "ZYX", angle_unit: str = "deg", length_unit: str = "mm"
) -> Preset:
    """The named preset, or the generic form built from its three options.

    Raises
    ------
    InputError
        On an unknown preset, unit or Euler sequence.
    """
    if name != "generic":
        if name not in PRESETS:
            raise InputError(f"pose format {name!r} is not one of {', '.join([*PRESETS, 'generic'])}")
        return PRESETS[name]
    if length_unit not in LENGTH_UNITS:
        raise InputError(f"length unit {length_unit!r} is not one of {', '.join(LENGTH_UNITS)}")
    if angle_unit not in ANGLE_UNITS:
        raise InputError(f"angle unit {angle_unit!r} is not one of {', '.join(ANGLE_UNITS)}")
    se3.matrix_from_euler(np.zeros(3), euler_seq)  # validates the sequence with its own message
    return Preset(GENERIC_COLUMNS, length_unit, "euler", angle_unit, euler_seq)


def _check_units(angles: np.ndarray, preset: Preset, name: str) -> None:
    if preset.rotation == "rotvec":
        norms = np.linalg.norm(angles, axis=-1)
        if np.any(norms > np.pi + _ROTVEC_SLACK):
            i = int(np.argmax(norms))
            raise InputError(
                f"{name} pose {i}: rotation vector length {norms[i]:.4g} exceeds pi; "
                f"{name} rotation vectors are in radians, these look like degrees"
            )
        return
    if preset.angle_unit == "rad":
        if np.any(np.abs(angles) > 2 * np.pi + _ROTVEC_SLACK):
            i = int(np.argmax(np.max(np.abs(angles), axis=-1)))
            raise InputError(
                f"{name} pose {i}: angle beyond 2 pi ({angles[i].tolist()}); degrees given as radians?"
            )
        return
    spread = float(np.max(np.ptp(angles, axis=0))) if angles.size else 0.0
    if (
        len(angles) >= _RADIAN_MIN_ROWS
        and np.all(np.abs(angles) <= _RADIAN_BOUND)
        and spread >= _RADIAN_MIN_SPREAD
    ):
        raise InputError(
            f"{name}: all {len(angles)} poses have angles within +-{_RADIAN_BOUND} spreading {spread:.3g}; "
            f"{name} angles are in degrees, these look like radians"
        )


def poses_from_controller(rows: np.ndarray, preset: str, **generic: str) -> np.ndarray:
    """Convert controller pose rows to ``base_T_flange`` (module table).

    Parameters
    ----------
    rows : ndarray, shape (N, C)
        One pose per row, columns in the preset's order (``PRESETS[preset].columns``),
        in the controller's units.
    preset : str
        A key of ``PRESETS``, or ``"generic"``.
    **generic : str
        For ``"generic"``: ``euler_seq`` (``"ZYX"``; upper case intrinsic, lower
        case extrinsic), ``angle_unit`` (``"deg"`` / ``"rad"``) and
        ``length_unit`` (``"mm"`` / ``"cm"`` / ``"m"``).

    Returns
    -------
    ndarray, shape (N, 4, 4)
        ``base_T_flange``, flange in base, metres.

    Raises
    ------
    InputError
        On a wrong column count, non-finite values, a zero quaternion, or angles
        in the wrong unit (see the module docstring).
    """
    spec = preset_for(preset, **generic)
    values = np.asarray(rows, dtype=float)
    if values.ndim != 2 or values.shape[1] != len(spec.columns):
        raise InputError(
            f"{preset} poses: expected {len(spec.columns)} columns ({', '.join(spec.columns)}), "
            f"got shape {values.shape}"
        )
    if not np.all(np.isfinite(values)):
        i = int(np.argmax(~np.all(np.isfinite(values), axis=1)))
        raise InputError(f"{preset} pose {i}: non-finite value in {values[i].tolist()}")
    t = values[:, :3] * LENGTH_UNITS[spec.length_unit]
    rot = values[:, 3:]
    if spec.rotation in ("euler", "rotvec", "yaw"):
        _check_units(rot, spec, preset)
        rot = rot * ANGLE_UNITS[spec.angle_unit]
    if spec.rotation == "euler":
        R = se3.matrix_from_euler(rot, spec.euler_seq)
    elif spec.rotation == "rotvec":
        R = se3.matrix_from_rotvec(rot)
    elif spec.rotation == "yaw":
        R = se3.Rz(rot[:, 0])
    else:
        quat = se3.quat_xyzw_from_wxyz(rot) if spec.rotation == "quat_wxyz" else rot
        norms = np.linalg.norm(quat, axis=-1)
        if np.any(np.abs(norms - 1.0) > 1e-3):
            i = int(np.argmax(np.abs(norms - 1.0)))
            order = "w, x, y, z" if spec.rotation == "quat_wxyz" else "x, y, z, w"
            raise InputError(
                f"{preset} pose {i}: quaternion norm is {norms[i]:.6g}, expected 1; order {order}?"
            )
        R = se3.matrix_from_quat_xyzw(quat)
    return se3.make_T(R, t)
