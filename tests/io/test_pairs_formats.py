"""Pose pairs in other tools' layouts, read from files written here: exact round trips to 1e-9.

The poses are built by hand (fixed axis-angle rotations and translations), a
consistent chain per configuration, so each reader is checked against the
poses it was given, in metres and in millimetres, as given and inverted.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml

from handeye_cli.core import se3
from handeye_cli.errors import InputError
from handeye_cli.io.artefact import make_provenance
from handeye_cli.io.pairs_conventions import inversion_jacobian
from handeye_cli.io.posepairs import PairOptions, read_poses
from handeye_cli.io.schema import validate
from handeye_cli.model import pose_from_dict

# hand-eye X and the fixed transform Y (eye-in-hand: flange_T_cam, base_T_target)
X = se3.make_T(se3.matrix_from_rotvec([0.1, -0.2, 0.3]), [0.05, -0.02, 0.11])
Y = se3.make_T(se3.matrix_from_rotvec([0.0, 0.0, 1.2]), [0.8, 0.1, 0.02])


def _robot(n: int = 8) -> np.ndarray:
    """Flange poses with well-spread rotations, about 0.5 m from the base."""
    out = []
    for i in range(n):
        rv = [0.4 * np.cos(1.3 * i), 0.5 * np.sin(0.7 * i), 0.3 + 0.25 * i]
        out.append(
            se3.make_T(se3.matrix_from_rotvec(rv), [0.4 + 0.03 * i, -0.1 + 0.05 * np.sin(i), 0.5 - 0.02 * i])
        )
    return np.stack(out)


def _eye_in_hand(P: np.ndarray) -> np.ndarray:
    return np.stack([se3.invert_T(X) @ se3.invert_T(p) @ Y for p in P])  # cam_T_target


def _eye_to_hand(P: np.ndarray) -> np.ndarray:
    # base_T_flange @ flange_T_target = base_T_cam @ cam_T_target, with X = base_T_cam, Y = flange_T_target
    base_T_cam = se3.make_T(se3.matrix_from_rotvec([2.0, 0.3, -0.4]), [1.1, 0.2, 0.9])
    return np.stack([se3.invert_T(base_T_cam) @ p @ X for p in P])


def _arrays(doc: dict) -> tuple[np.ndarray, np.ndarray]:
    P = np.stack([pose_from_dict(f["base_T_flange"], "P") for f in doc["frames"]])
    C = np.stack([pose_from_dict(f["observations"][0]["cam_T_target"], "C") for f in doc["frames"]])
    return P, C


def _mm(T: np.ndarray) -> np.ndarray:
    return se3.make_T(T[:, :3, :3], T[:, :3, 3] * 1e3)


def _opencv_yaml(P: np.ndarray, C: np.ndarray) -> str:
    def mat(name: str, M: np.ndarray) -> str:
        data = ", ".join(repr(float(v)) for v in M.ravel())
        return f"{name}: !!opencv-matrix\n   rows: 4\n   cols: 4\n   dt: d\n   data: [ {data} ]\n"

    body = "".join(mat(f"T1_{i}", p) + mat(f"T2_{i}", c) for i, (p, c) in enumerate(zip(P, C, strict=True)))
    return f"%YAML:1.0\nframeCount: {len(P)}\n" + body


def _read(path, **kw):
    prov = make_provenance(["handeye", "solve"], {}, {})
    return read_poses(path, provenance=prov, kinds=("poseset", "detections"), **kw)


@pytest.mark.parametrize("unit", ["m", "mm"])
def test_camodocal_opencv_yaml_eye_to_hand(tmp_path, unit):
    P = _robot()
    C = _eye_to_hand(P)
    f = tmp_path / "TransformPairsInput.yml"
    f.write_text(_opencv_yaml(*((P, C) if unit == "m" else (_mm(P), _mm(C)))))
    notes: list[str] = []
    doc = _read(f, log=notes.append)  # no configuration: found (noise-free: the other one does not close)
    assert doc["configuration"] == "eye_to_hand"
    assert any("found from the data" in n for n in notes)
    if unit == "mm":
        assert "read as mm" in " ".join(notes)
    P2, C2 = _arrays(doc)
    np.testing.assert_allclose(P2, P, atol=1e-9)
    np.testing.assert_allclose(C2, C, atol=1e-9)
    validate(doc, source="test", kind="poseset")


def test_camodocal_with_a_missing_matrix_names_it(tmp_path):
    P = _robot(4)
    text = _opencv_yaml(P, _eye_to_hand(P)).replace("T2_2:", "T9_2:")
    f = tmp_path / "pairs.yml"
    f.write_text(text)
    with pytest.raises(InputError, match=r"pairs.yml: T2_2: expected a 4x4"):
        _read(f, configuration="eye_to_hand")


@pytest.mark.parametrize(
    "flags", [{}, {"robot_poses": "flange_T_base"}, {"camera_poses_are": "target_T_cam"}]
)
def test_moveit_json_as_given_and_inverted(tmp_path, flags):
    P = _robot()
    C = _eye_to_hand(P)
    Pf = se3.invert_T(P) if flags.get("robot_poses") else P
    Cf = se3.invert_T(C) if flags.get("camera_poses_are") else C
    f = tmp_path / "pose_samples.json"
    f.write_text(json.dumps([[p.tolist(), c.tolist()] for p, c in zip(Pf, Cf, strict=True)]))
    doc = _read(f, configuration="eye_to_hand", options=PairOptions(**flags))
    P2, C2 = _arrays(doc)
    np.testing.assert_allclose(P2, P, atol=1e-9)
    np.testing.assert_allclose(C2, C, atol=1e-9)


def test_moveit_json_in_mm_by_flag_and_found(tmp_path):
    P = _robot()
    C = _eye_to_hand(P)
    f = tmp_path / "pose_samples.json"
    f.write_text(json.dumps([[p.tolist(), c.tolist()] for p, c in zip(_mm(P), _mm(C), strict=True)]))
    for options in (PairOptions(length_unit="mm"), PairOptions()):
        P2, C2 = _arrays(_read(f, configuration="eye_to_hand", options=options))
        np.testing.assert_allclose(P2, P, atol=1e-9)
        np.testing.assert_allclose(C2, C, atol=1e-9)
    # robot in mm, camera in metres: the camera's own unit
    f.write_text(json.dumps([[p.tolist(), c.tolist()] for p, c in zip(_mm(P), C, strict=True)]))
    P2, C2 = _arrays(
        _read(f, configuration="eye_to_hand", options=PairOptions(length_unit="mm", camera_length_unit="m"))
    )
    np.testing.assert_allclose(C2, C, atol=1e-9)
    np.testing.assert_allclose(P2, P, atol=1e-9)


def test_ambiguous_magnitudes_and_undecidable_configuration_say_what_to_pass(tmp_path):
    P = _robot()
    C = _eye_to_hand(P)
    f = tmp_path / "pose_samples.json"
    f.write_text(
        json.dumps(
            [
                [p.tolist(), c.tolist()]
                for p, c in zip(se3.make_T(P[:, :3, :3], 10 * P[:, :3, 3]), C, strict=True)
            ]
        )
    )
    with pytest.raises(InputError, match="pass --length-unit m or --length-unit mm"):
        _read(f, configuration="eye_to_hand")
    f.write_text(json.dumps([[p.tolist(), c.tolist()] for p, c in zip(P[:2], C[:2], strict=True)]))
    with pytest.raises(InputError, match="pass --configuration eye_in_hand or --configuration eye_to_hand"):
        _read(f)


def test_flags_on_our_own_artefact_are_refused(tmp_path):
    P = _robot(4)
    table = {
        "configuration": "eye_in_hand",
        "pairs": [
            {"base_T_flange": p.tolist(), "cam_T_target": c.tolist()}
            for p, c in zip(P, _eye_in_hand(P), strict=True)
        ],
    }
    f = tmp_path / "t.yaml"
    f.write_text(yaml.safe_dump(table))
    doc = _read(f)
    g = tmp_path / "poses.yaml"
    from handeye_cli.io.artefact import write_artefact

    write_artefact(g, doc)
    with pytest.raises(InputError, match="--length-unit applies to pose-pair files"):
        _read(g, options=PairOptions(length_unit="mm"))
    with pytest.raises(InputError, match="--camera-poses pairs two pose streams"):
        _read(f, options=PairOptions(camera_poses=tmp_path / "c.csv"))


def _cov(seed: int) -> np.ndarray:
    A = np.random.default_rng(seed).normal(size=(6, 6)) * np.array([1e-3] * 3 + [2e-3] * 3)
    return A @ A.T


def test_table_covariances_carried_scaled_and_inverted(tmp_path):
    P = _robot(5)
    C = _eye_in_hand(P)
    covC = [_cov(i) for i in range(5)]
    covP = [_cov(10 + i) for i in range(5)]

    def write(Pw, Cw, cC, cP):
        pairs = [
            {
                "base_T_flange": p.tolist(),
                "cam_T_target": c.tolist(),
                "cov_cam_T_target": a.tolist(),
                "cov_base_T_flange": b.tolist(),
            }
            for p, c, a, b in zip(Pw, Cw, cC, cP, strict=True)
        ]
        f = tmp_path / "t.yaml"
        f.write_text(yaml.safe_dump({"configuration": "eye_in_hand", "pairs": pairs}))
        return f

    doc = _read(write(P, C, covC, covP))
    validate(doc, source="test", kind="poseset")
    for k, frame in enumerate(doc["frames"]):
        np.testing.assert_allclose(frame["observations"][0]["cov_cam_T_target"], covC[k], rtol=0, atol=1e-15)
        np.testing.assert_allclose(frame["cov_base_T_flange"], covP[k], rtol=0, atol=1e-15)
    # in mm: translation variances in mm^2 become m^2 (1e-6), rotation-translation blocks 1e-3
    S = np.diag([1.0, 1.0, 1.0, 1e3, 1e3, 1e3])
    doc = _read(write(_mm(P), _mm(C), [S @ c @ S for c in covC], covP), options=PairOptions(length_unit="mm"))
    for k, frame in enumerate(doc["frames"]):
        np.testing.assert_allclose(
            frame["observations"][0]["cov_cam_T_target"], covC[k], rtol=1e-12, atol=1e-18
        )
    # inverted: the file holds target_T_cam G with its covariance; we get inv(G) with J cov J^T
    G = se3.invert_T(C)
    doc = _read(write(P, G, covC, covP), options=PairOptions(camera_poses_are="target_T_cam"))
    for k, frame in enumerate(doc["frames"]):
        # finite differences of eps(delta) = log(G @ inv(G @ exp(delta))) ... independent of the closed form
        J = np.empty((6, 6))
        h = 1e-6
        for j in range(6):
            d = np.zeros(6)
            d[j] = h
            plus = se3.log_se3(G[k] @ se3.invert_T(G[k] @ se3.exp_se3(d)))
            minus = se3.log_se3(G[k] @ se3.invert_T(G[k] @ se3.exp_se3(-d)))
            J[:, j] = (plus - minus) / (2 * h)
        np.testing.assert_allclose(J, inversion_jacobian(G[k]), atol=1e-8)
        np.testing.assert_allclose(
            frame["observations"][0]["cov_cam_T_target"], J @ covC[k] @ J.T, atol=1e-12
        )
        np.testing.assert_allclose(
            pose_from_dict(frame["observations"][0]["cam_T_target"], "C"), C[k], atol=1e-9
        )


def test_table_covariance_must_be_6x6_symmetric(tmp_path):
    P = _robot(3)
    pairs = [
        {"base_T_flange": p.tolist(), "cam_T_target": c.tolist()}
        for p, c in zip(P, _eye_in_hand(P), strict=True)
    ]
    pairs[1]["cov_cam_T_target"] = np.eye(5).tolist()
    f = tmp_path / "t.yaml"
    f.write_text(yaml.safe_dump({"configuration": "eye_in_hand", "pairs": pairs}))
    with pytest.raises(InputError, match=r"pairs\[1\].cov_cam_T_target: expected a 6x6"):
        _read(f)


# --- two streams ----------------------------------------------------------------------------------

V = np.array([0.02, 0.05, -0.01])  # m/s
P0 = se3.make_T(se3.matrix_from_rotvec([0.2, 0.1, 0.4]), [0.5, 0.1, 0.6])
# body angular velocity, constant over each second (segments start on robot samples: SLERP is exact)
W = [np.array([0.3 * np.cos(j), 0.3 * np.sin(1.7 * j), 0.4 * np.cos(0.5 * j) + 0.1]) for j in range(12)]
W_MAX_DEG = float(np.degrees(max(np.linalg.norm(w) for w in W)))


def _flange_at(t: np.ndarray) -> np.ndarray:
    out = []
    for s in np.atleast_1d(t):
        k = max(int(np.floor(s + 1e-12)), 0)
        R = P0[:3, :3]
        for j in range(k):
            R = R @ se3.matrix_from_rotvec(W[j])
        out.append(se3.make_T(R @ se3.matrix_from_rotvec(W[k] * (s - k)), P0[:3, 3] + V * s))
    return np.stack(out)


def _stream(path, t: np.ndarray, T: np.ndarray, sep: str = ", ", header: str = "") -> None:
    q = se3.quat_xyzw_from_matrix(T[:, :3, :3])
    rows = [sep.join(repr(float(v)) for v in (s, *p[:3, 3], *qq)) for s, p, qq in zip(t, T, q, strict=True)]
    path.write_text(header + "\n".join(rows) + "\n")


@pytest.mark.parametrize("sep", [", ", " "])
def test_two_streams_paired_at_camera_stamps(tmp_path, sep):
    t_robot = 1.0 + 0.02 * np.arange(500)  # 50 Hz from t = 1 s
    t_cam = 0.5 + np.arange(0.0, 11.0, 1 / 30)  # 30 Hz, starting before and ending after the robot's
    robot, cam = tmp_path / "robot.csv", tmp_path / "cam.csv"
    _stream(robot, t_robot, _flange_at(t_robot - 1.0), sep, "# t x y z qx qy qz qw\n" if sep == " " else "")
    truth = _eye_in_hand(_flange_at(t_cam - 1.0))
    _stream(cam, t_cam, se3.invert_T(truth), sep)  # target_T_cam
    notes: list[str] = []
    options = PairOptions(
        camera_poses=cam, camera_poses_are="target_T_cam", every=1, min_motion_deg=0.0, min_motion_mm=0.0
    )
    doc = _read(robot, configuration="eye_in_hand", options=options, log=notes.append)
    validate(doc, source="test", kind="poseset")
    inside = np.flatnonzero((t_cam >= t_robot[0]) & (t_cam <= t_robot[-1]))
    assert [f["index"] for f in doc["frames"]] == inside.tolist()
    assert [f["stamp_ns"] for f in doc["frames"]] == [int(round(t_cam[i] * 1e9)) for i in inside]
    assert {d["index"] for d in doc["dropped"]} == set(range(len(t_cam))) - set(inside.tolist())
    P2, C2 = _arrays(doc)
    np.testing.assert_allclose(P2, _flange_at(t_cam[inside] - 1.0), atol=1e-9)
    np.testing.assert_allclose(C2, truth[inside], atol=1e-9)
    # configuration found from the data, subset by motion
    options = PairOptions(
        camera_poses=cam, camera_poses_are="target_T_cam", min_motion_deg=5.0, min_motion_mm=1e9
    )
    doc = _read(robot, options=options, log=notes.append)
    assert doc["configuration"] == "eye_in_hand"
    P2, _ = _arrays(doc)
    steps = np.degrees(se3.rotation_distance(P2[:-1, :3, :3], P2[1:, :3, :3]))
    assert 5.0 <= steps.min() and steps.max() < 5.0 + W_MAX_DEG / 30 + 1e-9
    assert "kept" in " ".join(notes)


def test_streams_need_the_camera_stream_and_its_direction(tmp_path):
    t = np.arange(0.0, 1.0, 0.02)
    robot = tmp_path / "robot.csv"
    _stream(robot, t, _flange_at(t))
    with pytest.raises(InputError, match="pass the camera's with --camera-poses"):
        _read(robot, configuration="eye_in_hand")
    with pytest.raises(
        InputError, match="pass --camera-poses-are cam_T_target or --camera-poses-are target_T_cam"
    ):
        _read(robot, configuration="eye_in_hand", options=PairOptions(camera_poses=robot))
    bad = tmp_path / "bad.csv"
    bad.write_text("0.0, 1, 2, 3, 0, 0, 0, 1\n0.1, 1, 2, 3, 0, 0, 0.5, 0.5\n")
    with pytest.raises(InputError, match="bad.csv: line 2: quaternion norm"):
        _read(bad, configuration="eye_in_hand", options=PairOptions(camera_poses=robot))


def test_covariances_survive_filter_and_solve_reads_them(tmp_path):
    from handeye_cli.io.artefact import read_artefact
    from tests.cli.conftest import run_cli

    # boards in front of the camera (and the camera behind the board), as filter's cheirality check wants
    C = np.stack(
        [
            se3.make_T(
                se3.matrix_from_rotvec([0.4 * np.cos(1.3 * i), 0.4 * np.sin(0.9 * i), 0.3 * np.cos(2.1 * i)]),
                [0.02 * i - 0.07, 0.05 * np.sin(i), 0.5 + 0.02 * i],
            )
            for i in range(8)
        ]
    )
    P = np.stack([Y @ se3.invert_T(c) @ se3.invert_T(X) for c in C])
    covC = [_cov(i) for i in range(8)]
    covP = [_cov(20 + i) for i in range(8)]
    pairs = [
        {
            "base_T_flange": p.tolist(),
            "cam_T_target": c.tolist(),
            "cov_cam_T_target": a.tolist(),
            "cov_base_T_flange": b.tolist(),
        }
        for p, c, a, b in zip(P, C, covC, covP, strict=True)
    ]
    f, out = tmp_path / "t.yaml", tmp_path / "poses.yaml"
    f.write_text(yaml.safe_dump({"configuration": "eye_in_hand", "pairs": pairs}))
    result = run_cli(["filter", str(f), "-o", str(out), "-q"])
    assert result.exit_code == 0, result.stderr
    doc = read_artefact(out, "poseset")
    for frame in doc["frames"]:
        k = frame["index"]
        np.testing.assert_allclose(frame["observations"][0]["cov_cam_T_target"], covC[k], atol=1e-15)
        np.testing.assert_allclose(frame["cov_base_T_flange"], covP[k], atol=1e-15)
    result = run_cli(["solve", str(out), "-o", str(tmp_path / "calib.yaml"), "-q"])
    assert result.exit_code == 0, result.stderr
    X2 = pose_from_dict(read_artefact(tmp_path / "calib.yaml", "calibration")["flange_T_cam"], "X")
    np.testing.assert_allclose(X2, X, atol=1e-9)


def test_two_streams_with_a_clock_offset_and_in_mm(tmp_path):
    """Camera clock 40 ms ahead of the robot's, both streams in mm: --time-offset-ms 40 --length-unit mm."""
    t_robot = 0.02 * np.arange(300)
    t_true = 0.1 + np.arange(0.0, 5.0, 1 / 30)
    robot, cam = tmp_path / "robot.txt", tmp_path / "cam.txt"
    _stream(robot, t_robot, _mm(_flange_at(t_robot)), " ")
    truth = _eye_in_hand(_flange_at(t_true))
    _stream(cam, t_true + 0.040, _mm(truth), " ")  # cam_T_target, stamped on the camera's clock
    options = PairOptions(
        camera_poses=cam, camera_poses_are="cam_T_target", every=1, time_offset_ms=40.0, length_unit="mm"
    )
    doc = _read(robot, configuration="eye_in_hand", options=options)
    P2, C2 = _arrays(doc)
    keep = [f["index"] for f in doc["frames"]]
    np.testing.assert_allclose(P2, _flange_at(t_true[keep]), atol=1e-9)
    np.testing.assert_allclose(C2, truth[keep], atol=1e-9)
    # without the offset, the robot poses are those 40 ms earlier: wrong by the motion in 40 ms
    doc = _read(
        robot,
        configuration="eye_in_hand",
        options=PairOptions(**{**options.__dict__, "time_offset_ms": None}),
    )
    P3, _ = _arrays(doc)
    k = [f["index"] for f in doc["frames"]]
    assert np.linalg.norm(P3[5, :3, 3] - _flange_at(t_true[k[5] : k[5] + 1])[0, :3, 3]) > 1e-3
