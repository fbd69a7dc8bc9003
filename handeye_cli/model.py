"""Shared vocabulary of the artefacts: enums, artefact kinds and the pose encoding.

The numpy-free names (``Configuration``, ``KINDS``, ``schema_id``) live in
``handeye_cli.core.names``, which imports nothing of ours; they are re-exported here.

Artefacts are plain JSON-compatible dicts, validated against
``schemas/<kind>.v<N>.json`` on read and on write (``handeye_cli.io``). The
dict read from a file is kept as it is, so writing it again gives the same
bytes; stages build new dicts from numpy results with the helpers below.
"""

from __future__ import annotations

import numpy as np

from handeye_cli.core import se3
from handeye_cli.core.names import KINDS, Configuration, schema_id
from handeye_cli.errors import InputError

__all__ = ["KINDS", "Configuration", "pose_from_dict", "pose_to_dict", "schema_id"]


def pose_to_dict(a_T_b: np.ndarray) -> dict:
    """Encode one rigid transform as ``{translation_m, quat_xyzw}`` (plain floats)."""
    T = np.asarray(a_T_b, dtype=float)
    return {
        "translation_m": [float(v) for v in T[:3, 3]],
        "quat_xyzw": [float(v) for v in se3.quat_xyzw_from_matrix(T[:3, :3])],
    }


def pose_from_dict(value: object, name: str) -> np.ndarray:
    """Decode ``{translation_m, quat_xyzw}`` or a 4x4 nested list into a 4x4 array.

    Raises
    ------
    InputError
        Naming ``name`` when the value is neither form or not a rigid transform.
    """
    if isinstance(value, dict):
        try:
            t = np.asarray(value["translation_m"], dtype=float)
            q = np.asarray(value["quat_xyzw"], dtype=float)
        except (KeyError, TypeError, ValueError) as err:
            raise InputError(f"{name}: expected translation_m and quat_xyzw ({err})") from err
        if t.shape != (3,) or q.shape != (4,):
            raise InputError(f"{name}: expected 3 translation and 4 quaternion values")
        if not np.all(np.isfinite(t)) or not np.all(np.isfinite(q)):
            raise InputError(f"{name}: pose has non-finite values (NaN or inf)")
        n = np.linalg.norm(q)
        if abs(n - 1.0) > 1e-3:
            raise InputError(f"{name}: quaternion norm is {n:.6g}, expected 1; order [x, y, z, w]?")
        return se3.make_T(se3.matrix_from_quat_xyzw(q), t)
    try:
        T = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as err:
        raise InputError(f"{name}: expected a 4x4 matrix or translation_m + quat_xyzw") from err
    if T.shape != (4, 4):
        raise InputError(f"{name}: expected a 4x4 matrix, got shape {T.shape}")
    return se3.check_se3(T, name)
