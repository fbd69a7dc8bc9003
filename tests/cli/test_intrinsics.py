"""`handeye intrinsics`: the sample stereo session end to end, the output formats read back by our
readers and by OpenCV with the same projections, and bad input refused."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from handeye_cli.core import se3
from handeye_cli.io import yaml_codec
from handeye_cli.io.camera_files import encode_cameras, write_cameras
from handeye_cli.io.readers.intrinsics import read_intrinsics
from handeye_cli.stages.intrinsics import Outcome, camera_entries
from tests.cli.conftest import run_cli
from tests.core.test_intrinsics import H, W, default_calibration

SESSION = Path(__file__).resolve().parents[2] / "sample_data" / "eih_arm6_stereo" / "session"


@pytest.fixture(scope="module")
def calibrated(tmp_path_factory):
    out = tmp_path_factory.mktemp("intrinsics")
    res = run_cli(
        [
            "intrinsics",
            str(SESSION),
            "-o",
            str(out / "cameras.yaml"),
            "--coverage",
            str(out / "cov.png"),
            "-j",
            "1",
        ]
    )
    assert res.exit_code == 0, res.stderr
    return out, res.stderr


def test_sample_session_recovers_both_cameras_and_the_rig(calibrated):
    out, log = calibrated
    doc = yaml_codec.load((out / "cameras.yaml").read_bytes(), "cameras.yaml")
    truth = yaml_codec.load((SESSION / "cameras.yaml").read_bytes(), "truth")
    for cam, true in zip(doc["cameras"], truth["cameras"], strict=True):
        K, Kt = np.asarray(cam["K"]), np.asarray(true["K"])
        s = cam["sigma"]
        sig = np.array([s["fx_px"], s["fy_px"], s["cx_px"], s["cy_px"]])
        err = np.abs(K[[0, 1, 0, 1], [0, 1, 2, 2]] - Kt[[0, 1, 0, 1], [0, 1, 2, 2]])
        assert np.all(err < 4 * sig), (cam["camera_id"], err, sig)
        assert cam["rms_px"] < 0.1  # rendered corners: the detect stage measures ~0.02-0.03 px
    rig = doc["cameras"][1]
    t = np.asarray(rig["cam0_T_cam"]["translation_m"]) * 1e3
    sigma_t = np.asarray(rig["cam0_T_cam_sigma"]["translation_mm"])
    assert np.all(np.abs(t - [60.0, 0.0, 0.0]) < 4 * sigma_t + 1e-3)
    assert "cam0_T_cam1" in log and "+-" in log
    assert "warning: cam0: no corners in the image's" in log  # the sample's board never reaches the corners
    assert (out / "cov.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_detect_takes_the_written_cameras_and_rig(calibrated, tmp_path):
    out, _ = calibrated
    det = tmp_path / "det.yaml"
    res = run_cli(
        ["detect", str(SESSION), "--intrinsics", str(out / "cameras.yaml"), "-o", str(det), "-j", "1"]
    )
    assert res.exit_code == 0, res.stderr
    doc = yaml_codec.load(det.read_bytes(), "det")
    ours = yaml_codec.load((out / "cameras.yaml").read_bytes(), "ours")
    for got, want in zip(doc["cameras"], ours["cameras"], strict=True):
        np.testing.assert_array_equal(got["K"], want["K"])
        if "cam0_T_cam" in want:  # quaternion round trip: equal to rounding
            for key in ("translation_m", "quat_xyzw"):
                np.testing.assert_allclose(got["cam0_T_cam"][key], want["cam0_T_cam"][key], atol=1e-12)
    # and the same corners again, from the detections artefact: the same calibration
    # (detected with the new intrinsics, so the ChArUco corners move a little: within 2 sigma)
    again = tmp_path / "cameras_again.yaml"
    res = run_cli(["intrinsics", str(det), "-o", str(again), "-q"])
    assert res.exit_code == 0, res.stderr
    for got, want in zip(
        yaml_codec.load(again.read_bytes(), "again")["cameras"], ours["cameras"], strict=True
    ):
        d = np.abs(np.asarray(got["K"]) - np.asarray(want["K"]))[[0, 1, 0, 1], [0, 1, 2, 2]]
        s = want["sigma"]
        assert np.all(d < 2 * np.array([s["fx_px"], s["fy_px"], s["cx_px"], s["cy_px"]]))


def _entry(model: str, seed: int = 3) -> tuple[dict, object]:
    res = default_calibration(model, seed)  # thin_prism: parametric-bootstrap sigma, ~6 s, once
    return camera_entries(Outcome(cameras={"cam0": res})), res


@pytest.mark.parametrize(
    ("model", "name"),
    [
        ("plumb_bob", "camera.yaml"),
        ("plumb_bob", "camera.xml"),
        ("rational_polynomial", "left_camera_info.yaml"),
        ("equidistant", "fisheye.yaml"),
        ("equidistant", "cameras.yaml"),
        ("thin_prism", "camera.yaml"),
        ("thin_prism", "cameras.yaml"),
    ],
)
def test_written_files_read_back_with_the_same_projections(tmp_path, model, name):
    import cv2

    entries, res = _entry(model)
    fmt = "ours" if name.startswith("cameras") else "ros" if "camera_info" in name else "opencv"
    (path,) = write_cameras(tmp_path / name, entries, fmt)
    cam = read_intrinsics(path, "cam0", lambda c: (W, H)).cameras["cam0"]
    assert cam.distortion_model == model and (cam.width_px, cam.height_px) == (W, H)
    pts = se3.apply_T(se3.make_T(np.eye(3), [0.02, -0.03, 0.5]), views_points())
    rvec = tvec = np.zeros(3)
    if model == "equidistant":
        want, _ = cv2.fisheye.projectPoints(pts.reshape(-1, 1, 3), rvec, tvec, res.K, res.dist)
    else:
        want, _ = cv2.projectPoints(pts, rvec, tvec, res.K, res.dist)
    np.testing.assert_allclose(cam.project(pts), want.reshape(-1, 2), atol=1e-9)
    if fmt == "opencv":
        fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
        np.testing.assert_array_equal(fs.getNode("camera_matrix").mat(), res.K)
        np.testing.assert_array_equal(fs.getNode("distortion_coefficients").mat().ravel(), res.dist)
        assert fs.getNode("rms_px").real() == pytest.approx(res.rms_px, rel=1e-15)
        assert int(fs.getNode("image_width").real()) == W
        fs.release()


#: The keys camera_calibration_parsers' readCalibrationYml looks up (ros-perception/image_common,
#: camera_calibration_parsers/src/parse_yml.cpp); it reads each by name and ignores any other key.
ROS_PARSER_KEYS = (
    "camera_name",
    "image_width",
    "image_height",
    "camera_matrix",
    "distortion_model",
    "distortion_coefficients",
    "rectification_matrix",
    "projection_matrix",
)


def _read_like_camera_calibration_parsers(doc: dict) -> dict:
    """readCalibrationYml in Python: its keys by name, matrices as rows x cols of data, the rest unread."""
    out = {"camera_name": doc.get("camera_name", "unknown"), "width": int(doc["image_width"])}
    out["height"] = int(doc["image_height"])
    for key, shape in (
        ("camera_matrix", (3, 3)),
        ("rectification_matrix", (3, 3)),
        ("projection_matrix", (3, 4)),
    ):
        m = doc[key]
        assert (m["rows"], m["cols"]) == shape, key  # the C++ parser asserts the fixed sizes
        out[key] = np.asarray(m["data"][: shape[0] * shape[1]], float).reshape(shape)
    D = doc["distortion_coefficients"]
    out["D"] = np.asarray(D["data"][: D["rows"] * D["cols"]], float)
    out["distortion_model"] = doc.get("distortion_model", "plumb_bob")
    return out


@pytest.mark.parametrize(("model", "name"), [("plumb_bob", "camera.yaml"), ("thin_prism", "camera.xml")])
def test_sigma_and_its_method_in_opencv_filestorage(tmp_path, model, name):
    import cv2

    entries, res = _entry(model)
    (path,) = write_cameras(tmp_path / name, entries, "opencv")
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    try:
        assert fs.getNode("sigma_method").string() == res.sigma_method
        assert fs.getNode("corner_sigma_px").real() == pytest.approx(res.corner_sigma_px, rel=1e-15)
        for n in res.param_names:
            key = f"sigma_{n}_px" if n in ("fx", "fy", "cx", "cy") else f"sigma_{n}"
            assert fs.getNode(key).real() == pytest.approx(res.sigma[n], rel=1e-15), key
        np.testing.assert_array_equal(fs.getNode("camera_matrix").mat(), res.K)
        np.testing.assert_array_equal(fs.getNode("distortion_coefficients").mat().ravel(), res.dist)
    finally:
        fs.release()
    cam = read_intrinsics(path, "cam0", lambda c: (W, H)).cameras["cam0"]  # and our reader still takes it
    np.testing.assert_array_equal(cam.K, res.K)
    np.testing.assert_array_equal(cam.dist, res.dist)


@pytest.mark.parametrize("model", ["plumb_bob", "rational_polynomial", "equidistant"])
def test_sigma_and_its_method_in_ros_camera_info(tmp_path, model):
    import yaml

    entries, res = _entry(model)
    (path,) = write_cameras(tmp_path / "left_camera_info.yaml", entries, "ros")
    text = path.read_text()
    assert text.startswith("# sigma: 1-sigma of each parameter")
    doc = yaml.safe_load(text)
    assert doc["sigma_method"] == res.sigma_method and doc["rms_px"] == res.rms_px
    assert doc["sigma"]["cx_px"] == res.sigma["cx"] and doc["sigma"]["k1"] == res.sigma["k1"]
    assert set(doc) == {*ROS_PARSER_KEYS, "rms_px", "corner_sigma_px", "sigma_method", "sigma"}
    ros = _read_like_camera_calibration_parsers(doc)  # what ROS reads: the estimate, unchanged
    np.testing.assert_array_equal(ros["camera_matrix"], res.K)
    np.testing.assert_array_equal(ros["D"], res.dist)
    assert (ros["width"], ros["height"], ros["distortion_model"]) == (W, H, model)
    cam = read_intrinsics(path, "cam0", lambda c: (W, H)).cameras["cam0"]
    pts = se3.apply_T(se3.make_T(np.eye(3), [0.02, -0.03, 0.5]), views_points())
    want = _project_cv(model, pts, res.K, res.dist)
    np.testing.assert_allclose(cam.project(pts), want, atol=1e-9)


def _project_cv(model: str, pts: np.ndarray, K, dist) -> np.ndarray:
    import cv2

    zero = np.zeros(3)
    if model == "equidistant":
        return cv2.fisheye.projectPoints(pts.reshape(-1, 1, 3), zero, zero, K, dist)[0].reshape(-1, 2)
    return cv2.projectPoints(pts, zero, zero, K, dist)[0].reshape(-1, 2)


def test_thin_prism_calibration_feeds_pnp_exactly(tmp_path):
    """intrinsics -> file -> the camera detect reads -> PnP, on views simulated through thin_prism."""
    import cv2

    from handeye_cli.core.board import BoardSpec
    from handeye_cli.core.pnp import pose_from_corners

    entries, res = _entry("thin_prism")
    (path,) = write_cameras(tmp_path / "camera.yaml", entries, "opencv")
    cam = read_intrinsics(path, "cam0", lambda c: (W, H)).cameras["cam0"]
    assert cam.distortion_model == "thin_prism" and cam.dist.size == 12 and np.any(cam.dist[8:] != 0)
    np.testing.assert_array_equal(cam.dist, res.dist)
    board = BoardSpec.from_dict({"type": "chessboard", "squares_x": 11, "squares_y": 8, "square_mm": 30.0})
    obj = board.object_points()
    rng = np.random.default_rng(4)
    for _ in range(5):
        R = se3.matrix_from_rotvec(rng.normal(0, 0.35, 3))
        cam_T_target = se3.make_T(R, [0.0, 0.0, 0.55] - R @ obj.mean(axis=0) + rng.normal(0, 0.03, 3))
        rvec, tvec = cv2.Rodrigues(cam_T_target[:3, :3])[0], cam_T_target[:3, 3]
        corners, _ = cv2.projectPoints(obj, rvec, tvec, res.K, res.dist)  # OpenCV, 12 coefficients
        corners = corners.reshape(-1, 2)
        np.testing.assert_allclose(cam.project(se3.apply_T(cam_T_target, obj)), corners, rtol=0, atol=1e-9)
        det = pose_from_corners(corners, np.arange(len(obj)), board, cam)
        assert det.ok and det.reproj_rms_px < 1e-9
        np.testing.assert_allclose(det.cam_T_target, cam_T_target, rtol=0, atol=1e-9)


def test_thin_prism_summary_warns_about_the_principal_point():
    from handeye_cli.stages.intrinsics import summary

    _, res = _entry("thin_prism")
    cov = {"camera_id": "cam0", "tilts_deg": np.array([10.0, 30.0]), "empty_names": []}
    text = summary(Outcome(cameras={"cam0": res}, coverage=[cov]))
    assert "warning: cam0: thin_prism's cx, cy trade with a tilt of the camera frame" in text
    # the method of the 1-sigma is named, with how much wider than the linearised one it is
    assert "1-sigma: parametric bootstrap (16 calibrations from scratch of corners simulated" in text
    assert "wider than the linearised covariance (fx x" in text
    _, plain = _entry("plumb_bob")
    plain_text = summary(Outcome(cameras={"cam0": plain}, coverage=[cov]))
    assert "tilt of the camera frame" not in plain_text
    assert "1-sigma: linearised (Gauss-Newton covariance at the corner noise)" in plain_text


def test_sigma_method_is_written_with_the_camera(tmp_path):
    entries, res = _entry("thin_prism")
    assert entries[0]["sigma_method"] == res.sigma_method == "parametric_bootstrap"
    (path,) = write_cameras(tmp_path / "cameras.yaml", entries, "ours")
    doc = yaml_codec.load(path.read_bytes(), "cameras.yaml")
    assert doc["cameras"][0]["sigma_method"] == "parametric_bootstrap"
    assert doc["cameras"][0]["sigma"]["cx_px"] == pytest.approx(res.sigma["cx"], rel=1e-12)
    assert _entry("plumb_bob")[0][0]["sigma_method"] == "linearised"


@pytest.mark.slow
def test_detect_takes_a_thin_prism_calibration(calibrated, tmp_path):
    """The sample session's corners calibrated as thin_prism, then detect with that file (~1 min)."""
    out, _ = calibrated
    det = tmp_path / "det.yaml"
    res = run_cli(
        ["detect", str(SESSION), "--intrinsics", str(out / "cameras.yaml"), "-o", str(det), "-j", "1"]
    )
    assert res.exit_code == 0, res.stderr
    thin = tmp_path / "cameras_thin.yaml"
    res = run_cli(["intrinsics", str(det), "--model", "thin_prism", "-o", str(thin), "-q"])
    assert res.exit_code == 0, res.stderr
    det2 = tmp_path / "det2.yaml"
    res = run_cli(["detect", str(SESSION), "--intrinsics", str(thin), "-o", str(det2), "-j", "1"])
    assert res.exit_code == 0, res.stderr
    got = yaml_codec.load(det2.read_bytes(), "det2")
    want = yaml_codec.load(thin.read_bytes(), "thin")["cameras"]
    for cam, w in zip(got["cameras"], want, strict=True):
        assert cam["distortion_model"] == "thin_prism" and len(cam["dist"]) == 12
        np.testing.assert_array_equal(cam["dist"], w["dist"])
    first = yaml_codec.load(det.read_bytes(), "det")["frames"]
    n_ok = [sum(f["status"] == "ok" for f in frames) for frames in (first, got["frames"])]
    assert n_ok[1] == n_ok[0] > 0


def views_points() -> np.ndarray:
    g = np.stack(np.meshgrid(np.linspace(-0.2, 0.2, 7), np.linspace(-0.15, 0.15, 5)), -1).reshape(-1, 2)
    return np.hstack([g, np.zeros((len(g), 1))])


def test_thin_prism_has_no_ros_form_and_bad_suffix_is_refused(tmp_path):
    from handeye_cli.errors import InputError

    entries, _ = _entry("thin_prism")
    with pytest.raises(InputError, match="no ROS camera_info name"):
        encode_cameras(tmp_path / "x_camera_info.yaml", entries, "ros")
    # OpenCV FileStorage carries its 12 coefficients
    files = encode_cameras(tmp_path / "tp.yaml", entries, "opencv")
    assert b"cols: 12" in next(iter(files.values()))
    res = run_cli(["intrinsics", str(SESSION), "-o", str(tmp_path / "cam.txt")])
    assert res.exit_code == 2 and "must end in" in res.stderr
    assert not (tmp_path / "cam.txt").exists()
    res = run_cli(["intrinsics", str(SESSION), "-o", str(tmp_path / "c.yaml"), "--fix", "k9"])
    assert res.exit_code == 2 and "k9" in res.stderr


def test_select_chooses_n_views_per_camera(tmp_path):
    # a detections artefact is a source too (no image decoding): write one with detect, then --select 6
    det = tmp_path / "det.yaml"
    assert run_cli(["detect", str(SESSION), "-o", str(det), "-j", "1", "-q"]).exit_code == 0
    out = tmp_path / "cameras_sel.yaml"
    res = run_cli(["intrinsics", str(det), "-o", str(out), "--select", "6", "--keep-outliers"])
    assert res.exit_code == 0, res.stderr
    assert "cam0: --select chose 6 of 15 views" in res.stderr
    assert all(c["n_views"] == 6 for c in yaml_codec.load(out.read_bytes(), "sel")["cameras"])
    res = run_cli(["intrinsics", str(det), "-o", str(tmp_path / "c2.yaml"), "--select", "2"])
    assert res.exit_code == 2 and "--select 2" in res.stderr


@pytest.mark.slow
def test_doosan_real_session_agrees_with_its_own_intrinsics(tmp_path):
    """12 s: 29 real ChArUco images; the lab's camera_intrinsics.npz is the reference (PROVENANCE.md)."""
    import cv2

    from tests.real_data import require

    folder = require("doosan-charuco-eye-in-hand")
    board = tmp_path / "board.yaml"  # PROVENANCE.md: ChArUco 7x5 squares, 30 mm, 22 mm markers, DICT_4X4_50
    board.write_text(
        "type: charuco\nsquares_x: 7\nsquares_y: 5\nsquare_mm: 30.0\nmarker_mm: 22.0\ndictionary: DICT_4X4_50\n"
    )
    out = tmp_path / "doosan.yaml"
    res = run_cli(["intrinsics", str(folder), "--board", str(board), "-o", str(out), "-j", "1"])
    assert res.exit_code == 0, res.stderr
    fs = cv2.FileStorage(str(out), cv2.FILE_STORAGE_READ)
    K = fs.getNode("camera_matrix").mat()
    sigma = np.array([fs.getNode(f"sigma_{n}_px").real() for n in ("fx", "fy", "cx", "cy")])
    assert 0.3 < fs.getNode("rms_px").real() < 1.5  # real corners: measured 0.74 px
    fs.release()
    with np.load(folder / "camera_intrinsics.npz") as z:
        ref = z["cameraMatrix"]
    diff = np.abs(K - ref)[[0, 1, 0, 1], [0, 1, 2, 2]]
    assert np.all(diff < 3 * sigma), (
        diff,
        sigma,
    )  # measured: 1.6, 3.1, 4.4, 1.3 px against sigmas of 3.4-3.9


@pytest.mark.slow
def test_doosan_without_its_intrinsics_file_then_detect_takes_ours(tmp_path):
    """25 s: the session as a new user has it, without camera_intrinsics.npz (issue 14's case)."""
    from tests.real_data import require

    source = require("doosan-charuco-eye-in-hand")
    folder = tmp_path / "session"
    folder.mkdir()
    for p in source.iterdir():
        if p.name != "camera_intrinsics.npz":
            (folder / p.name).symlink_to(p)
    board = tmp_path / "board.yaml"
    board.write_text(
        "type: charuco\nsquares_x: 7\nsquares_y: 5\nsquare_mm: 30.0\nmarker_mm: 22.0\ndictionary: DICT_4X4_50\n"
    )
    out = tmp_path / "camera.yaml"
    res = run_cli(["intrinsics", str(folder), "--board", str(board), "-o", str(out), "-j", "1"])
    assert res.exit_code == 0, res.stderr
    assert "nominal camera" in res.stderr and "detecting again" in res.stderr
    assert "19 views" in res.stderr  # as many as with the lab's intrinsics as the seed
    det = tmp_path / "det.yaml"
    res = run_cli(
        ["detect", str(folder), "--board", str(board), "--intrinsics", str(out), "-o", str(det), "-j", "1"]
        + ["--configuration", "eye_in_hand"]
    )
    assert res.exit_code == 0, res.stderr
    cams = yaml_codec.load(det.read_bytes(), "det")["cameras"]
    import cv2

    fs = cv2.FileStorage(str(out), cv2.FILE_STORAGE_READ)
    np.testing.assert_array_equal(cams[0]["K"], fs.getNode("camera_matrix").mat())
    fs.release()


def test_visp_real_images_agree_with_the_published_camera_xml(tmp_path):
    """8 real 640x480 chessboard images; ViSP's camera.xml (no distortion) is the reference (PROVENANCE.md).

    camera.xml states no accuracy, and its values are float32 (px = 605.146728515625): a RealSense
    factory calibration, not one fitted to these 8 images. Fitted in camera.xml's own model (no
    distortion: --fix k1 k2 k3 p1), ours is 1.5-1.9 % shorter in focal length and 4.3 / 2.6 px off in
    cx / cy, 4 sigma of our 8-view estimate. The tolerance that can be justified is the image
    evidence: with the board poses re-fitted, the published intrinsics reproject the same corners
    at an RMS within 5 % of ours (measured 0.615 against 0.593 px, +3.6 %: at the 0.43 px corner
    noise the corners barely prefer ours), and within 2.5 % in focal length and principal point
    of the image size, which a user would call the same camera.
    """
    import cv2

    from handeye_cli.io.readers.visp import camera_from_visp_xml
    from tests.real_data import require

    folder = require("visp-eye-in-hand-2022")
    board = tmp_path / "board.yaml"  # 9x6 inner corners, 26.2 mm (PROVENANCE.md)
    board.write_text("type: chessboard\nsquares_x: 10\nsquares_y: 7\nsquare_mm: 26.2\n")
    out = tmp_path / "camera.yaml"
    det = tmp_path / "det.yaml"
    detect = ["detect", str(folder), "--board", str(board), "-o", str(det), "-j", "1"]
    res = run_cli([*detect, "--configuration", "eye_in_hand"])
    assert res.exit_code == 0, res.stderr
    args = ["intrinsics", str(det), "-o", str(out), "--keep-outliers"]
    res = run_cli([*args, "--fix", "k1", "--fix", "k2", "--fix", "k3", "--fix", "p1"])
    assert res.exit_code == 0, res.stderr
    assert "8 views" in res.stderr
    ours = read_intrinsics(out, "cam0", lambda c: (640, 480)).cameras["cam0"]
    ref = camera_from_visp_xml("cam0", folder / "camera.xml")
    assert not np.any(ours.dist) and (ref.width_px, ref.height_px) == (640, 480)
    f, f_ref = ours.K[[0, 1], [0, 1]], ref.K[[0, 1], [0, 1]]
    c, c_ref = ours.K[[0, 1], [2, 2]], ref.K[[0, 1], [2, 2]]
    assert np.all(np.abs(f / f_ref - 1) < 0.025), (f, f_ref)  # measured 1.5 %, 1.9 %
    assert np.all(np.abs(c - c_ref) < 0.025 * np.array([640, 480])), (c, c_ref)  # measured 4.3, 2.6 px
    # the image evidence: the same corners, poses fitted, through either camera
    frames = [fr for fr in yaml_codec.load(det.read_bytes(), "det")["frames"] if fr["status"] == "ok"]
    from handeye_cli.core.board import BoardSpec

    obj = BoardSpec.from_dict(yaml_codec.load(board.read_bytes(), "board")).object_points()
    O = [obj[fr["point_ids"]].astype(np.float32) for fr in frames]
    Im = [np.asarray(fr["corners_px"], dtype=np.float32) for fr in frames]
    fixed = (
        cv2.CALIB_USE_INTRINSIC_GUESS
        | cv2.CALIB_FIX_PRINCIPAL_POINT
        | cv2.CALIB_FIX_FOCAL_LENGTH
        | cv2.CALIB_FIX_K1
        | cv2.CALIB_FIX_K2
        | cv2.CALIB_FIX_K3
        | cv2.CALIB_ZERO_TANGENT_DIST
    )
    rms = [
        cv2.calibrateCamera(O, Im, (640, 480), cam.K.copy(), np.zeros(5), flags=fixed)[0]
        for cam in (ours, ref)
    ]
    fs = cv2.FileStorage(str(out), cv2.FILE_STORAGE_READ)
    assert rms[0] == pytest.approx(fs.getNode("rms_px").real(), rel=1e-3)
    fs.release()
    assert rms[0] <= rms[1] < 1.05 * rms[0], rms


def test_opencv_file_with_12_coefficients_and_no_model_is_thin_prism(tmp_path):
    import cv2

    _, res = _entry("thin_prism")
    path = (
        tmp_path / "calib.yaml"
    )  # as a bare cv2.calibrateCamera(..., CALIB_THIN_PRISM_MODEL) script writes it
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
    fs.write("image_width", W)
    fs.write("image_height", H)
    fs.write("camera_matrix", res.K)
    fs.write("distortion_coefficients", res.dist.reshape(1, -1))
    fs.release()
    cam = read_intrinsics(path, "cam0", lambda c: (W, H)).cameras["cam0"]
    assert cam.distortion_model == "thin_prism"
    np.testing.assert_array_equal(cam.dist, res.dist)
