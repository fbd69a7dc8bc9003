"""Readers behind ``handeye detect``: one interface, chosen by what the input is (docs/recordings.md).

>>> rec = open_recording("session/")            # doctest: +SKIP
>>> rec.cameras["cam0"].K                       # doctest: +SKIP
>>> for frame in rec.image_frames():            # doctest: +SKIP
...     pixels = frame.decode()
>>> stamps_ns, base_T_flange = rec.robot_poses()  # doctest: +SKIP

Inputs:

* a ROS 2 bag: a directory with ``metadata.yaml`` and its ``.mcap`` files
  (split bags; zstd/lz4 chunks; rosbag2 file compression), or one ``.mcap``;
* a Foxglove MCAP (JSON as our simulator writes it, or protobuf with
  mcap-protobuf-support installed); ``bag.py`` reads both kinds;
* a folder of images with robot poses and intrinsics (``folder.py``): our
  simulator's layout, ViSP's (``visp.py``), 4x4 text files (``matrices.py``),
  ``poses.yaml`` / ``poses.csv``; intrinsics of any kind ``intrinsics.py`` reads.

Pure I/O: decoding and tf look-ups, no detection.
"""

from __future__ import annotations

import os
from pathlib import Path

from handeye_cli.errors import InputError
from handeye_cli.io.readers.base import Recording
from handeye_cli.io.readers.controllers import PRESETS, poses_from_controller
from handeye_cli.io.readers.frames import ImageFrame
from handeye_cli.io.readers.tf import TfTree

__all__ = ["PRESETS", "ImageFrame", "Recording", "TfTree", "open_recording", "poses_from_controller"]


def _bag_files(directory: Path) -> list[Path]:
    """The files of a rosbag2 directory, in recording order, from its ``metadata.yaml``."""
    from handeye_cli.io import yaml_codec
    from handeye_cli.io.artefact import read_bytes

    meta_path = directory / "metadata.yaml"
    doc = yaml_codec.load(read_bytes(meta_path), str(meta_path))
    info = doc.get("rosbag2_bagfile_information")
    if not isinstance(info, dict):
        raise InputError(f"{meta_path}: no rosbag2_bagfile_information; not a ROS 2 bag's metadata")
    storage = info.get("storage_identifier", "mcap")
    if storage != "mcap":
        raise InputError(
            f"{meta_path}: storage {storage!r} is not read, only mcap; convert the bag with "
            "`ros2 bag convert` (storage_id: mcap)"
        )
    names = info.get("relative_file_paths")
    if not isinstance(names, list) or not names:
        raise InputError(f"{meta_path}: no relative_file_paths")
    return [directory / str(name) for name in names]


def _folder_only(source: Path, **options: object) -> None:
    """Refuse the folder-only options for a bag (its tf is base_T_flange in metres; it has camera infos)."""
    given = [name.replace("_", "-") for name, value in options.items() if value is not None]
    if given:
        raise InputError(
            f"{source}: --{', --'.join(given)} apply to a folder of images and pose files, not to a bag "
            "(ROS tf is metres, parent_T_child; intrinsics come from its camera_info)"
        )


def open_recording(
    path: str | os.PathLike[str],
    *,
    image_topics: list[str] | None = None,
    base_frame: str | None = None,
    flange_frame: str | None = None,
    pose_topic: str | None = None,
    static_tf: dict | list | None = None,
    pose_format: str | dict | None = None,
    layout: str | None = None,
    length_unit: str | None = None,
    robot_poses: str | None = None,
    intrinsics: str | os.PathLike[str] | None = None,
) -> Recording:
    """Open a recording, choosing the reader by what ``path`` is.

    Parameters
    ----------
    path : str or PathLike
        A ROS 2 bag directory (``metadata.yaml``), a directory of ``.mcap``
        files without one (read in name order), an ``.mcap`` file, or a folder
        of images.
    image_topics : list of str, optional
        Image topics (MCAP only), ``cam0`` first. By default every image topic
        with a camera info beside it, one per camera, in sorted order.
    base_frame, flange_frame : str, optional
        tf frames of the robot base and flange. By default the one chain from
        ``base_link`` / ``base`` to ``tool0`` / ``flange`` / ... (``tf.py``), or
        the frames a folder's pose file names.
    pose_topic : str, optional
        ``PoseStamped`` / ``foxglove.PoseInFrame`` topic of flange poses (MCAP
        only). By default the only such topic, else tf.
    static_tf : dict, optional
        Fixed links ``{transforms: [{parent, child, translation_m, quat_xyzw}]}``
        (or the list alone) added to the tree, for a bag without ``/tf_static``.
    pose_format : str or dict, optional
        Controller preset of a folder's ``poses.csv`` (``controllers.PRESETS``,
        or ``{"preset": "generic", "euler_seq": "ZYX", "angle_unit": "deg",
        "length_unit": "mm"}``); told from the CSV header by default.
    layout : str, optional
        A folder's layout (``folder.LAYOUTS``: ours, visp, matrices, generic);
        found from its content by default.
    length_unit : str, optional
        ``"m"`` or ``"mm"``: unit of a folder's robot pose translations
        [default: the format's, found from magnitudes for 4x4 text files].
    robot_poses : str, optional
        ``"base_T_flange"`` (default) or ``"flange_T_base"``: what a folder's
        pose files hold.
    intrinsics : str or PathLike, optional
        A folder's intrinsics file, when it holds several or none.

    Returns
    -------
    Recording
        Cameras, streamed frames, robot poses and the tf tree; what was skipped
        is in ``warnings``.

    Raises
    ------
    InputError
        If the input is missing, damaged, or ambiguous (the message lists what
        it holds and the option that settles it).
    """
    source = Path(path)
    if not source.exists():
        raise InputError(f"{os.fspath(path)}: no such file or directory")
    if source.is_dir():
        mcaps = sorted(p for p in source.iterdir() if p.name.endswith((".mcap", ".mcap.zstd", ".mcap.lz4")))
        is_bag = (source / "metadata.yaml").is_file()
        if is_bag or mcaps:
            if pose_format is not None:
                raise InputError(f"{source}: --pose-format applies to a folder's poses.csv, not to a bag")
            _folder_only(
                source, layout=layout, length_unit=length_unit, robot_poses=robot_poses, intrinsics=intrinsics
            )
            from handeye_cli.io.readers.bag import McapRecording

            files = _bag_files(source) if is_bag else mcaps
            rec = McapRecording(
                str(source),
                files,
                image_topics=image_topics,
                base_frame=base_frame,
                flange_frame=flange_frame,
                pose_topic=pose_topic,
                static_tf=static_tf,
            )
            if not is_bag:
                rec.warnings.append(f"{source}: no metadata.yaml; read its .mcap files in name order")
            return rec
        if image_topics is not None or pose_topic is not None:
            raise InputError(
                f"{source}: --image-topic and --pose-topic apply to MCAP recordings; a folder names its "
                "cameras and poses in its files"
            )
        from handeye_cli.io.readers.folder import FolderRecording

        return FolderRecording(
            source,
            pose_format=pose_format,
            base_frame=base_frame,
            flange_frame=flange_frame,
            static_tf=static_tf,
            layout=layout,
            length_unit=length_unit,
            robot_poses=robot_poses,
            intrinsics=None if intrinsics is None else Path(intrinsics),
        )
    if source.suffix.lower() != ".mcap":
        raise InputError(f"{source}: expected an .mcap file, a ROS 2 bag directory or a folder of images")
    _folder_only(
        source, layout=layout, length_unit=length_unit, robot_poses=robot_poses, intrinsics=intrinsics
    )
    from handeye_cli.io.readers.bag import McapRecording

    return McapRecording(
        str(source),
        [source],
        image_topics=image_topics,
        base_frame=base_frame,
        flange_frame=flange_frame,
        pose_topic=pose_topic,
        static_tf=static_tf,
    )
