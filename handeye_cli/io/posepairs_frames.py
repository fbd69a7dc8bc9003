"""The frames of a pose set built from pose pairs, and their view (split from :mod:`handeye_cli.io.posepairs`).

A table's poses become the pose set's frames (dicts, as the schema has them); the arrays those frames decode
to are kept for the pose set's view (:func:`pose_set_view`), so that 100,000 frames are not decoded back
(docs/large-sets.md#reading).
"""

from __future__ import annotations

import contextlib
import gc
from collections.abc import Iterator
from typing import TYPE_CHECKING

import numpy as np

from handeye_cli.io import pairs_formats as fmt
from handeye_cli.model import Configuration

if TYPE_CHECKING:
    from handeye_cli.io.views import PoseSet


def _poses_as_dicts(T: np.ndarray) -> tuple[list[dict], np.ndarray | None]:
    """``pose_to_dict`` of every transform of a stack, converted in one go (100,000 poses in a second), and
    the transforms those dicts decode to (``PoseSet.from_doc``'s numbers: the same quaternions, the same
    conversion), None where that decoding would refuse one."""
    from handeye_cli.core import se3

    t_m, q_xyzw = np.array(T[:, :3, 3]), se3.quat_xyzw_from_matrix(T[:, :3, :3])
    t, q = t_m.tolist(), q_xyzw.tolist()
    ok = bool(np.all(np.isfinite(t_m)) and np.all(np.isfinite(q_xyzw)))
    ok = ok and not np.any(np.abs(np.linalg.norm(q_xyzw, axis=-1) - 1.0) > 1e-3)
    decoded = se3.make_T(se3.matrix_from_quat_xyzw(q_xyzw), t_m) if ok else None
    return [{"translation_m": a, "quat_xyzw": b} for a, b in zip(t, q, strict=True)], decoded


#: The frames list the last table read here built and the (P, C) its poses decode to, for its view
#: (:func:`pose_set_view`): at most one entry, taken by the view.
_DECODED: list[tuple[list, np.ndarray, np.ndarray]] = []


def pose_set_view(doc: dict, source: str) -> PoseSet:
    """The pose set's view, as ``PoseSet.from_doc(doc, source)`` makes it; of the pose set a table read here
    has just built, from the arrays its frames were written from (the same numbers, bit for bit) instead
    of decoding 100,000 frames' dicts back (a second at 100,000 pairs)."""
    from handeye_cli.io.views import PoseSet, read_only

    frames = doc.get("frames")
    entry = _DECODED.pop() if _DECODED else None
    if entry is None or entry[0] is not frames or len(frames) != len(entry[1]):
        return PoseSet.from_doc(doc, source)
    return PoseSet(
        source=source,
        raw=doc,
        configuration=Configuration(doc["configuration"]),
        dof=doc.get("dof"),
        indices=[f["index"] for f in frames],
        base_T_flange=read_only(entry[1]),
        cam_T_target=read_only(entry[2]),
    )


@contextlib.contextmanager
def gc_paused() -> Iterator[None]:
    """The cyclic garbage collector off while a large document of plain (acyclic) containers is built or
    decoded: the frames of 100,000 pose pairs are two million dicts and lists, and the collections their
    allocation triggers, each walking every container made so far, were half of the build's time.

    On the way out, every object is moved to the oldest generation (``gc.freeze()``, ``gc.unfreeze()``: a
    list splice, no walk): left in the youngest, the two million would be walked by the next young
    collection and by each of the ten middle ones that followed (0.4 s of a 100,000-pair solve)."""
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        gc.freeze()
        gc.unfreeze()
        if enabled:
            gc.enable()


def _frames(raw: fmt.RawPairs, P, cov_P, C, cov_C) -> list[dict]:
    """The pose set's frames: index, stamp, robot pose and the cam0 observation (covariances carried)."""
    with gc_paused():
        return _frames_of(raw, P, cov_P, C, cov_C)


def _stamps_ns(raw: fmt.RawPairs, n: int) -> list | None:
    """Every pair's ``stamp_ns`` at once (``int(round(stamp * 1e9))``, both rounding half to even), or None
    where a pair has none or one beyond int64 (the frame-by-frame loop then)."""
    if raw.stamps_ns is not None:
        return [int(v) for v in raw.stamps_ns]
    if len(raw.stamps_s) != n or any(v is None for v in raw.stamps_s):
        return None
    try:
        s = np.asarray(raw.stamps_s, dtype=float)
    except (TypeError, ValueError):
        return None
    if s.shape != (n,) or not np.all(np.abs(s) < 9e9):  # 9e18 ns: int64 (and NaN refused)
        return None
    return [int(v) for v in np.round(s * 1e9).astype(np.int64).tolist()]


def _frames_of(raw: fmt.RawPairs, P, cov_P, C, cov_C) -> list[dict]:
    indices = raw.indices if raw.indices is not None else list(range(len(P)))
    (robot, P_view), (camera, C_view) = _poses_as_dicts(P), _poses_as_dicts(C)
    _DECODED.clear()
    stamps = _stamps_ns(raw, len(P)) if cov_P is None and cov_C is None else None
    if stamps is not None:  # the usual table: each frame in one expression, as the loop below builds it
        frames = [
            {
                "index": int(i),
                "stamp_ns": t,
                "base_T_flange": r,
                "observations": [{"camera_id": "cam0", "cam_T_target": c}],
            }
            for i, t, r, c in zip(indices, stamps, robot, camera, strict=True)
        ]
        if P_view is not None and C_view is not None:
            _DECODED.append((frames, P_view, C_view))
        return frames
    frames = []
    for k in range(len(P)):
        frame: dict = {"index": int(indices[k])}
        stamp = raw.stamps_s[k] if k < len(raw.stamps_s) else None
        if raw.stamps_ns is not None:
            frame["stamp_ns"] = int(raw.stamps_ns[k])
        elif stamp is not None:
            frame["stamp_ns"] = int(round(float(stamp) * 1e9))
        frame["base_T_flange"] = robot[k]
        if cov_P is not None and cov_P[k] is not None:
            frame["cov_base_T_flange"] = cov_P[k].tolist()
        obs: dict = {"camera_id": "cam0", "cam_T_target": camera[k]}
        if cov_C is not None and cov_C[k] is not None:
            obs["cov_cam_T_target"] = cov_C[k].tolist()
        frame["observations"] = [obs]
        frames.append(frame)
    if P_view is not None and C_view is not None and cov_C is None:  # else the view decodes the frames
        _DECODED.append((frames, P_view, C_view))
    return frames
