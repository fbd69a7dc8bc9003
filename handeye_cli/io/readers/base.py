"""The one interface every recording reader offers: cameras, streamed frames, robot poses, tf."""

from __future__ import annotations

import abc
from collections.abc import Iterator

import numpy as np

from handeye_cli.core import se3
from handeye_cli.core.camera import CameraModel
from handeye_cli.errors import InputError
from handeye_cli.io.readers.frames import ImageFrame
from handeye_cli.io.readers.tf import TfBuilder, TfTree


class Recording(abc.ABC):
    """A calibration session as read from a file or folder; build it with ``open_recording``.

    Attributes
    ----------
    source : str
        The path as given, for messages.
    cameras : dict of str to CameraModel
        ``cam0``, ``cam1``, ... in image-topic order.
    warnings : list of str
        What was skipped and why (undecodable channels, conflicting tf
        parents, ...), one line each, for the caller to log.
    notes : list of str
        What was found rather than read (a length unit told from magnitudes,
        poses without an image), one line each, for the caller to log.
    timing_known : bool
        False when the stamps are invented (a folder without them): frames
        and poses are paired by construction and the robot's motion at a
        frame is unknown, so no frame may be called moving.
    """

    def __init__(
        self,
        source: str,
        *,
        base_frame: str | None,
        flange_frame: str | None,
        pose_topic: str | None,
        static_tf: dict | list | None,
    ) -> None:
        self.source = source
        self.cameras: dict[str, CameraModel] = {}
        self.warnings: list[str] = []
        self.notes: list[str] = []
        self.timing_known = True
        self._base_frame = base_frame
        self._flange_frame = flange_frame
        self._pose_topic = pose_topic
        self._static_tf = static_tf
        self._tree: TfTree | None = None

    # --- what each reader provides ---------------------------------------------------------

    @abc.abstractmethod
    def topics(self) -> dict[str, str]:
        """Topic (or, for folders, file) -> schema name, for messages and for choosing topics."""

    @abc.abstractmethod
    def image_frames(self) -> Iterator[ImageFrame]:
        """Stream every camera's frames in stamp order, one at a time (memory stays bounded).

        Yields
        ------
        ImageFrame
            In ascending ``stamp_ns``; ties in camera order. Decode with
            :meth:`ImageFrame.decode`, which raises for this frame alone.
        """

    @abc.abstractmethod
    def _collect_tf(self, builder: TfBuilder) -> None:
        """Add the recording's own transforms (dynamic and static) to ``builder``."""

    def _pose_topics(self) -> list[str]:
        """Topics holding stamped flange poses (``PoseStamped``, ``foxglove.PoseInFrame``)."""
        return []

    def _pose_messages(self, topic: str) -> Iterator[tuple[int, str, list, list]]:
        """``(stamp_ns, frame_id, translation_m, quat_xyzw)`` per message on a pose topic.

        None by default, to match :meth:`_pose_topics`; readers whose
        recordings hold pose topics override both.
        """
        return iter(())

    def frame_source(self, frame: ImageFrame) -> dict:
        """Where a frame came from, for the detections' ``source``: its topic and stamp.

        Folders override this with the image file (and the robot pose file).
        """
        return {"topic": frame.topic, "stamp_ns": int(frame.stamp_ns)}

    def _default_frames(self) -> tuple[str, str] | None:
        """(base, flange) the recording declares, if it does."""
        return None

    # --- shared ------------------------------------------------------------------------------

    def _present(self) -> str:
        return ", ".join(sorted(self.topics())) or "nothing"

    def tf(self) -> TfTree:
        """The tf tree: the recording's transforms plus ``static_tf`` (built once, on first use)."""
        if self._tree is None:
            builder = TfBuilder(self.source)
            self._collect_tf(builder)
            if self._static_tf is not None:
                builder.add_static(self._static_tf)
            self.warnings.extend(builder.warnings)
            self._tree = builder.build()
        return self._tree

    def tf_tree(self) -> str:
        """The tf tree on one line (every root-to-leaf path), for messages."""
        return self.tf().text()

    def lookup_transform(self, parent: str, child: str, stamps_ns: np.ndarray) -> np.ndarray:
        """``parent_T_child`` at each stamp, every link of the chain interpolated there (SLERP).

        Parameters
        ----------
        parent, child : str
            Frame ids.
        stamps_ns : ndarray, shape (N,)
            Stamps, integer ns.

        Returns
        -------
        ndarray, shape (N, 4, 4)
            ``parent_T_child``, metres.

        Raises
        ------
        InputError
            If the frames are not connected or a link has no data around a stamp;
            the message holds the tf tree.
        """
        return self.tf().lookup(parent, child, stamps_ns)

    def _choose_pose_topic(self) -> str | None:
        """The pose topic to read, or None for tf."""
        if self._pose_topic is not None:
            topics = self.topics()
            if self._pose_topic not in topics:
                raise InputError(f"{self.source}: no topic '{self._pose_topic}' (present: {self._present()})")
            if self._pose_topic not in self._pose_topics():
                raise InputError(
                    f"{self.source}: topic '{self._pose_topic}' holds "
                    f"{topics[self._pose_topic] or 'untyped'} messages, not poses "
                    "(geometry_msgs/msg/PoseStamped, foxglove.PoseInFrame)"
                )
            return self._pose_topic
        if self._flange_frame is not None:  # frames given: the caller means tf
            return None
        candidates = self._pose_topics()
        if len(candidates) > 1:
            raise InputError(
                f"{self.source}: {len(candidates)} pose topics, pass --pose-topic "
                f"(present: {', '.join(candidates)})"
            )
        return candidates[0] if candidates else None

    def _frames(self) -> tuple[str, str]:
        base, flange = self._base_frame, self._flange_frame
        defaults = self._default_frames()
        if base is None and flange is None and defaults is not None:
            return defaults
        return self.tf().find_chain(base, flange)

    def robot_poses(self) -> tuple[np.ndarray, np.ndarray]:
        """The robot's flange poses, from the pose topic or from the tf chain base -> flange.

        With a pose topic (given, or the only one), each message's
        ``header.frame_id`` is resolved through tf when it is not the base
        frame. Without one, the chain is looked up at the stamps of its dynamic
        links where all of them are known, each link interpolated there.

        Returns
        -------
        stamps_ns : ndarray, shape (M,)
            Integer ns, ascending.
        base_T_flange : ndarray, shape (M, 4, 4)
            Flange in base, metres.

        Raises
        ------
        InputError
            If no pose source or several are found, or a tf look-up fails (the
            message holds the tf tree).
        """
        topic = self._choose_pose_topic()
        if topic is None:
            if not self.tf().links:
                raise InputError(
                    f"{self.source}: no robot poses (no pose topic and no tf; present: {self._present()})"
                )
            parent, flange = self._frames()
            stamps = self.tf().common_stamps(parent, flange)
            return stamps, self.tf().lookup(parent, flange, stamps)
        rows = sorted(self._pose_messages(topic), key=lambda row: row[0])
        if not rows:
            raise InputError(f"{self.source}: no messages on topic '{topic}' (present: {self._present()})")
        stamps = np.array([row[0] for row in rows], dtype=np.int64)
        frame_ids = np.array([row[1].lstrip("/") for row in rows])
        try:
            R = se3.matrix_from_quat_xyzw(np.array([row[3] for row in rows], dtype=float))
        except InputError as err:
            raise InputError(f"{self.source}: topic '{topic}': {err}") from err
        frame_T_flange = se3.make_T(R, np.array([row[2] for row in rows], dtype=float))
        base = self._base_frame
        if base is None:
            found = sorted(set(frame_ids.tolist()))
            if len(found) > 1:
                raise InputError(
                    f"{self.source}: topic '{topic}' poses are in frames {', '.join(found)}; "
                    "pass --base-frame"
                )
            base = found[0]
        base_T_flange = frame_T_flange.copy()
        for frame_id in sorted(set(frame_ids.tolist()) - {base}):
            # PoseStamped names its parent frame: bring it into the base through tf (docs/recordings.md#tf)
            mask = frame_ids == frame_id
            base_T_flange[mask] = self.tf().lookup(base, frame_id, stamps[mask]) @ frame_T_flange[mask]
        return stamps, base_T_flange
