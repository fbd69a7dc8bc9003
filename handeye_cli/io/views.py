"""Typed, read-only views of the artefacts, decoded once (docs/views.md).

An artefact is a validated dict (:func:`handeye_cli.io.artefact.read_artefact`);
a view decodes what the stages compute with, once, with every check in one
place: poses as (4, 4) arrays in metres, corners in pixels, the rig's
``cam0_T_cam`` per camera. Each view keeps the dict it was built from
(``raw``), so writing it again gives the same bytes; the arrays inside are
read-only.

* :class:`Rig`: the cameras of an artefact and their poses in the reference camera cam0, and
  :class:`CornerViews`: the board corners each camera saw, per frame (:mod:`handeye_cli.io.views_rig`).
* :class:`PoseSet`: a pose set's robot and cam0 board poses (``schemas/poseset.v1.json``).
* :class:`Calibration`: a calibration's X and Y, its rig and X's uncertainty.
* :class:`Detections`: a detections artefact's entries, per frame, and its rig.

Errors are :class:`~handeye_cli.errors.InputError`, one line naming the file and the problem.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property
from types import MappingProxyType

import numpy as np

from handeye_cli.errors import InputError
from handeye_cli.io.views_rig import (  # noqa: F401 (CornerView, camera_from_dict re-exported)
    REFERENCE,
    CornerView,
    CornerViews,
    Rig,
    camera_from_dict,
    finite_array,
    plain_copy,
    read_only,
)
from handeye_cli.model import Configuration, pose_from_dict

#: The transforms each configuration solves for, as artefact keys: (X, Y).
UNKNOWNS = {
    Configuration.eye_to_hand: ("base_T_cam", "flange_T_target"),
    Configuration.eye_in_hand: ("flange_T_cam", "base_T_target"),
}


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
    raw: dict  # the artefact as read (never changed: a stage copies what it changes)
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
            obs = _reference_observation(f)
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
        covariance = _covariances(cams, source)
        return cls(
            source=source,
            raw=doc,
            configuration=Configuration(doc["configuration"]),
            dof=doc.get("dof"),
            indices=[int(f["index"]) for f in frames],
            base_T_flange=read_only(P),
            cam_T_target=read_only(C),
            cov_cam_T_target=covariance,
        )

    @cached_property
    def rig(self) -> Rig:
        return Rig.from_cameras(self.raw.get("cameras"), self.source)

    @cached_property
    def corners(self) -> CornerViews:
        return CornerViews.from_doc(self.raw, self.source)

    @cached_property
    def reference(self) -> Mapping[str, np.ndarray]:
        """The known X and Y the pose set's ``reference`` gives (those of its configuration), by key."""
        found = self.raw.get("reference") or {}
        poses = {
            k: read_only(pose_from_dict(found[k], f"{self.source}: reference.{k}"))
            for k in UNKNOWNS[self.configuration]
            if k in found
        }
        return MappingProxyType(poses)

    def subset(self, positions) -> PoseSet:
        """The pose set of the frames at ``positions`` (of :attr:`indices`), in this pose set's order.

        Its arrays are slices of these; its dict holds only those frames, all else as it was; the rig,
        corners and reference are this pose set's (decoded once for every subset).
        """
        keep = np.unique(np.asarray(positions, dtype=int))
        frames = [self.frames[k] for k in keep.tolist()]
        cov = None if self.cov_cam_T_target is None else read_only(self.cov_cam_T_target[keep])
        if cov is None:  # not every frame has one; the subset's frames may
            cov = _covariances([_reference_observation(f) for f in frames], self.source)
        return self._derived({**self.raw, "frames": frames}, keep, cov, share=_SHARED)

    def without(self, *keys: str) -> PoseSet:
        """The same pose set with top-level entries ``keys`` left out of its dict (e.g. ``constraints``)."""
        kept = ("configuration", "frames", "cameras", "object_points_m")
        if any(k in kept for k in keys):
            raise ValueError(f"a pose set without {', '.join(k for k in keys if k in kept)} is another one")
        raw = {k: v for k, v in self.raw.items() if k not in keys}
        share = tuple(name for name in _SHARED if name not in keys)  # "reference" is both
        return self._derived(raw, None, self.cov_cam_T_target, share=share)

    def with_document(self, doc: dict, order) -> PoseSet:
        """These poses, at ``order`` (positions of :attr:`indices`), as the pose set ``doc`` without
        decoding it again: ``doc``'s frames must be those frames in that order (its rig and corners
        are decoded from ``doc`` on first use).

        Raises
        ------
        ValueError
            ``doc`` is not that pose set (a programming error, not bad input).
        """
        order = np.asarray(order, dtype=int)
        frames = doc["frames"]
        same = Configuration(doc["configuration"]) is self.configuration and [
            int(f["index"]) for f in frames
        ] == [self.indices[k] for k in order.tolist()]
        if not same or not all(_reference_observation(f) is not None for f in frames):
            raise ValueError("with_document: the document's frames are not the pose set's in that order")
        cov = None if self.cov_cam_T_target is None else read_only(self.cov_cam_T_target[order])
        return self._derived(doc, order, cov, share=(), dof=doc.get("dof"))

    @cached_property
    def frames(self) -> tuple[dict, ...]:
        """The frames of :attr:`indices` as stored (those cam0 observed), in that order."""
        return tuple(self.raw["frames"][r] for r in self._rows)

    @cached_property
    def _rows(self) -> list[int]:
        """Where each frame of :attr:`indices` is in ``raw["frames"]``."""
        return [r for r, f in enumerate(self.raw["frames"]) if _reference_observation(f) is not None]

    def _derived(
        self, raw: dict, positions: np.ndarray | None, cov: np.ndarray | None, *, share: tuple, **changes
    ) -> PoseSet:
        """A pose set of ``raw`` with these arrays (at ``positions``) and what ``share`` names decoded."""

        def pick(a: np.ndarray) -> np.ndarray:
            return a if positions is None else read_only(a[positions])

        out = dataclasses.replace(
            self,
            raw=raw,
            indices=self.indices if positions is None else [self.indices[k] for k in positions.tolist()],
            base_T_flange=pick(self.base_T_flange),
            cam_T_target=pick(self.cam_T_target),
            cov_cam_T_target=cov,
            **changes,
        )
        for name in share:  # decoded from the same entries of the dict: shared, if decoded
            if name in self.__dict__:
                out.__dict__[name] = self.__dict__[name]
        return out

    def to_dict(self) -> dict:
        """The pose set as read (a copy): written again, the same bytes."""
        return plain_copy(self.raw)


#: What a derived pose set shares with its own when the entries it comes from are the same.
_SHARED = ("rig", "corners", "reference")


def _reference_observation(frame: dict) -> dict | None:
    """The frame's observation by cam0, the first if several (None: not a frame of the pose set's)."""
    return next((o for o in frame["observations"] if o["camera_id"] == REFERENCE), None)


def _covariances(observations: list, source: str) -> np.ndarray | None:
    """(N, 6, 6) of every observation's ``cov_cam_T_target``, or None unless each has one."""
    cov = [o.get("cov_cam_T_target") for o in observations]
    if not cov or any(c is None for c in cov):
        return None
    return read_only(finite_array(cov, (len(cov), 6, 6), f"{source}: cov_cam_T_target"))


@dataclass(frozen=True, kw_only=True, eq=False)
class Calibration:
    """A calibration: X and Y (None where absent), its rig, and X's 6x6 covariance if it gives one.

    The covariance is decoded on first use (`grasp` propagates it; the other stages never read it).
    """

    source: str
    raw: dict  # the artefact as read (never changed: a stage copies what it changes)
    configuration: Configuration
    dof: int
    solver: str
    x_key: str  # "base_T_cam" (eye-to-hand) or "flange_T_cam" (eye-in-hand)
    y_key: str  # "flange_T_target" or "base_T_target"
    X: np.ndarray | None  # (4, 4) base_T_cam0 or flange_T_cam0, m
    Y: np.ndarray | None  # (4, 4) flange_T_target or base_T_target, m
    rig: Rig
    flange_z: str | None  # "up" | "down" as the calibration motion showed, if it did

    @classmethod
    def from_doc(cls, doc: dict, source: str) -> Calibration:
        """Decode a validated calibration.

        Raises
        ------
        InputError
            A transform or a camera's pose of the wrong form (named).
        """
        cfg = Configuration(doc["configuration"])
        x_key, y_key = UNKNOWNS[cfg]
        X, Y = (pose_from_dict(doc[k], f"{source}: {k}") if k in doc else None for k in (x_key, y_key))
        flange_z = (doc.get("observability") or {}).get("flange_z")
        return cls(
            source=source,
            raw=doc,
            configuration=cfg,
            dof=int(doc["dof"]),
            solver=str(doc["solver"]),
            x_key=x_key,
            y_key=y_key,
            X=None if X is None else read_only(X),
            Y=None if Y is None else read_only(Y),
            rig=Rig.from_cameras(doc.get("cameras"), source),
            flange_z=flange_z if flange_z in ("up", "down") else None,
        )

    @cached_property
    def _uncertainty(self) -> tuple[np.ndarray | None, str | None]:
        covariance, sigma_from = _covariance(self.raw, self.x_key, self.source)
        return (None if covariance is None else read_only(covariance)), sigma_from

    @property
    def covariance_X(self) -> np.ndarray | None:
        """(6, 6) of X's left perturbation [dr (rad), dt (m)]: given, or diagonal from per-axis 1-sigma;
        None without either. InputError: an ``uncertainty.transforms`` entry of the wrong form (named)."""
        return self._uncertainty[0]

    @property
    def sigma_from(self) -> str | None:
        """Where :attr:`covariance_X` comes from: ``covariance`` (full) or ``sigmas`` (per axis, a diagonal)."""
        return self._uncertainty[1]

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
        return plain_copy(self.raw)


def _covariance(doc: dict, x_key: str, source: str) -> tuple[np.ndarray | None, str | None]:
    """X's 6x6 covariance from ``uncertainty.transforms``: given, or a diagonal from per-axis sigmas."""
    covariance, sigma_from = None, None
    for k, t in enumerate((doc.get("uncertainty") or {}).get("transforms") or []):
        if t.get("name") != x_key:
            continue
        where = f"{source}: uncertainty.transforms[{k}]"
        if "covariance" in t:
            covariance, sigma_from = (
                finite_array(t["covariance"], (6, 6), f"{where}.covariance"),
                "covariance",
            )
        elif "rot_sigma_deg" in t and "trans_sigma_mm" in t:
            rot = np.deg2rad(finite_array(t["rot_sigma_deg"], (3,), f"{where}.rot_sigma_deg"))
            trans = finite_array(t["trans_sigma_mm"], (3,), f"{where}.trans_sigma_mm") / 1e3
            covariance, sigma_from = np.diag(np.square(np.concatenate([rot, trans]))), "sigmas"
    return covariance, sigma_from


@dataclass(frozen=True, kw_only=True, eq=False)
class Detections:
    """A detections artefact: one entry per image, grouped by frame index and camera (the last
    entry of a camera in a frame wins, as `filter` has always grouped them)."""

    source: str
    raw: dict  # the artefact as read (never changed: a stage copies what it changes)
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
        return plain_copy(self.raw)
