"""A camera rig: ``cam0_T_camK`` from frames where cam0 and camK see the board (docs/intrinsics.md).

Each camera's intrinsics are calibrated alone first (``intrinsics.calibrate``) and held fixed; the
transform starts from ``cv2.stereoCalibrate`` (``cv2.fisheye.stereoCalibrate`` for equidistant)
with ``CALIB_FIX_INTRINSIC`` and is refined jointly with cam0's board pose in every frame
(Gauss-Newton on both cameras' corners, SciPy ``least_squares``). Its covariance is our own:
``sigma^2 (J^T J)^-1`` with the frame poses eliminated, ``sigma^2`` from the residuals, plus the
intrinsics' uncertainty carried through ``G = d(rig)/d(intrinsics) = -H^-1 J^T J_intrinsics``
(``G cov_intrinsics G^T``), since the intrinsics come from the same noisy corners.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from handeye_cli.core import se3
from handeye_cli.core.intrinsics import IntrinsicsResult, View, project
from handeye_cli.errors import UnsolvableError

MIN_FRAMES = 3


@dataclass(kw_only=True)
class RigResult:
    """``cam0_T_cam`` (4x4, m) and the covariance of ``[rotvec rad, t m]`` of ``camK_T_cam0``."""

    camera_id: str
    cam0_T_cam: np.ndarray
    camK_T_cam0_params: np.ndarray  # (6,) rotvec, t: what the covariance is over
    cov: np.ndarray  # (6, 6)
    rms_px: float
    n_frames: int
    corner_sigma_px: float

    @property
    def sigma_rot_deg(self) -> np.ndarray:
        return np.rad2deg(np.sqrt(np.diag(self.cov)[:3]))

    @property
    def sigma_t_mm(self) -> np.ndarray:
        return 1e3 * np.sqrt(np.diag(self.cov)[3:])


def common_points(v0: View, vk: View, ids0: np.ndarray, idsk: np.ndarray) -> tuple[View, View] | None:
    """The two views restricted to the board points both saw (by point id)."""
    common, i0, ik = np.intersect1d(ids0, idsk, return_indices=True)
    if common.size < 6:
        return None
    return (
        View(name=v0.name, object_m=v0.object_m[i0], image_px=v0.image_px[i0]),
        View(name=vk.name, object_m=vk.object_m[ik], image_px=vk.image_px[ik]),
    )


def _compose(
    r0t: np.ndarray, t0t: np.ndarray, rk0: np.ndarray, tk0: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    import cv2

    out = cv2.composeRT(
        np.asarray(r0t, float), np.asarray(t0t, float), np.asarray(rk0, float), np.asarray(tk0, float)
    )
    r3, t3, dr3dr1, dr3dt1, dr3dr2, dr3dt2, dt3dr1, dt3dt1, dt3dr2, dt3dt2 = out
    d_view = np.block([[dr3dr1, dr3dt1], [dt3dr1, dt3dt1]])
    d_rig = np.block([[dr3dr2, dr3dt2], [dt3dr2, dt3dt2]])
    return r3.ravel(), t3.ravel(), d_view, d_rig


def _initial(
    pairs: list[tuple[View, View]], cam0: IntrinsicsResult, camk: IntrinsicsResult
) -> tuple[np.ndarray, np.ndarray]:
    import cv2

    obj = [p[0].object_m.reshape(-1, 1, 3).astype(np.float64) for p in pairs]
    img0 = [p[0].image_px.reshape(-1, 1, 2).astype(np.float64) for p in pairs]
    imgk = [p[1].image_px.reshape(-1, 1, 2).astype(np.float64) for p in pairs]
    size = (cam0.width_px, cam0.height_px)
    criteria = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 100, 1e-10)
    try:
        if cam0.model == "equidistant" or camk.model == "equidistant":
            if cam0.model != camk.model:
                raise UnsolvableError("a rig of a fisheye and a pinhole camera is not calibrated here")
            out: Any = cv2.fisheye.stereoCalibrate(
                obj,
                img0,
                imgk,
                cam0.K,
                cam0.dist,
                camk.K,
                camk.dist,
                size,
                flags=cv2.fisheye.CALIB_FIX_INTRINSIC,
                criteria=criteria,
            )
        else:
            out = cv2.stereoCalibrate(
                [o.astype(np.float32) for o in obj],
                [i.astype(np.float32) for i in img0],
                [i.astype(np.float32) for i in imgk],
                cam0.K,
                cam0.dist,
                camk.K,
                camk.dist,
                size,
                flags=cv2.CALIB_FIX_INTRINSIC,
                criteria=criteria,
            )
    except cv2.error as err:
        raise UnsolvableError(f"cv2.stereoCalibrate failed ({' '.join(str(err).split())[-160:]})") from err
    R, T = out[5], out[6]
    poses = []
    for p in pairs:
        if cam0.model == "equidistant":
            ok, r, t = cv2.fisheye.solvePnP(
                p[0].object_m.reshape(-1, 1, 3), p[0].image_px.reshape(-1, 1, 2), cam0.K, cam0.dist
            )
        else:
            ok, r, t = cv2.solvePnP(p[0].object_m, p[0].image_px, cam0.K, cam0.dist)
        poses.append(np.concatenate([np.ravel(r), np.ravel(t)]))
    return np.concatenate([cv2.Rodrigues(R)[0].ravel(), np.ravel(T)]), np.array(poses)


def calibrate_rig(
    camera_id: str, pairs: list[tuple[View, View]], cam0: IntrinsicsResult, camk: IntrinsicsResult
) -> RigResult:
    """``cam0_T_<camera_id>`` from frame pairs (cam0 view, camK view) on the same board points."""
    from scipy.optimize import least_squares

    if len(pairs) < MIN_FRAMES:
        raise UnsolvableError(
            f"{camera_id}: {len(pairs)} frames where cam0 and {camera_id} both see the board; "
            f"the rig needs at least {MIN_FRAMES}"
        )
    rig0, poses0 = _initial(pairs, cam0, camk)
    F = len(pairs)

    def residuals_and_jac(x: np.ndarray, with_intrinsics: bool = False) -> tuple[np.ndarray, ...]:
        rig, poses = x[:6], x[6:].reshape(F, 6)
        rows, J_rows, Ji_rows = [], [], []
        n0, nk = cam0.params.size, camk.params.size
        for f, (v0, vk) in enumerate(pairs):
            uv0, Jp0, Ji0 = project(cam0.model, cam0.K, cam0.dist, poses[f, :3], poses[f, 3:], v0.object_m)
            rk, tk, d_view, d_rig = _compose(poses[f, :3], poses[f, 3:], rig[:3], rig[3:])
            uvk, Jpk, Jik = project(camk.model, camk.K, camk.dist, rk, tk, vk.object_m)
            for uv, v, Jr, Jv, Ji, side in (
                (uv0, v0, np.zeros((Jp0.shape[0], 6)), Jp0, Ji0, 0),
                (uvk, vk, Jpk @ d_rig, Jpk @ d_view, Jik, 1),
            ):
                rows.append((uv - v.image_px).ravel())
                block = np.zeros((Jr.shape[0], 6 + 6 * F))
                block[:, :6] = Jr
                block[:, 6 + 6 * f : 12 + 6 * f] = Jv
                J_rows.append(block)
                if with_intrinsics:
                    bi = np.zeros((Jr.shape[0], n0 + nk))
                    if side == 0:
                        bi[:, :n0] = Ji
                    else:
                        bi[:, n0:] = Ji
                    Ji_rows.append(bi)
        r, J = np.concatenate(rows), np.vstack(J_rows)
        return (r, J, np.vstack(Ji_rows)) if with_intrinsics else (r, J)

    x0 = np.concatenate([rig0, poses0.ravel()])
    sol = least_squares(
        lambda x: residuals_and_jac(x)[0], x0, jac=lambda x: residuals_and_jac(x)[1], method="lm", xtol=1e-12
    )
    r, J, Ji = residuals_and_jac(sol.x, with_intrinsics=True)
    dof = r.size - J.shape[1]
    if dof <= 0:
        raise UnsolvableError(f"{camera_id}: too few points for the rig")
    sigma2 = float(r @ r / dof)
    Hm = J.T @ J
    try:
        Hinv = np.linalg.inv(Hm)
    except np.linalg.LinAlgError as err:
        raise UnsolvableError(f"{camera_id}: the frames do not determine the rig transform") from err
    G = -Hinv @ (J.T @ Ji)
    C_i = np.zeros((Ji.shape[1], Ji.shape[1]))
    n0 = cam0.params.size
    C_i[:n0, :n0] = cam0.cov
    C_i[n0:, n0:] = camk.cov
    cov = (sigma2 * Hinv + G @ C_i @ G.T)[:6, :6]
    camk_T_cam0 = se3.make_T(se3.matrix_from_rotvec(sol.x[:3]), sol.x[3:6])
    return RigResult(
        camera_id=camera_id,
        cam0_T_cam=se3.invert_T(camk_T_cam0),
        camK_T_cam0_params=sol.x[:6].copy(),
        cov=cov,
        rms_px=float(np.sqrt(np.mean(r**2) * 2)),
        n_frames=F,
        corner_sigma_px=float(np.sqrt(sigma2)),
    )


def rig_nees(result: RigResult, cam0_T_cam_true: np.ndarray) -> float:
    """NEES (6 dof) of ``camK_T_cam0``'s ``[rotvec, t]`` against the truth, first order."""
    T = se3.invert_T(cam0_T_cam_true)
    truth = np.concatenate([se3.rotvec_from_matrix(T[:3, :3]), T[:3, 3]])
    e = result.camK_T_cam0_params - truth
    return float(e @ np.linalg.solve(result.cov, e))
