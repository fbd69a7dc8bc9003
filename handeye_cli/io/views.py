"""Typed, read-only views of the artefacts, decoded once (docs/views.md).

An artefact is a validated dict (:func:`handeye_cli.io.artefact.read_artefact`);
a view decodes what the stages compute with, once, with every check in one
place: poses as (4, 4) arrays in metres, corners in pixels, the rig's
``cam0_T_cam`` per camera. Each view keeps the dict it was built from
(``raw``), so writing it again gives the same bytes; the arrays inside are
read-only.

* :class:`Rig`: the cameras of an artefact and their poses in the reference camera cam0.
* :class:`CornerViews`: the board corners each camera saw, per frame, with their board points.
* :class:`PoseSet`: a pose set's robot and cam0 board poses (``schemas/poseset.v1.json``).
* :class:`Calibration`: a calibration's X and Y, its rig and X's uncertainty.
* :class:`Detections`: a detections artefact's entries, per frame, and its rig.

Errors are :class:`~handeye_cli.errors.InputError`, one line naming the file and the problem.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property
from types import MappingProxyType

import numpy as np

from handeye_cli.core.camera import CameraModel
from handeye_cli.errors import InputError
from handeye_cli.model import Configuration, pose_from_dict

#: The transforms each configuration solves for, as artefact keys: (X, Y).
UNKNOWNS = {
    Configuration.eye_to_hand: ("base_T_cam", "flange_T_target"),
    Configuration.eye_in_hand: ("flange_T_cam", "base_T_target"),
}
#: The reference camera: its frame is the rig's, its cam0_T_cam the identity.
REFERENCE = "cam0"


def camera_from_dict(d: dict) -> CameraModel:
    """Camera model from an artefact's camera entry."""
    model = d.get("distortion_model", "none")
    return CameraModel(
        camera_id=d["camera_id"],
        width_px=int(d["width_px"]),
        height_px=int(d["height_px"]),
        K=np.asarray(d["K"], dtype=float),
        dist=np.asarray(d.get("dist", []), dtype=float),
        distortion_model=model,
    )


def _frozen(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


def _matrix(value: object, shape: tuple[int, ...], name: str) -> np.ndarray:
    """Finite numbers of the given shape, or InputError naming ``name``."""
    try:
        m = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as err:
        raise InputError(f"{name}: expected numbers of shape {shape}") from err
    if m.shape != shape or not np.all(np.isfinite(m)):
        raise InputError(f"{name}: expected finite numbers of shape {shape}, got shape {m.shape}")
    return m


@dataclass(frozen=True, kw_only=True, eq=False)
class Rig:
    """The cameras of an artefact (``cameras``) and each one's pose in cam0.

    ``cam0_T_cam`` holds cam0 (the identity, whatever its entry says) and every
    other camera whose entry carries a ``cam0_T_cam``; :attr:`missing` names
    the others. Entries need not hold intrinsics (a manifest's rig may not):
    :meth:`model` decodes them when asked.
    """

    source: str
    entries: tuple[dict, ...]  # the camera entries as stored
    cam0_T_cam: Mapping[str, np.ndarray]  # camera_id -> (4, 4) camera in cam0, m

    @classmethod
    def from_cameras(cls, cameras: list[dict] | None, source: str) -> Rig:
        """The rig of an artefact's ``cameras`` list; ``source`` names the file in the messages.

        Raises
        ------
        InputError
            A camera id given twice, or a ``cam0_T_cam`` that is not a rigid transform.
        """
        entries = tuple(cameras or ())
        poses: dict[str, np.ndarray] = {}
        seen: set[str] = set()
        for k, c in enumerate(entries):
            cid = c["camera_id"]
            if cid in seen:
                raise InputError(f"{source}: cameras[{k}]: camera_id {cid} given twice")
            seen.add(cid)
            if cid == REFERENCE:
                poses[cid] = _frozen(np.eye(4))
            elif "cam0_T_cam" in c:
                poses[cid] = _frozen(pose_from_dict(c["cam0_T_cam"], f"{source}: cameras[{k}].cam0_T_cam"))
        poses.setdefault(REFERENCE, _frozen(np.eye(4)))  # the reference frame, even without an entry
        return cls(source=source, entries=entries, cam0_T_cam=MappingProxyType(poses))

    @property
    def camera_ids(self) -> tuple[str, ...]:
        return tuple(c["camera_id"] for c in self.entries)

    @property
    def missing(self) -> tuple[str, ...]:
        """Cameras with an entry but no ``cam0_T_cam``."""
        return tuple(cid for cid in self.camera_ids if cid not in self.cam0_T_cam)

    def entry(self, camera_id: str) -> dict | None:
        return next((c for c in self.entries if c["camera_id"] == camera_id), None)

    def pose(self, camera_id: str) -> np.ndarray | None:
        """``cam0_T_cam`` of the camera, or None when the rig does not know it."""
        return self.cam0_T_cam.get(camera_id)

    def poses_in_order(self) -> list[np.ndarray | None]:
        """``cam0_T_cam`` of each entry, in the order of ``cameras`` (None where unknown)."""
        return [self.pose(cid) for cid in self.camera_ids]

    def model(self, camera_id: str) -> CameraModel:
        """The camera's intrinsics (InputError when its entry has none)."""
        if camera_id not in self.models:
            raise InputError(f"{self.source}: cameras: no intrinsics for {camera_id}")
        return self.models[camera_id]

    @cached_property
    def models(self) -> Mapping[str, CameraModel]:
        """The intrinsics of every entry that has them, by camera id."""
        return MappingProxyType({c["camera_id"]: camera_from_dict(c) for c in self.entries if "K" in c})

    def require_complete(self, hint: str) -> None:
        """InputError naming the cameras without ``cam0_T_cam``, and ``hint`` (what to pass)."""
        if self.missing:
            raise InputError(f"{self.source}: cameras {', '.join(self.missing)} have no cam0_T_cam; {hint}")

    def require_ordered(self) -> None:
        """InputError unless the cameras are ``cam0 ... camK`` in order, each after cam0 with its pose."""
        for k, cid in enumerate(self.camera_ids):
            if cid != f"cam{k}":
                raise InputError(f"{self.source}: cameras[{k}]: expected camera_id cam{k}, got {cid}")
            if cid not in self.cam0_T_cam:
                raise InputError(
                    f"{self.source}: cameras[{k}]: a second camera needs cam0_T_cam (its pose in cam0)"
                )

    def to_dicts(self) -> list[dict]:
        """The camera entries as stored (a copy)."""
        return copy.deepcopy(list(self.entries))


@dataclass(frozen=True, kw_only=True, eq=False)
class CornerView:
    """One camera's corners in one frame: row k of ``corners_px`` is board point ``point_ids[k]``."""

    camera_id: str
    corners_px: np.ndarray  # (N, 2) detected corners, distorted image, px
    point_ids: np.ndarray  # (N,) int, indices into the board's object points


@dataclass(frozen=True, kw_only=True, eq=False)
class CornerViews:
    """The corners of every observation that carries them, per frame index, in observation order."""

    source: str
    object_points_m: np.ndarray  # (M, 3) board points in the target frame, m
    frames: Mapping[int, tuple[CornerView, ...]]  # frame index -> its corner views

    @classmethod
    def from_doc(cls, doc: dict, source: str) -> CornerViews:
        """The corners of a pose set (``object_points_m`` and each observation's corners).

        Without ``object_points_m`` there is nothing to project the corners from: no views.

        Raises
        ------
        InputError
            Corners and point ids of different lengths or shapes, or a point id out of range.
        """
        points = doc.get("object_points_m")
        if not points:
            return cls(source=source, object_points_m=_frozen(np.zeros((0, 3))), frames=MappingProxyType({}))
        pts = _frozen(_matrix(points, (len(points), 3), f"{source}: object_points_m"))
        frames: dict[int, tuple[CornerView, ...]] = {}
        for f in doc["frames"]:
            index = int(f["index"])
            row = []
            for o in f["observations"]:
                if "corners_px" in o and "point_ids" in o:
                    row.append(_corner_view(o, pts, f"{source}: frames[{index}]"))
            frames[index] = tuple(row)
        return cls(source=source, object_points_m=pts, frames=MappingProxyType(frames))

    def of(self, index: int) -> tuple[CornerView, ...]:
        """The corner views of frame ``index`` (none if the frame has none)."""
        return self.frames.get(index, ())


def _corner_view(o: dict, points: np.ndarray, where: str) -> CornerView:
    ids = np.asarray(o["point_ids"])
    n = ids.shape[0] if ids.ndim == 1 else -1
    if n < 0 or (ids.size and not np.issubdtype(ids.dtype, np.integer)):
        raise InputError(f"{where}: {o['camera_id']}: point_ids: expected a list of integers")
    corners = _matrix(o["corners_px"], (n, 2), f"{where}: {o['camera_id']}: corners_px (one per point id)")
    ids = ids.astype(int)
    if ids.size and (ids.min() < 0 or ids.max() >= len(points)):
        raise InputError(f"{where}: point id out of range of object_points_m ({len(points)} points)")
    return CornerView(camera_id=o["camera_id"], corners_px=_frozen(corners), point_ids=_frozen(ids))


def _poses_at_once(values: list) -> np.ndarray | None:
    """``pose_from_dict`` of every ``{translation_m, quat_xyzw}`` in one conversion (100,000 poses in a tenth
    of a second); None when any is of another form or would fail a check, so that the caller names it."""
    from handeye_cli.core import se3

    try:
        t = np.array([v["translation_m"] for v in values], dtype=float)
        q = np.array([v["quat_xyzw"] for v in values], dtype=float)
    except (KeyError, TypeError, ValueError):
        return None
    n = len(values)
    if t.shape != (n, 3) or q.shape != (n, 4) or not (np.all(np.isfinite(t)) and np.all(np.isfinite(q))):
        return None
    if np.any(np.abs(np.linalg.norm(q, axis=-1) - 1.0) > 1e-3):
        return None
    return se3.make_T(se3.matrix_from_quat_xyzw(q), t)


@dataclass(frozen=True, kw_only=True, eq=False)
class PoseSet:
    """A pose set: the robot pose and cam0's board pose of every frame cam0 observed, as arrays.

    ``raw`` is the pose set as read; its rig and corners are decoded on first use.
    """

    source: str
    raw: Mapping
    configuration: Configuration
    dof: int | None
    indices: list[int]  # frame indices of the pose set
    base_T_flange: np.ndarray  # (N, 4, 4) reported flange in base, m
    cam_T_target: np.ndarray  # (N, 4, 4) board in cam0, m
    cov_cam_T_target: np.ndarray | None = None  # (N, 6, 6) when every cam0 observation carries one

    @classmethod
    def from_doc(cls, doc: dict, source: str) -> PoseSet:
        """Decode a validated pose set.

        Raises
        ------
        InputError
            No frame observed by cam0, or a pose that is not a rigid transform (named by frame).
        """
        frames, cams = [], []
        for f in doc["frames"]:
            obs = next((o for o in f["observations"] if o["camera_id"] == REFERENCE), None)
            if obs is not None:
                frames.append(f)
                cams.append(obs)
        if not frames:
            raise InputError(f"{source}: no frame has an observation by cam0, the reference camera")
        P = _poses_at_once([f["base_T_flange"] for f in frames])
        C = _poses_at_once([o["cam_T_target"] for o in cams])
        if P is None or C is None:  # one by one, for the message naming the first bad pose
            P = np.stack(
                [
                    pose_from_dict(f["base_T_flange"], f"{source}: frames[{f['index']}].base_T_flange")
                    for f in frames
                ]
            )
            C = np.stack(
                [
                    pose_from_dict(o["cam_T_target"], f"{source}: frames[{f['index']}].cam_T_target")
                    for f, o in zip(frames, cams, strict=True)
                ]
            )
        cov = [o.get("cov_cam_T_target") for o in cams]
        covariance = None
        if all(c is not None for c in cov):
            covariance = _frozen(_matrix(cov, (len(cov), 6, 6), f"{source}: cov_cam_T_target"))
        return cls(
            source=source,
            raw=doc,
            configuration=Configuration(doc["configuration"]),
            dof=doc.get("dof"),
            indices=[int(f["index"]) for f in frames],
            base_T_flange=_frozen(P),
            cam_T_target=_frozen(C),
            cov_cam_T_target=covariance,
        )

    @cached_property
    def rig(self) -> Rig:
        return Rig.from_cameras(self.raw.get("cameras"), self.source)

    @cached_property
    def corners(self) -> CornerViews:
        return CornerViews.from_doc(dict(self.raw), self.source)

    def to_dict(self) -> dict:
        """The pose set as read (a copy): written again, the same bytes."""
        return copy.deepcopy(dict(self.raw))


@dataclass(frozen=True, kw_only=True, eq=False)
class Calibration:
    """A calibration: X and Y (None where absent), its rig, and X's 6x6 covariance if it gives one."""

    source: str
    raw: Mapping
    configuration: Configuration
    dof: int
    solver: str
    x_key: str  # "base_T_cam" (eye-to-hand) or "flange_T_cam" (eye-in-hand)
    y_key: str  # "flange_T_target" or "base_T_target"
    X: np.ndarray | None  # (4, 4) base_T_cam0 or flange_T_cam0, m
    Y: np.ndarray | None  # (4, 4) flange_T_target or base_T_target, m
    rig: Rig
    covariance_X: np.ndarray | None  # (6, 6) of X's left perturbation [dr (rad), dt (m)]
    sigma_from: str | None  # "covariance" (full) or "sigmas" (per axis, a diagonal)
    flange_z: str | None  # "up" | "down" as the calibration motion showed, if it did

    @classmethod
    def from_doc(cls, doc: dict, source: str) -> Calibration:
        """Decode a validated calibration.

        Raises
        ------
        InputError
            A transform or uncertainty entry of the wrong form (named).
        """
        cfg = Configuration(doc["configuration"])
        x_key, y_key = UNKNOWNS[cfg]
        X, Y = (pose_from_dict(doc[k], f"{source}: {k}") if k in doc else None for k in (x_key, y_key))
        covariance, sigma_from = _covariance(doc, x_key, source)
        flange_z = (doc.get("observability") or {}).get("flange_z")
        return cls(
            source=source,
            raw=doc,
            configuration=cfg,
            dof=int(doc["dof"]),
            solver=str(doc["solver"]),
            x_key=x_key,
            y_key=y_key,
            X=None if X is None else _frozen(X),
            Y=None if Y is None else _frozen(Y),
            rig=Rig.from_cameras(doc.get("cameras"), source),
            covariance_X=None if covariance is None else _frozen(covariance),
            sigma_from=sigma_from,
            flange_z=flange_z if flange_z in ("up", "down") else None,
        )

    def unknowns(self) -> tuple[np.ndarray, np.ndarray]:
        """(X, Y), or InputError naming the one missing."""
        if self.X is None or self.Y is None:
            missing = self.x_key if self.X is None else self.y_key
            raise InputError(
                f"{self.source}: {self.configuration.value} needs {self.x_key} and {self.y_key}; missing {missing}"
            )
        return self.X, self.Y

    def to_dict(self) -> dict:
        """The calibration as read (a copy): written again, the same bytes."""
        return copy.deepcopy(dict(self.raw))


def _covariance(doc: dict, x_key: str, source: str) -> tuple[np.ndarray | None, str | None]:
    """X's 6x6 covariance from ``uncertainty.transforms``: given, or a diagonal from per-axis sigmas."""
    covariance, sigma_from = None, None
    for k, t in enumerate((doc.get("uncertainty") or {}).get("transforms") or []):
        if t.get("name") != x_key:
            continue
        where = f"{source}: uncertainty.transforms[{k}]"
        if "covariance" in t:
            covariance, sigma_from = _matrix(t["covariance"], (6, 6), f"{where}.covariance"), "covariance"
        elif "rot_sigma_deg" in t and "trans_sigma_mm" in t:
            rot = np.deg2rad(_matrix(t["rot_sigma_deg"], (3,), f"{where}.rot_sigma_deg"))
            trans = _matrix(t["trans_sigma_mm"], (3,), f"{where}.trans_sigma_mm") / 1e3
            covariance, sigma_from = np.diag(np.square(np.concatenate([rot, trans]))), "sigmas"
    return covariance, sigma_from


@dataclass(frozen=True, kw_only=True, eq=False)
class Detections:
    """A detections artefact: one entry per image, grouped by frame index and camera (the last
    entry of a camera in a frame wins, as `filter` has always grouped them)."""

    source: str
    raw: Mapping
    configuration: Configuration
    rig: Rig
    by_frame: Mapping[int, Mapping[str, dict]]  # frame index -> camera_id -> entry (as stored)

    @classmethod
    def from_doc(cls, doc: dict, source: str) -> Detections:
        """Decode a validated detections artefact.

        Raises
        ------
        InputError
            A bad rig (:meth:`Rig.from_cameras`).
        """
        by_frame: dict[int, dict[str, dict]] = {}
        for e in doc["frames"]:
            by_frame.setdefault(int(e["index"]), {})[e["camera_id"]] = e
        return cls(
            source=source,
            raw=doc,
            configuration=Configuration(doc["configuration"]),
            rig=Rig.from_cameras(doc.get("cameras"), source),
            by_frame=MappingProxyType({i: MappingProxyType(r) for i, r in sorted(by_frame.items())}),
        )

    def to_dict(self) -> dict:
        """The detections as read (a copy): written again, the same bytes."""
        return copy.deepcopy(dict(self.raw))
