"""Folder layouts real sessions come in: ViSP, 4x4 text files, intrinsics of every kind (folder.py et al.).

The real sets are read where they lie in ../shared (skipped with the reason when absent); every
other form is written here with known values and read back.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml

from handeye_cli.core import se3
from handeye_cli.core.camera import CameraModel
from handeye_cli.core.timematch import match_poses
from handeye_cli.errors import InputError
from handeye_cli.io.readers import open_recording
from handeye_cli.io.readers.cameras import camera_from_opencv
from handeye_cli.io.readers.intrinsics import kind_of, read_intrinsics
from handeye_cli.io.readers.matrices import parse_matrices
from tests.real_data import require, visp_flange_poses

S = 1_000_000_000
SAMPLE = Path(__file__).resolve().parents[2] / "sample_data"
K = np.array([[612.5, 0.0, 321.25], [0.0, 611.75, 242.5], [0.0, 0.0, 1.0]])


def write_png(path: Path, shape=(24, 32)) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(cv2.imencode(".png", np.full(shape, 128, np.uint8))[1].tobytes())


def random_poses(seed: int, n: int) -> np.ndarray:
    """Flange poses 0.3 - 0.9 m from the base, any orientation."""
    rng = np.random.default_rng(seed)
    t = rng.uniform(0.2, 0.5, (n, 3)) * rng.choice([-1, 1], (n, 3))
    return se3.make_T(se3.random_rotation(rng, n), t)


def poses_at_frames(rec) -> dict[str, np.ndarray]:
    """The robot pose each image pairs with, by image file (as `detect` matches them)."""
    frames = list(rec.image_frames())
    stamps, P = rec.robot_poses()
    m = match_poses(np.array([f.stamp_ns for f in frames]), stamps, P, max_dt_ns=10_000_000)
    return {f.topic: m.base_T_flange[k] for k, f in enumerate(frames) if m.ok[k]}


# --- real sets ----------------------------------------------------------------------------------


def test_visp_session_read_as_its_provenance_says():
    folder = require("visp-eye-in-hand-2022")
    rec = open_recording(folder)
    assert rec.layout == "visp" and not rec.timing_known
    cam = rec.cameras["cam0"]
    # PROVENANCE.md: px, py, u0, v0 of camera.xml, kud = -0 (no distortion), 640x480
    np.testing.assert_array_equal(
        cam.K,
        [[605.146728515625, 0, 325.53253173828125], [0, 604.79150390625, 244.95083618164062], [0, 0, 1]],
    )
    assert (cam.width_px, cam.height_px, cam.distortion_model, cam.dist.size) == (640, 480, "none", 0)
    frames = list(rec.image_frames())
    assert [f.topic for f in frames] == [f"image-{i}.png" for i in range(1, 9)]
    assert frames[0].decode().shape == (480, 640)
    by_image = poses_at_frames(rec)
    expected = visp_flange_poses(folder)  # fMe of pose_fPe_i.yaml, by tests/real_data.py's own reading
    for i in range(1, 9):
        np.testing.assert_allclose(by_image[f"image-{i}.png"], expected[i - 1], atol=1e-12)
        source = rec.frame_source(frames[i - 1])
        assert source == {"file": f"image-{i}.png", "robot_pose": f"pose_fPe_{i}.yaml"}
    assert rec.topics()["camera.xml"] == "intrinsics"  # only candidate: the pose YAMLs are not intrinsics
    assert open_recording(folder, pose_format="visp").layout == "visp"  # what a ViSP user would pass


def test_doosan_session_pairs_images_and_poses_by_number_in_metres():
    folder = require("doosan-charuco-eye-in-hand")
    rec = open_recording(folder)
    assert rec.layout == "matrices" and not rec.timing_known
    frames = list(rec.image_frames())
    names = [f.topic for f in frames]
    # 29 images: 004 and 011 are absent while their poses exist (PROVENANCE.md)
    assert len(names) == 29 and "images/img_004.png" not in names and "images/img_011.png" not in names
    stamps, P = rec.robot_poses()
    assert len(P) == 31
    assert any("mm" in n and "801.8" in n for n in rec.notes)  # the unit, found and said
    assert any("pose_004.txt" in n and "pose_011.txt" in n for n in rec.notes)
    by_image = poses_at_frames(rec)
    assert len(by_image) == 29
    # pose 000 = diag(1, -1, -1) at (447.0, 0, 395.5) mm
    np.testing.assert_allclose(
        by_image["images/img_000.png"], se3.make_T(np.diag([1.0, -1, -1]), [0.447, 0, 0.3955]), atol=1e-6
    )
    for frame in frames:
        number = frame.topic[len("images/img_") : -len(".png")]
        pose_file = f"poses/pose_{number}.txt"
        assert rec.frame_source(frame) == {"file": frame.topic, "robot_pose": pose_file}
        stored = np.loadtxt(folder / pose_file)
        np.testing.assert_allclose(by_image[frame.topic][:3, 3], stored[:3, 3] / 1e3, rtol=0, atol=1e-12)
        np.testing.assert_allclose(by_image[frame.topic][:3, :3], stored[:3, :3], atol=2e-6)  # %.6f print
    cam = rec.cameras["cam0"]
    z = np.load(folder / "camera_intrinsics.npz")
    np.testing.assert_array_equal(cam.K, z["cameraMatrix"])
    np.testing.assert_array_equal(cam.dist, z["distCoeffs"].ravel())
    # the .npz gives no size: the images' (1280x720)
    assert (cam.width_px, cam.height_px, cam.distortion_model) == (1280, 720, "plumb_bob")


# --- 4x4 text files ------------------------------------------------------------------------------


def _npz(path: Path, **arrays) -> None:
    np.savez(path, **arrays)


@pytest.mark.parametrize(
    "form", ["per_pose_m", "per_pose_mm", "flange_T_base", "one_file_count", "rows_of_16"]
)
def test_4x4_text_forms_read_back_to_1e9(tmp_path, form):
    truth = random_poses(7, 5)
    numbers = [0, 1, 2, 5, 6]  # gaps: pairing is by number, not by order
    for n in numbers:
        write_png(tmp_path / "images" / f"img_{n:03d}.png")
    _npz(tmp_path / "camera.npz", K=K, D=np.zeros(5))
    stored = truth.copy()
    options: dict = {}
    if form == "per_pose_mm":
        stored[:, :3, 3] *= 1e3
    if form == "flange_T_base":
        stored = se3.invert_T(truth)
        options = {"robot_poses": "flange_T_base"}
    if form.startswith("per_pose") or form == "flange_T_base":
        (tmp_path / "poses").mkdir()
        for n, T in zip(numbers, stored, strict=True):
            np.savetxt(tmp_path / "poses" / f"pose_{n:03d}.txt", T)
    elif form == "one_file_count":
        stored[:, :3, 3] *= 1e3  # mm, with a count line and blank lines between the matrices
        text = f"{len(stored)}\n\n" + "\n\n".join(
            "\n".join(" ".join(repr(float(v)) for v in row) for row in T) for T in stored
        )
        (tmp_path / "robot_poses.txt").write_text(text + "\n")
    else:
        (tmp_path / "poses.txt").write_text(
            "\n".join(" ".join(repr(float(v)) for v in T.ravel()) for T in stored)
        )
    rec = open_recording(tmp_path, **options)
    assert rec.layout == "matrices" and not rec.timing_known
    by_image = poses_at_frames(rec)
    for k, n in enumerate(numbers):
        np.testing.assert_allclose(by_image[f"images/img_{n:03d}.png"], truth[k], rtol=0, atol=1e-9)
    unit = "mm" if form in ("per_pose_mm", "one_file_count") else "m"
    assert any(f"read as {unit}" in note for note in rec.notes), rec.notes


def test_4x4_parsing_count_transposed_and_bracketed_rows():
    T = random_poses(3, 2)
    text = "# robot poses\n2\nPose 0:\n"
    text += "\n".join("[ " + ", ".join(repr(float(v)) for v in r) + " ];" for r in T[0])  # RoboDK rows
    text += "\nPose 1:\n" + "\n".join(" ".join(repr(float(v)) for v in r) for r in T[1].T)  # transposed
    read = parse_matrices(text, "poses.txt")
    np.testing.assert_array_equal(read.T, T)
    assert any("transposed" in n for n in read.notes)
    with pytest.raises(InputError, match=r"poses\.txt: the first line says 3 matrices, the file holds 2"):
        parse_matrices(text.replace("\n2\n", "\n3\n"), "poses.txt")


def test_length_unit_asked_when_magnitudes_are_ambiguous_and_told_by_option(tmp_path):
    truth = random_poses(5, 3)
    truth[:, :3, 3] *= 20  # 4 - 10 (m? mm?)
    (tmp_path / "poses").mkdir()
    for n, T in enumerate(truth):
        write_png(tmp_path / f"img{n}.png")
        np.savetxt(tmp_path / "poses" / f"pose{n}.txt", T)
    _npz(tmp_path / "cam.npz", cameraMatrix=K, distCoeffs=np.zeros((1, 5)), image_size=np.array([32, 24]))
    with pytest.raises(InputError, match=r"could be m or mm; pass --length-unit m or mm"):
        open_recording(tmp_path)
    rec = open_recording(tmp_path, length_unit="mm")
    np.testing.assert_allclose(poses_at_frames(rec)["img2.png"][:3, 3], truth[2, :3, 3] / 1e3, atol=1e-15)
    assert (rec.cameras["cam0"].width_px, rec.cameras["cam0"].height_px) == (32, 24)


def test_visp_poses_in_mm_are_refused_naming_the_flag_and_read_with_it(tmp_path):
    for n in (1, 2):
        write_png(tmp_path / f"franka_image-{n}.png")
        v = [100.0 * n, 200, 300, 0.1, 0.2, 0.3]
        (tmp_path / f"franka_pose_fPe_{n}.yaml").write_text(
            "rows: 6\ncols: 1\ndata:\n" + "".join(f"  - [{x}]\n" for x in v)
        )
    cam = CameraModel(
        camera_id="cam0", width_px=32, height_px=24, K=K, dist=np.zeros(0), distortion_model="none"
    )
    write_visp_xml(tmp_path / "camera.xml", cam, kud=0.0)
    with pytest.raises(InputError, match=r"they look like mm: pass --length-unit mm"):
        open_recording(tmp_path)
    rec = open_recording(tmp_path, length_unit="mm")
    P = poses_at_frames(rec)["franka_image-2.png"]
    np.testing.assert_allclose(P[:3, 3], [0.2, 0.2, 0.3], atol=1e-15)
    np.testing.assert_allclose(P[:3, :3], se3.matrix_from_rotvec(np.array([0.1, 0.2, 0.3])), atol=1e-15)


# --- intrinsics ----------------------------------------------------------------------------------


def write_visp_xml(path: Path, camera: CameraModel, *, kud: float | None) -> None:
    """Like vpXmlParserCamera::save: a model without distortion, and one with (kud, kdu) if given."""
    k = camera.K
    px, py, u0, v0 = (float(v) for v in (k[0, 0], k[1, 1], k[0, 2], k[1, 2]))
    base = f"<px>{px!r}</px><py>{py!r}</py><u0>{u0!r}</u0><v0>{v0!r}</v0>"
    models = f"<model><type>perspectiveProjWithoutDistortion</type>{base}</model>"
    if kud is not None:
        distortion = f"<kud>{kud!r}</kud><kdu>{-kud!r}</kdu>"
        models += f"<model><type>perspectiveProjWithDistortion</type>{base}{distortion}</model>"
    path.write_text(
        f'<?xml version="1.0"?>\n<root>\n  <!--vpXmlParserCamera-->\n  <camera><name>Camera</name>'
        f"<image_width>{camera.width_px}</image_width><image_height>{camera.height_px}</image_height>"
        f"{models}</camera>\n</root>\n"
    )


def _size(camera_id: str) -> tuple[int, int]:
    return (640, 480)


def test_visp_xml_with_and_without_distortion(tmp_path):
    cam = CameraModel(
        camera_id="cam0", width_px=640, height_px=480, K=K, dist=np.zeros(0), distortion_model="none"
    )
    path = tmp_path / "camera.xml"
    write_visp_xml(path, cam, kud=-0.125)
    assert kind_of(path) == "visp"
    read = read_intrinsics(path, "cam0", _size).cameras["cam0"]
    np.testing.assert_array_equal(read.K, K)
    # kud (undistorted -> distorted) is OpenCV's k1
    assert read.distortion_model == "plumb_bob" and read.dist.tolist() == [-0.125, 0, 0, 0, 0]
    write_visp_xml(path, cam, kud=None)
    read = read_intrinsics(path, "cam0", _size).cameras["cam0"]
    assert read.distortion_model == "none" and (read.width_px, read.height_px) == (640, 480)
    # the file OpenCV's FileStorage could not parse: a one-line error, not a traceback
    with pytest.raises(InputError, match=r"camera\.xml: not an OpenCV FileStorage file \(.*opencv_storage"):
        camera_from_opencv("cam0", path)


def test_kalibr_camchain_cameras_and_rig(tmp_path):
    c1_T_c0, c2_T_c1 = random_poses(11, 2)
    chain = {
        "cam0": {
            "camera_model": "pinhole",
            "intrinsics": [612.5, 611.75, 321.25, 242.5],
            "distortion_model": "radtan",
            "distortion_coeffs": [-0.25, 0.0625, 1e-4, -2e-4],
            "resolution": [640, 480],
            "rostopic": "/cam0/image_raw",
        },
        "cam1": {
            "camera_model": "pinhole",
            "intrinsics": [400.0, 401.0, 330.0, 250.0],
            "distortion_model": "equidistant",
            "distortion_coeffs": [0.01, -0.002, 0.0003, -4e-5],
            "resolution": [752, 480],
            "T_cn_cnm1": c1_T_c0.tolist(),
        },
        "cam2": {
            "camera_model": "pinhole",
            "intrinsics": [300.0, 300.0, 160.0, 120.0],
            "distortion_model": "none",
            "distortion_coeffs": [],
            "resolution": [320, 240],
            "T_cn_cnm1": c2_T_c1.tolist(),
        },
    }
    path = tmp_path / "camchain-session.yaml"
    path.write_text(yaml.safe_dump(chain))
    assert kind_of(path) == "kalibr"
    read = read_intrinsics(path, "cam0", _size)
    np.testing.assert_array_equal(read.cameras["cam0"].K, K)
    assert read.cameras["cam0"].distortion_model == "plumb_bob"
    assert read.cameras["cam0"].dist.tolist() == [-0.25, 0.0625, 1e-4, -2e-4]
    assert (read.cameras["cam1"].distortion_model, read.cameras["cam1"].width_px) == ("equidistant", 752)
    assert read.cameras["cam2"].distortion_model == "none"
    np.testing.assert_allclose(read.cam0_T_cam["cam1"], se3.invert_T(c1_T_c0), atol=1e-12)
    np.testing.assert_allclose(read.cam0_T_cam["cam2"], se3.invert_T(c2_T_c1 @ c1_T_c0), atol=1e-12)
    chain["cam1"]["camera_model"] = "omni"
    path.write_text(yaml.safe_dump(chain))
    with pytest.raises(InputError, match=r"cam1: camera_model 'omni' is not read, only pinhole"):
        read_intrinsics(path, "cam0", _size)


@pytest.mark.parametrize("keys", [("cameraMatrix", "distCoeffs"), ("K", "D")])
def test_npz_intrinsics(tmp_path, keys):
    dist = np.array([[0.0119, 0.723, 3.6e-4, -3.8e-4, -2.467]])
    path = tmp_path / "camera_intrinsics.npz"
    np.savez(path, **{keys[0]: K, keys[1]: dist})
    assert kind_of(path) == "npz"
    read = read_intrinsics(path, "cam0", _size).cameras["cam0"]
    np.testing.assert_array_equal(read.K, K)
    np.testing.assert_array_equal(read.dist, dist.ravel())
    assert (read.distortion_model, read.width_px, read.height_px) == ("plumb_bob", 640, 480)


@pytest.mark.parametrize("suffix", [".xml", ".yaml"])
def test_opencv_filestorage_intrinsics(tmp_path, suffix):
    path = tmp_path / f"intrinsics{suffix}"
    dist = np.array([[0.1, -0.01, 0.001, -0.002, 0.003, 0.01, 0.02, -0.03]])
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
    fs.write("camera_matrix", K)
    fs.write("distortion_coefficients", dist)  # no image size: taken from the images
    fs.release()
    assert kind_of(path) == "opencv"
    read = read_intrinsics(path, "cam0", _size).cameras["cam0"]
    np.testing.assert_array_equal(read.K, K)
    np.testing.assert_array_equal(read.dist, dist.ravel())
    assert (read.distortion_model, read.width_px) == ("rational_polynomial", 640)


def test_several_intrinsics_lists_only_candidates_and_the_option_settles_it(tmp_path):
    cam = CameraModel(
        camera_id="cam0", width_px=32, height_px=24, K=K, dist=np.zeros(0), distortion_model="none"
    )
    for n in (1, 2):
        write_png(tmp_path / f"image-{n}.png")
        (tmp_path / f"pose_fPe_{n}.yaml").write_text(
            f"rows: 6\ncols: 1\ndata:\n  - [0.{n}]\n  - [0.2]\n  - [0.3]\n  - [0]\n  - [0]\n  - [0]\n"
        )
    (tmp_path / "board.yaml").write_text("type: chessboard\nsquares_x: 9\nsquares_y: 6\nsquare_mm: 20\n")
    write_visp_xml(tmp_path / "camera.xml", cam, kud=None)
    np.savez(tmp_path / "old.npz", K=2 * K)
    with pytest.raises(InputError) as err:
        open_recording(tmp_path)
    message = str(err.value)
    assert "several intrinsics files for cam0 (candidates: camera.xml, old.npz); pass --intrinsics" in message
    assert "pose_fPe" not in message and "board.yaml" not in message
    rec = open_recording(tmp_path, intrinsics=tmp_path / "camera.xml")
    np.testing.assert_array_equal(rec.cameras["cam0"].K, K)


def test_layout_ambiguity_is_named_and_forced(tmp_path):
    truth = random_poses(2, 2)
    (tmp_path / "poses").mkdir()
    for n, T in enumerate(truth):
        write_png(tmp_path / f"img{n}.png")
        np.savetxt(tmp_path / "poses" / f"pose{n}.txt", T)
    poses = [{"base_T_flange": T.tolist()} for T in truth[::-1]]
    (tmp_path / "poses.yaml").write_text(yaml.safe_dump({"poses": poses}))
    _npz(tmp_path / "cam.npz", K=K, D=np.zeros(4))
    with pytest.raises(
        InputError, match=r"robot poses in the generic and the matrices layouts; pass --layout"
    ):
        open_recording(tmp_path)
    by_matrices = poses_at_frames(open_recording(tmp_path, layout="matrices"))
    by_yaml = poses_at_frames(open_recording(tmp_path, layout="generic"))
    np.testing.assert_allclose(by_matrices["img0.png"], truth[0], atol=1e-12)
    np.testing.assert_allclose(by_yaml["img0.png"], truth[1], atol=1e-12)


def test_bag_refuses_the_folder_options():
    bag = SAMPLE / "e2h_parallel4" / "session.mcap"
    with pytest.raises(InputError, match=r"--length-unit, --robot-poses apply to a folder"):
        open_recording(bag, length_unit="mm", robot_poses="flange_T_base")


def test_bag_frames_name_their_topic_and_stamp(tmp_path):
    from tests.ros2 import S, camera_info, image, write_bag

    pixels = np.arange(24 * 32, dtype=np.uint8).reshape(24, 32)
    stamps = [S + 50_000_000, S + 250_000_000]
    msgs = [("/cam/camera_info", camera_info(32, 24, K.tolist(), "plumb_bob", [0.0] * 5), S)]
    msgs += [("/cam/image_raw", image(t, pixels, "mono8"), t + 1_000_000) for t in stamps]
    write_bag(tmp_path / "bag", msgs)
    rec = open_recording(tmp_path / "bag")
    assert rec.timing_known
    assert [rec.frame_source(f) for f in rec.image_frames()] == [
        {"topic": "/cam/image_raw", "stamp_ns": t} for t in stamps
    ]


def test_stereo_folder_with_a_kalibr_camchain_gives_the_rig(tmp_path):
    c1_T_c0 = random_poses(13, 1)[0]
    chain = {
        f"cam{i}": {
            "camera_model": "pinhole",
            "intrinsics": [612.5, 611.75, 321.25, 242.5],
            "distortion_model": "radtan",
            "distortion_coeffs": [0.0, 0.0, 0.0, 0.0],
            "resolution": [32, 24],
        }
        for i in range(2)
    }
    chain["cam1"]["T_cn_cnm1"] = c1_T_c0.tolist()
    (tmp_path / "camchain.yaml").write_text(yaml.safe_dump(chain))
    truth = random_poses(17, 2)
    (tmp_path / "poses").mkdir()
    for n, T in enumerate(truth):
        np.savetxt(tmp_path / "poses" / f"pose_{n}.txt", T)
        for cam in ("cam0", "cam1"):
            write_png(tmp_path / "images" / cam / f"{n}.png")
    rec = open_recording(tmp_path)
    assert sorted(rec.cameras) == ["cam0", "cam1"]
    np.testing.assert_allclose(rec.rig["cam1"], se3.invert_T(c1_T_c0), atol=1e-12)
    frames = list(rec.image_frames())
    # the two cameras' n-th images share a stamp (one frame) and the pose of pose_n.txt
    assert [(f.stamp_ns, f.camera_id) for f in frames] == [(0, "cam0"), (0, "cam1"), (S, "cam0"), (S, "cam1")]
    np.testing.assert_allclose(poses_at_frames(rec)["images/cam1/1.png"], truth[1], atol=1e-12)
