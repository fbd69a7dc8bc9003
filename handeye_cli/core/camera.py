"""Intrinsic camera model: projection and back-projection with lens distortion.

Pure numpy, so that the CLI imports it cheaply and the simulator does not
depend on OpenCV for its geometry. The formulas are OpenCV's
(docs/recordings.md#camerainfo-and-intrinsics), and the tests pin them to ``cv2.projectPoints`` and
``cv2.fisheye.projectPoints``:

* ``plumb_bob`` / ``rational_polynomial`` / ``thin_prism`` (pinhole), with ``x = X/Z``,
  ``y = Y/Z``, ``r2 = x^2 + y^2``::

      g  = (1 + k1 r2 + k2 r2^2 + k3 r2^3) / (1 + k4 r2 + k5 r2^2 + k6 r2^3)
      xd = x g + 2 p1 x y + p2 (r2 + 2 x^2) + s1 r2 + s2 r2^2
      yd = y g + p1 (r2 + 2 y^2) + 2 p2 x y + s3 r2 + s4 r2^2

  (``s1..s4`` zero but for ``thin_prism``, OpenCV's 12-coefficient form
  k1 k2 p1 p2 k3 k4 k5 k6 s1 s2 s3 s4, ``CALIB_THIN_PRISM_MODEL``)

* ``equidistant`` (fisheye), with ``theta`` the angle of the ray from the
  optical axis::

      theta_d = theta (1 + k1 theta^2 + k2 theta^4 + k3 theta^6 + k4 theta^8)
      (xd, yd) = theta_d (X, Y) / sqrt(X^2 + Y^2)

and then ``u = fx xd + cx``, ``v = fy yd + cy``. Pixel centres sit at integer
coordinates, so the image spans ``[-0.5, width - 0.5] x [-0.5, height - 0.5]``.
Points are in the ``cam`` frame (x right, y down, z forward), metres.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from handeye_cli.errors import InputError

#: Coefficient counts accepted per distortion model (OpenCV order).
DISTORTION_COEFFS = {
    "plumb_bob": (4, 5),
    "rational_polynomial": (8,),
    "thin_prism": (12,),
    "equidistant": (4,),
    "none": (0,),
}

# Newton iterations for back-projection stop when the distortion residual in
# normalised coordinates is below this (1e-14 is ~1e-11 px at f = 1000 px).
_NEWTON_TOL = 1e-14
_NEWTON_MAX_ITER = 50

_CAMERA_ID = re.compile(r"cam[0-9]+")


@dataclass(frozen=True, kw_only=True, eq=False)  # ndarray fields make == ambiguous
class CameraModel:
    """One camera's intrinsics in OpenCV's conventions.

    Parameters
    ----------
    camera_id : str
        ``"cam0"`` (colour / left, the reference), ``"cam1"``, ...
    width_px, height_px : int
        Image size, pixels.
    K : ndarray, shape (3, 3)
        Camera matrix ``[[fx, 0, cx], [0, fy, cy], [0, 0, 1]]``, pixels. Skew is
        refused because OpenCV's projection ignores it.
    dist : ndarray, shape (n,)
        Distortion coefficients in OpenCV order: ``plumb_bob`` k1 k2 p1 p2 [k3],
        ``rational_polynomial`` k1 k2 p1 p2 k3 k4 k5 k6, ``thin_prism`` the same
        then s1 s2 s3 s4, ``equidistant``
        k1 k2 k3 k4, ``none`` empty.
    distortion_model : str
        One of ``DISTORTION_COEFFS``.

    Raises
    ------
    InputError
        On an unknown model, a wrong coefficient count, a malformed ``K`` or a
        non-positive image size.
    """

    camera_id: str  # "cam0", "cam1", ...
    width_px: int  # image width, px
    height_px: int  # image height, px
    K: np.ndarray  # (3, 3) camera matrix, px
    dist: np.ndarray  # (n,) distortion coefficients, OpenCV order, unitless
    distortion_model: str  # plumb_bob | rational_polynomial | thin_prism | equidistant | none

    def __post_init__(self) -> None:
        where = f"camera {self.camera_id!r}"
        if not isinstance(self.camera_id, str) or not _CAMERA_ID.fullmatch(self.camera_id):
            raise InputError(f"{where}: expected an id like 'cam0', 'cam1', ...")
        for name in ("width_px", "height_px"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | np.integer) or value <= 0:
                raise InputError(f"{where}: {name} must be a positive integer, got {value!r}")
        if self.distortion_model not in DISTORTION_COEFFS:
            raise InputError(
                f"{where}: unknown distortion model {self.distortion_model!r} "
                f"(known: {', '.join(DISTORTION_COEFFS)})"
            )
        K = np.array(self.K, dtype=float)
        if K.shape != (3, 3) or not np.all(np.isfinite(K)):
            raise InputError(f"{where}: K: expected a finite 3x3 matrix, got shape {K.shape}")
        if K[0, 0] <= 0 or K[1, 1] <= 0:
            raise InputError(f"{where}: K: focal lengths must be positive, got fx={K[0, 0]}, fy={K[1, 1]}")
        if K[0, 1] != 0 or K[1, 0] != 0 or not np.array_equal(K[2], [0.0, 0.0, 1.0]):
            raise InputError(
                f"{where}: K: expected [[fx, 0, cx], [0, fy, cy], [0, 0, 1]] (no skew), got {K.tolist()}"
            )
        dist = np.array([] if self.dist is None else self.dist, dtype=float).reshape(-1)
        counts = DISTORTION_COEFFS[self.distortion_model]
        if dist.size not in counts:
            expected = " or ".join(str(c) for c in counts)
            raise InputError(
                f"{where}: distortion model {self.distortion_model!r} takes {expected} coefficients, "
                f"got {dist.size}"
            )
        if not np.all(np.isfinite(dist)):
            raise InputError(f"{where}: distortion coefficients must be finite, got {dist.tolist()}")
        K.setflags(write=False)
        dist.setflags(write=False)
        object.__setattr__(self, "K", K)
        object.__setattr__(self, "dist", dist)
        object.__setattr__(self, "width_px", int(self.width_px))
        object.__setattr__(self, "height_px", int(self.height_px))

    @property
    def _pinhole_coeffs(self) -> np.ndarray:
        """k1 k2 p1 p2 k3 k4 k5 k6 s1 s2 s3 s4, zero-padded, for the pinhole models."""
        coeffs = np.zeros(12)
        coeffs[: self.dist.size] = self.dist
        return coeffs

    def project(self, points_in_cam: np.ndarray) -> np.ndarray:
        """Project points into the image, with distortion (OpenCV's formulas, module docstring).

        Parameters
        ----------
        points_in_cam : ndarray, shape (N, 3)
            Points in the ``cam`` frame, metres.

        Returns
        -------
        ndarray, shape (N, 2)
            Pixel coordinates ``(u, v)``, px. Meaningless for points with
            ``z <= 0`` under the pinhole models; mask them with
            ``in_front_and_inside``.
        """
        p = np.asarray(points_in_cam, dtype=float).reshape(-1, 3)
        if self.distortion_model == "equidistant":
            xd, yd = self._distort_equidistant(p)
        else:
            with np.errstate(divide="ignore", invalid="ignore"):
                x = p[:, 0] / p[:, 2]
                y = p[:, 1] / p[:, 2]
            xd, yd = self._distort_pinhole(x, y)
        return np.stack([self.K[0, 0] * xd + self.K[0, 2], self.K[1, 1] * yd + self.K[1, 2]], axis=-1)

    def _distort_pinhole(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Distorted normalised coordinates from undistorted ``x = X/Z``, ``y = Y/Z``."""
        k1, k2, p1, p2, k3, k4, k5, k6, s1, s2, s3, s4 = self._pinhole_coeffs
        r2 = x * x + y * y
        g = (1 + r2 * (k1 + r2 * (k2 + r2 * k3))) / (1 + r2 * (k4 + r2 * (k5 + r2 * k6)))
        xy = x * y
        return (
            x * g + 2 * p1 * xy + p2 * (r2 + 2 * x * x) + r2 * (s1 + s2 * r2),
            y * g + p1 * (r2 + 2 * y * y) + 2 * p2 * xy + r2 * (s3 + s4 * r2),
        )

    def _distort_pinhole_jacobian(
        self, x: np.ndarray, y: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(xd, yd, j_xx, j_xy, j_yx, j_yy)``: :meth:`_distort_pinhole` and its derivative
        ``d(xd, yd) / d(x, y)`` (analytic; used by the Newton inversion and :func:`projection_jacobian`)."""
        k1, k2, p1, p2, k3, k4, k5, k6, s1, s2, s3, s4 = self._pinhole_coeffs
        r2 = x * x + y * y
        num = 1 + r2 * (k1 + r2 * (k2 + r2 * k3))
        den = 1 + r2 * (k4 + r2 * (k5 + r2 * k6))
        g = num / den
        # dg/d(r2) by the quotient rule; d(r2)/dx = 2x.
        dg = ((k1 + r2 * (2 * k2 + 3 * k3 * r2)) * den - num * (k4 + r2 * (2 * k5 + 3 * k6 * r2))) / (
            den * den
        )
        xy = x * y
        xd = x * g + 2 * p1 * xy + p2 * (r2 + 2 * x * x) + r2 * (s1 + s2 * r2)
        yd = y * g + p1 * (r2 + 2 * y * y) + 2 * p2 * xy + r2 * (s3 + s4 * r2)
        # thin prism: d(s1 r2 + s2 r2^2)/dx = 2 x (s1 + 2 s2 r2), likewise for y and s3, s4
        tx, ty = 2 * (s1 + 2 * s2 * r2), 2 * (s3 + 2 * s4 * r2)
        j_xx = g + 2 * x * x * dg + 2 * p1 * y + 6 * p2 * x + tx * x
        j_xy = 2 * xy * dg + 2 * p1 * x + 2 * p2 * y + tx * y
        j_yx = 2 * xy * dg + 2 * p1 * x + 2 * p2 * y + ty * x
        j_yy = g + 2 * y * y * dg + 6 * p1 * y + 2 * p2 * x + ty * y
        return xd, yd, j_xx, j_xy, j_yx, j_yy

    def _distort_equidistant(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Distorted normalised coordinates of points ``(N, 3)`` under the fisheye model."""
        k1, k2, k3, k4 = self.dist
        rho = np.hypot(p[:, 0], p[:, 1])
        # atan2 equals OpenCV's atan(r) for z > 0 and stays meaningful beyond 90 deg.
        theta = np.arctan2(rho, p[:, 2])
        t2 = theta * theta
        theta_d = theta * (1 + t2 * (k1 + t2 * (k2 + t2 * (k3 + t2 * k4))))
        # On the optical axis theta_d / rho -> 1 / z.
        scale = np.divide(theta_d, rho, out=1.0 / p[:, 2], where=rho > 0)
        return p[:, 0] * scale, p[:, 1] * scale

    def pixel_rays(self, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Back-project distorted pixels to rays, inverting the distortion by Newton's method.

        Parameters
        ----------
        u, v : ndarray, shape (N,)
            Pixel coordinates in the distorted image, px.

        Returns
        -------
        ndarray, shape (N, 3)
            Ray directions ``(x, y, 1)`` in the ``cam`` frame (unit z, so
            ``project(rays) == (u, v)``). NaN rows where the distortion has no
            inverse on its monotonic branch (pixels beyond the lens's valid
            field, where the polynomial folds back) and, for fisheye, at or
            beyond 90 deg from the axis, which no unit-z ray reaches.
        """
        u = np.asarray(u, dtype=float).reshape(-1)
        v = np.asarray(v, dtype=float).reshape(-1)
        xd = (u - self.K[0, 2]) / self.K[0, 0]
        yd = (v - self.K[1, 2]) / self.K[1, 1]
        if self.distortion_model == "equidistant":
            x, y = self._undistort_equidistant(xd, yd)
        else:
            x, y = self._undistort_pinhole(xd, yd)
        return np.stack([x, y, np.ones_like(x)], axis=-1)

    def _undistort_pinhole(self, xd: np.ndarray, yd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Solve ``distort(x, y) = (xd, yd)`` by 2-D Newton with the analytic Jacobian."""
        x = xd.copy()
        y = yd.copy()
        # Jacobian determinant at the last iterate: a root with det <= 0 lies on the folded
        # branch of the distortion, which no real lens images; so does one on the far side
        # of the centre (radial factor < 0, where det can be positive again).
        det_at_root = np.ones_like(x)
        active = np.arange(x.size)
        for _ in range(_NEWTON_MAX_ITER):
            xa, ya = x[active], y[active]
            fx, fy, j_xx, j_xy, j_yx, j_yy = self._distort_pinhole_jacobian(xa, ya)
            fx = fx - xd[active]
            fy = fy - yd[active]
            det = j_xx * j_yy - j_xy * j_yx
            det_at_root[active] = det
            x[active] = xa - (j_yy * fx - j_xy * fy) / det
            y[active] = ya - (j_xx * fy - j_yx * fx) / det
            # Points converge at different rates; keep iterating only the slow ones.
            with np.errstate(invalid="ignore"):
                active = active[~(np.maximum(np.abs(fx), np.abs(fy)) <= _NEWTON_TOL)]
            if active.size == 0:
                break
        with np.errstate(invalid="ignore"):
            bad = ~((det_at_root > 0) & (x * xd + y * yd >= 0))
        bad[active] = True
        x[bad] = np.nan
        y[bad] = np.nan
        return x, y

    def _undistort_equidistant(self, xd: np.ndarray, yd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Solve ``theta_d(theta) = |(xd, yd)|`` by 1-D Newton, then scale by ``tan(theta)``."""
        k1, k2, k3, k4 = self.dist
        theta_d = np.hypot(xd, yd)
        theta = theta_d.copy()
        slope_at_root = np.ones_like(theta)  # d theta_d / d theta; <= 0 on the folded branch
        active = np.arange(theta.size)
        for _ in range(_NEWTON_MAX_ITER):
            t = theta[active]
            t2 = t * t
            f = t * (1 + t2 * (k1 + t2 * (k2 + t2 * (k3 + t2 * k4)))) - theta_d[active]
            df = 1 + t2 * (3 * k1 + t2 * (5 * k2 + t2 * (7 * k3 + 9 * k4 * t2)))
            slope_at_root[active] = df
            theta[active] = t - f / df
            with np.errstate(invalid="ignore"):
                active = active[~(np.abs(f) <= _NEWTON_TOL)]
            if active.size == 0:
                break
        bad = ~((slope_at_root > 0) & (theta >= 0) & (theta < np.pi / 2))
        bad[active] = True
        theta[bad] = np.nan
        # On the optical axis tan(theta) / theta_d -> 1.
        scale = np.divide(np.tan(theta), theta_d, out=np.ones_like(theta), where=theta_d > 0)
        return xd * scale, yd * scale

    @cached_property
    def _max_field_angle(self) -> float:
        """Largest ray angle from the optical axis over the image border, rad.

        Beyond the calibrated field of view the distortion polynomials can
        fold back, so a point far outside the view may still project inside
        the image; comparing its angle with this bound rejects it.
        """
        w, h = self.width_px, self.height_px
        u = np.concatenate(
            [
                np.linspace(-0.5, w - 0.5, 64),
                np.linspace(-0.5, w - 0.5, 64),
                np.full(64, -0.5),
                np.full(64, w - 0.5),
            ]
        )
        v = np.concatenate(
            [
                np.full(64, -0.5),
                np.full(64, h - 0.5),
                np.linspace(-0.5, h - 0.5, 64),
                np.linspace(-0.5, h - 0.5, 64),
            ]
        )
        angle = np.arctan(np.hypot(*self.pixel_rays(u, v)[:, :2].T))
        # Border pixels without a ray lie beyond the valid field; the others bound it.
        return float(np.nanmax(angle)) if np.any(np.isfinite(angle)) else np.pi / 2

    def in_front_and_inside(self, points_in_cam: np.ndarray, margin_px: float = 0.0) -> np.ndarray:
        """Which points are in front of the camera and project inside the image.

        Parameters
        ----------
        points_in_cam : ndarray, shape (N, 3)
            Points in the ``cam`` frame, metres.
        margin_px : float
            Required distance from the image border, px.

        Returns
        -------
        ndarray of bool, shape (N,)
            True where ``z > 0``, the ray lies within the camera's field of
            view and the projection is at least ``margin_px`` inside the image.
        """
        p = np.asarray(points_in_cam, dtype=float).reshape(-1, 3)
        uv = self.project(p)
        angle = np.arctan2(np.hypot(p[:, 0], p[:, 1]), p[:, 2])
        with np.errstate(invalid="ignore"):
            visible: np.ndarray = (
                (p[:, 2] > 0)
                & (angle <= self._max_field_angle)
                & (uv[:, 0] >= margin_px - 0.5)
                & (uv[:, 0] <= self.width_px - 0.5 - margin_px)
                & (uv[:, 1] >= margin_px - 0.5)
                & (uv[:, 1] <= self.height_px - 0.5 - margin_px)
            )
        return visible


def projection_jacobian(camera: CameraModel, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pixels ``camera.project(q)`` (N, 2) and their derivative in the camera-frame point, (N, 2, 3) px/m."""
    q = np.asarray(q, dtype=float).reshape(-1, 3)
    X, Y, Z = q[:, 0], q[:, 1], q[:, 2]
    fx, fy, cx, cy = camera.K[0, 0], camera.K[1, 1], camera.K[0, 2], camera.K[1, 2]
    D = np.empty((q.shape[0], 2, 3))  # d(xd, yd) / dq
    if camera.distortion_model == "equidistant":
        k1, k2, k3, k4 = camera.dist
        rho_ = np.hypot(X, Y)
        theta = np.arctan2(rho_, Z)
        t2 = theta * theta
        theta_d = theta * (1 + t2 * (k1 + t2 * (k2 + t2 * (k3 + t2 * k4))))
        dtheta_d = 1 + t2 * (3 * k1 + t2 * (5 * k2 + t2 * (7 * k3 + 9 * k4 * t2)))
        axis = rho_ <= 1e-12 * np.abs(Z)
        safe = np.where(axis, 1.0, rho_)
        scale = np.where(axis, 1.0 / Z, theta_d / safe)
        xd, yd = X * scale, Y * scale
        # theta = atan2(rho, Z): d theta = (Z d rho - rho dZ) / (rho^2 + Z^2), d rho = (X dX + Y dY) / rho
        r2z2 = rho_**2 + Z**2
        drho = np.stack([X / safe, Y / safe, np.zeros_like(X)], -1)
        dtheta = (Z[:, None] * drho - rho_[:, None] * np.array([0.0, 0.0, 1.0])) / r2z2[:, None]
        dscale = (dtheta_d[:, None] * dtheta * safe[:, None] - theta_d[:, None] * drho) / (safe**2)[:, None]
        D[:, 0] = X[:, None] * dscale
        D[:, 1] = Y[:, None] * dscale
        D[:, 0, 0] += scale
        D[:, 1, 1] += scale
        if np.any(axis):  # on the optical axis the fisheye is the pinhole to first order
            iz = 1.0 / Z[axis]
            D[axis] = 0.0
            D[axis, 0, 0] = D[axis, 1, 1] = iz
            D[axis, 0, 2], D[axis, 1, 2] = -X[axis] * iz**2, -Y[axis] * iz**2
    else:
        iz = 1.0 / Z
        x, y = X * iz, Y * iz
        xd, yd, j_xx, j_xy, j_yx, j_yy = camera._distort_pinhole_jacobian(x, y)
        # d(x, y) / dq = [[1/Z, 0, -x/Z], [0, 1/Z, -y/Z]]
        D[:, 0, 0], D[:, 0, 1] = j_xx * iz, j_xy * iz
        D[:, 0, 2] = -(j_xx * x + j_xy * y) * iz
        D[:, 1, 0], D[:, 1, 1] = j_yx * iz, j_yy * iz
        D[:, 1, 2] = -(j_yx * x + j_yy * y) * iz
    uv = np.stack([fx * xd + cx, fy * yd + cy], axis=-1)
    D[:, 0] *= fx
    D[:, 1] *= fy
    return uv, D
