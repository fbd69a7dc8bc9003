"""Half-turn-symmetric boards: which of the two readings of each image is the target frame.

A chessboard whose inner-corner counts are both odd or both even maps onto
itself under a half turn about its centre, colours included
(``BoardSpec.half_turn_permutation``).
An image then fits two readings, ``cam_T_target`` and ``cam_T_target @ F``
with ``F = BoardSpec.half_turn_T()``, and no detector can tell them apart.
Over a session they differ: the target is one rigid body, so

* eye-in-hand (``P X C = Y``): for frames i, j the robot's motion
  ``P_i^-1 P_j`` and the camera's ``C_i C_j^-1`` are conjugate, and
* eye-to-hand (``P Y = X C``): ``P_i^-1 P_j`` and ``C_i^-1 C_j`` are,

so their rotation angles (a screw invariant, independent of the unknown
``X``, ``Y``) must agree. Reading frame j the other way composes the camera
motion with a half turn about the board normal, which changes its angle by
up to 180 deg: only the *relative* reading of two frames is observable,
never the global one (the board is physically the same after a half turn).

``resolve_half_turn`` therefore

1. scores every pair of frames both ways (same reading / opposite
   readings) by ``|angle(robot motion) - angle(camera motion)|``;
2. takes the typical residual of the better hypothesis (the median over
   pairs) as the noise level and calls a pair decisive when the other
   hypothesis is worse by ``max(MIN_MARGIN_DEG, MARGIN_FACTOR x noise)``
   and the better one fits within that margin (an outlier pose fits neither);
3. joins frames by decisive pairs, strongest first (a maximum spanning
   forest with the parity of each edge; a later pair contradicting it is
   counted as a conflict);
4. fixes the global reading by a convention: in the earliest frame of the
   largest group, the target x axis points to the image's right
   (``R[0, 0] >= 0``, the reading ``canonical_reading`` gives one image);
5. leaves frames outside that group undecided: nothing links them to it.

Pure numpy; no OpenCV.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from handeye_cli.core.board import BoardSpec
from handeye_cli.core.pnp import Detection
from handeye_cli.core.se3 import _skew, rotation_angle

#: A pair decides its two frames' relative reading when the other reading is worse by this much, deg ...
MIN_MARGIN_DEG = 5.0
#: ... or by this many times the session's typical angle residual, if that is larger.
MARGIN_FACTOR = 10.0
_HALF_TURN_R = np.diag([-1.0, -1.0, 1.0])


def half_turned(det: Detection, board: BoardSpec) -> Detection:
    """The other reading of a detection of a symmetric board: ids half-turned, pose ``@ F``.

    Point ``k`` of one reading is point ``perm[k]`` of the other, and
    ``object_points()[perm[k]] = F @ object_points()[k]``, so the pose
    becomes ``cam_T_target @ F`` (``F`` is its own inverse) with no new
    fit; the covariance (target-frame perturbation, ``pnp.Detection``) is
    carried through the adjoint of ``F^-1``.
    """
    perm = board.half_turn_permutation()
    if perm is None:
        raise ValueError(f"board ({board.type}): not symmetric under a half turn")
    F = board.half_turn_T()
    ids = perm[det.point_ids]
    order = np.argsort(ids)
    pose = cov = None
    if det.cam_T_target is not None:
        pose = det.cam_T_target @ F
    if det.cov_cam_T_target is not None:
        Rt = F[:3, :3].T
        J = np.zeros((6, 6))
        J[:3, :3] = Rt
        J[3:, 3:] = Rt
        J[3:, :3] = -Rt @ _skew(F[:3, 3])
        cov = J @ det.cov_cam_T_target @ J.T
    return Detection(
        ok=det.ok,
        reason=det.reason,
        corners_px=det.corners_px[order],
        point_ids=ids[order],
        cam_T_target=pose,
        reproj_rms_px=det.reproj_rms_px,
        cov_cam_T_target=cov,
        half_turn_ambiguous=det.half_turn_ambiguous,
        detail=det.detail,
    )


def canonical_reading(det: Detection, board: BoardSpec) -> Detection:
    """One image's reading by convention: the target x axis points to the image's right (``R[0, 0] >= 0``)."""
    if det.cam_T_target is None or det.cam_T_target[0, 0] >= 0:
        return det
    return half_turned(det, board)


@dataclass(frozen=True, kw_only=True, eq=False)
class HalfTurnResolution:
    """Per frame: turn the given reading by a half turn, and whether that was decided."""

    rotate: np.ndarray  # (N,) bool: use cam_T_target @ F instead of the given reading
    decided: np.ndarray  # (N,) bool: False where nothing links the frame to the reference
    reference: int | None  # index of the frame whose reading fixed the convention
    noise_deg: float  # typical |robot angle - camera angle| of the better hypothesis over pairs
    margin_deg: float  # how much worse the other hypothesis must be for a pair to decide
    n_decisive_pairs: int
    n_conflicts: int  # decisive pairs that contradict the chosen readings
    detail: str  # one line for humans


def resolve_half_turn(
    cam_T_target: np.ndarray, base_T_flange: np.ndarray, configuration: str
) -> HalfTurnResolution:
    """Choose each frame's reading of a half-turn-symmetric board from the robot's motion (module doc).

    Parameters
    ----------
    cam_T_target : ndarray, shape (N, 4, 4)
        One reading per frame (any), m.
    base_T_flange : ndarray, shape (N, 4, 4)
        The robot's flange pose at each frame, m.
    configuration : str
        ``"eye_in_hand"`` or ``"eye_to_hand"``.

    Returns
    -------
    HalfTurnResolution
        Nothing is decided with fewer than two frames, or where no pair of
        frames tells the readings apart (e.g. only pure 90 deg turns).
    """
    C = np.asarray(cam_T_target, dtype=float).reshape(-1, 4, 4)
    P = np.asarray(base_T_flange, dtype=float).reshape(-1, 4, 4)
    if configuration not in ("eye_in_hand", "eye_to_hand"):
        raise ValueError(f"configuration must be eye_in_hand or eye_to_hand, got {configuration!r}")
    n = len(C)
    none = np.zeros(n, dtype=bool)
    if n < 2:
        return HalfTurnResolution(
            rotate=none,
            decided=none.copy(),
            reference=None,
            noise_deg=float("nan"),
            margin_deg=float("nan"),
            n_decisive_pairs=0,
            n_conflicts=0,
            detail=f"undecided: {n} frame(s) with the board and a robot pose; the corner order of a "
            "half-turn-symmetric board needs at least 2 (better 3 or more, with turns other than 90 deg)",
        )
    i, j = np.triu_indices(n, 1)
    RP, RC = P[:, :3, :3], C[:, :3, :3]
    robot = np.degrees(rotation_angle(np.swapaxes(RP[i], -1, -2) @ RP[j]))
    if configuration == "eye_in_hand":
        same = RC[i] @ np.swapaxes(RC[j], -1, -2)
        other = RC[i] @ _HALF_TURN_R @ np.swapaxes(RC[j], -1, -2)
    else:
        same = np.swapaxes(RC[i], -1, -2) @ RC[j]
        other = same @ _HALF_TURN_R
    e_same = np.abs(robot - np.degrees(rotation_angle(same)))
    e_other = np.abs(robot - np.degrees(rotation_angle(other)))
    best = np.minimum(e_same, e_other)
    noise = float(np.median(best))
    margin = max(MIN_MARGIN_DEG, MARGIN_FACTOR * noise)
    gap = np.abs(e_same - e_other)
    decisive = (gap > margin) & (best < margin)
    differ = e_other < e_same

    # Maximum spanning forest with parities (union-find), strongest pairs first.
    parent = np.arange(n)
    parity = np.zeros(n, dtype=bool)  # relative to the root of the frame's tree

    def find(a: int) -> tuple[int, bool]:
        p = False
        while parent[a] != a:
            p ^= parity[a]
            a = parent[a]
        return a, p

    order = np.flatnonzero(decisive)[np.argsort(-gap[decisive], kind="stable")]
    for k in order:
        (ra, pa), (rb, pb) = find(int(i[k])), find(int(j[k]))
        if ra != rb:
            parent[rb] = ra
            parity[rb] = pa ^ pb ^ bool(differ[k])
    roots = np.array([find(a)[0] for a in range(n)])
    rel = np.array([find(a)[1] for a in range(n)])
    conflicts = int(np.count_nonzero(decisive & ((rel[i] ^ rel[j]) != differ)))
    sizes = np.bincount(roots, minlength=n)
    biggest = int(np.argmax(sizes))  # ties: the group of the earliest root
    decided = roots == biggest
    if sizes[biggest] < 2:
        return HalfTurnResolution(
            rotate=none,
            decided=none.copy(),
            reference=None,
            noise_deg=noise,
            margin_deg=margin,
            n_decisive_pairs=int(decisive.sum()),
            n_conflicts=conflicts,
            detail=f"undecided: no pair of the {n} frames tells the two readings apart (robot and camera "
            f"rotation angles agree both ways within {margin:.1f} deg); add views with turns other than 90 deg",
        )
    reference = int(np.flatnonzero(decided)[0])
    flip_ref = C[reference, 0, 0] < 0  # the convention: target x to the image's right
    rotate = decided & (rel ^ rel[reference] ^ flip_ref)
    n_dec = int(decided.sum())
    detail = (
        f"{n_dec} of {n} frames decided from {int(decisive.sum())} decisive frame pairs (noise {noise:.2f} deg, "
        f"margin {margin:.1f} deg, {conflicts} conflicting); reference frame {reference}"
    )
    return HalfTurnResolution(
        rotate=rotate,
        decided=decided,
        reference=reference,
        noise_deg=noise,
        margin_deg=margin,
        n_decisive_pairs=int(decisive.sum()),
        n_conflicts=conflicts,
        detail=detail,
    )
