"""The cameras and corners of an artefact, decoded once: :class:`Rig` and :class:`CornerViews`.

Part of the artefact views (:mod:`handeye_cli.io.views`, docs/views.md), which re-exports them:
the rig (each camera's ``cam0_T_cam`` and intrinsics) and the board corners each camera saw per frame
are decoded here, with their checks, for every artefact that carries them.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property
from types import MappingProxyType
from typing import Any

import numpy as np

from handeye_cli.core.camera import CameraModel
from handeye_cli.errors import InputError
from handeye_cli.model import pose_from_dict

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


def plain_copy(value: Any) -> Any:
    """A deep copy of an artefact's dicts and lists (the leaves are immutable scalars), 3x faster than
    :func:`copy.deepcopy` (measured: 1.4 s against 4.8 CPU s on the 200,000 dicts of a 100,000-pose
    calibration's residuals and robot corrections; writing them as YAML takes 26 s)."""
    kind = type(value)
    if kind is dict:
        return {k: plain_copy(v) for k, v in value.items()}
    if kind is list:
        return [plain_copy(v) for v in value]
    if kind in (str, int, float, bool) or value is None:
        return value
    return copy.deepcopy(value)


def read_only(a: np.ndarray) -> np.ndarray:
    """``a``, made read-only (the views' arrays are)."""
    a.setflags(write=False)
    return a


def finite_array(value: object, shape: tuple[int, ...], name: str) -> np.ndarray:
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
                poses[cid] = read_only(np.eye(4))
            elif "cam0_T_cam" in c:
                poses[cid] = read_only(pose_from_dict(c["cam0_T_cam"], f"{source}: cameras[{k}].cam0_T_cam"))
        poses.setdefault(REFERENCE, read_only(np.eye(4)))  # the reference frame, even without an entry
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
        return plain_copy(list(self.entries))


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
            return cls(
                source=source, object_points_m=read_only(np.zeros((0, 3))), frames=MappingProxyType({})
            )
        pts = read_only(finite_array(points, (len(points), 3), f"{source}: object_points_m"))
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
    corners = finite_array(
        o["corners_px"], (n, 2), f"{where}: {o['camera_id']}: corners_px (one per point id)"
    )
    ids = ids.astype(int)
    if ids.size and (ids.min() < 0 or ids.max() >= len(points)):
        raise InputError(f"{where}: point id out of range of object_points_m ({len(points)} points)")
    return CornerView(camera_id=o["camera_id"], corners_px=read_only(corners), point_ids=read_only(ids))
