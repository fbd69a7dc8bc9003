"""`make validate`'s agreement on every real set, asserted: the same runs as docs/validation.md.

Each set goes through bench/validate.py's `run_set` once per module (the CLI as subprocesses:
detect, filter, solve with the defaults and with --no-refine, evaluate; OpenCV's methods fed the
pose pairs filter kept). Read in place from ../shared/real-data; skipped, naming the reason, where
it is absent. The tolerances are stated at each test with what the set supports.
"""

from __future__ import annotations

import dataclasses
import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

from tests import real_data

BENCH = Path(__file__).resolve().parents[2] / "bench"


def _load_validate():
    sys.path.insert(0, str(BENCH))
    spec = importlib.util.spec_from_file_location("bench_validate", BENCH / "validate.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules.setdefault("bench_validate", module)
    spec.loader.exec_module(module)
    return module


validate = _load_validate()


def _run(name: str, tmp_path_factory, *, extra_flags: tuple[str, ...] = (), **options) -> dict:
    real_data.require(name)
    (s,) = [s for s in validate.real_sets(real_data.REAL_DATA) if s.name == name]
    s = dataclasses.replace(s, pair_flags=s.pair_flags + extra_flags)
    work = tmp_path_factory.mktemp(name)
    res = validate.run_set(s, real_data.REAL_DATA, work, **options)
    res["work"] = work
    if "blocked" in res:
        b = res["blocked"]
        pytest.fail(f"{name} blocked: `{b['command']}` exited {b['exit']}: {b['message']}")
    return res


def _vs(entry: dict, label_start: str, res: dict) -> dict:
    """The comparison of a solution with the reference whose label starts so."""
    refs = ([res["set"].published] if res["set"].published else []) + list(res["set"].sanity)
    (k,) = [i for i, r in enumerate(refs) if r.label.startswith(label_start)]
    return entry["vs"][k]


def _between(A: np.ndarray, B: np.ndarray) -> tuple[float, float]:
    from handeye_cli.core import se3

    dt = float(1e3 * np.linalg.norm(A[:3, 3] - B[:3, 3]))
    return dt, float(np.degrees(se3.rotation_distance(A[:3, :3], B[:3, :3])))


@pytest.fixture(scope="module")
def visp(tmp_path_factory):
    return _run("visp-eye-in-hand-2022", tmp_path_factory)


@pytest.fixture(scope="module")
def moveit(tmp_path_factory):
    return _run("moveit-calibration-e2h-poses", tmp_path_factory)


@pytest.fixture(scope="module")
def camodocal(tmp_path_factory):
    return _run("camodocal-jhu-artag", tmp_path_factory)


@pytest.fixture(scope="module")
def eth(tmp_path_factory):
    """The defaults, as `make validate` runs them (~390 pairs: OpenCV's five methods take ~1 min)."""
    return _run("ethz-asl-robot-arm-sr300", tmp_path_factory, evaluate=False)


@pytest.fixture(scope="module")
def eth_every15(tmp_path_factory):
    """Fast variant: PROVENANCE's subset, every 15th camera pose (~110 pairs), OpenCV PARK only."""
    name = "ethz-asl-robot-arm-sr300"
    return _run(
        name, tmp_path_factory, extra_flags=("--every", "15"), evaluate=False, opencv_methods=("park",)
    )


@pytest.fixture(scope="module")
def doosan(tmp_path_factory):
    return _run("doosan-charuco-eye-in-hand", tmp_path_factory)


def test_without_shared_validate_says_so_and_writes_nothing(tmp_path, capsys):
    doc = tmp_path / "validation.md"
    assert validate.main(["--real-data", str(tmp_path / "absent"), "--doc", str(doc)]) == 0
    assert "no real data at" in capsys.readouterr().out
    assert not doc.exists() and not (tmp_path / "absent").exists()


# ---------------------------------------------------------------- ViSP (8 images, eye-in-hand)


def test_visp_no_refine_and_opencv_match_the_published_emc(visp):
    """Kronecker without refinement: measured 0.14 mm / 0.064 deg from the published eMc.

    1 mm / 0.2 deg is what 8 poses at 1.2 mm loop RMS support (the folds' jackknife 1-sigma is
    ~0.7 mm); OpenCV PARK on the same detections is PROVENANCE's ~0.2 mm check.
    """
    assert len(visp["kept"]) == 8 and visp["dropped"] == []
    nr = _vs(visp["no_refine"], "published", visp)
    assert nr["dt_mm"] < 1.0 and nr["drot_deg"] < 0.2, nr
    park = _vs(visp["opencv"]["park"], "published", visp)
    assert park["dt_mm"] < 0.5 and park["drot_deg"] < 0.1, park


def test_visp_defaults_agree_with_the_published_emc_within_their_sigma(visp):
    """The defaults (refined) agree with the published eMc to their reported (honest) sigma.

    Measured: 3.70 mm / 0.42 deg from it; as a perturbation of the defaults' answer the published
    value is at most 1.84 sigmas off on any axis (y, -1.05 mm against a sigma of 0.58 mm). The model's
    own sigma was 0.53 mm (3D); the frame jackknife's 8 exact refits give 3.95 mm
    (docs/noise-estimation.md#honest-uncertainty-the-frame-jackknife). 3 sigmas: the published value is
    itself a pose-based solve of the same 8 poses, whose own folds move it by up to 6 mm.
    """
    mh = visp["must_hold"]
    assert mh["agrees"] and mh["z_max"] < 3.0, mh
    assert "jackknife" in visp["ours"]["covariance_from"], visp["ours"]["covariance_from"]


def test_visp_defaults_no_worse_than_no_refine_by_their_sigma(visp):
    """Issue 10's must-hold, in its words and by prediction.

    Measured: 3.62 mm (3D sigma 3.97) and 0.38 deg (sigma 0.46) farther from the published eMc than
    --no-refine; held out, the defaults reproject each frame's corners from its robot pose at 2.00 px
    RMS against 4.26 px for --no-refine (the same 8 folds, exact refits).
    """
    mh = visp["must_hold"]
    assert mh["within_sigma"], mh
    assert mh["trans_excess_mm"] <= mh["trans_sigma_mm"] and mh["rot_excess_deg"] <= mh["rot_sigma_deg"], mh
    assert mh["held_out_measure"] == "reproj_rms_px" and mh["predicts_no_worse"], mh
    assert mh["holds"], mh


def test_visp_refinement_down_weights_the_frame_its_chain_cannot_close(visp):
    """The default frame loss names ViSP's frame 2 (loop residual 1.35 deg against 0.19 to 0.65 deg).

    Measured: its standardised robot correction 3.8 sigmas (the others 0.6 to 1.9), weight 0.6; no
    other frame down-weighted. docs/noise-estimation.md#frames-the-chain-cannot-close.
    """
    from handeye_cli.io.artefact import read_artefact

    calib = read_artefact(visp["work"] / "calib.yaml", "calibration")
    ref = calib["diagnostics"]["refinement"]
    assert ref["loss"] == "huber"
    (frame,) = ref["downweighted_frames"] + ref["dropped_frames"]
    assert frame["index"] == 2 and frame["weight"] < 0.8 and frame["robot_statistic"] > 3.0, frame
    assert frame["source"]["file"] == "image-3.png", frame  # ViSP numbers its images from 1
    weights = {c["index"]: c["weight"] for c in calib["robot_corrections"]}
    assert weights[2] == frame["weight"] and all(w == 1.0 for i, w in weights.items() if i != 2)


def test_visp_reported_sigma_against_the_leave_one_out_spread(visp):
    """The reported 1-sigma of flange_T_cam within a factor 2 of the folds' jackknife 1-sigma.

    Measured: reported 3.97 mm / 0.46 deg (3D), evaluate's 8 exact folds 4.73 mm (ratio 1.19). With 8
    folds the jackknife is itself uncertain by ~25 %; a factor 2 either way is the bound
    issue 10 puts on the variance for the simulated NEES (here on the 3D sigma, not its square).
    """
    sig, jk = visp["ours"]["sigma_x"], visp["jackknife"]
    assert sig is not None and jk is not None and jk["folds"] == 8
    assert 0.5 < jk["trans_sigma_mm"] / sig["trans_norm_mm"] < 2.0, (sig, jk)
    assert 0.5 < jk["rot_sigma_deg"] / sig["rot_norm_deg"] < 2.0, (sig, jk)
    # the cross-validated error is at least the fitted one, and of its size: measured 2.12 mm held out
    # against 1.24 mm fitted (1.7x), mostly frame 7, which carries much of these 8 poses' leverage (without
    # it X moves 4 mm; held out its loop residual is 4.5 mm against 0.5 mm fitted, 8.7 mm with --no-refine)
    m, cv = visp["metrics"], visp["cv"]
    assert m["loop_trans_rms_mm"] <= cv["held_out_trans_rms_mm"] < 2.0 * m["loop_trans_rms_mm"]
    assert cv["held_out_trans_rms_mm"] < visp["no_refine"]["held_out"]["trans_rms_mm"]


# ---------------------------------------------------------------- MoveIt (50 pairs, eye-to-hand)


def test_moveit_base_T_cam_matches_the_published_and_opencv(moveit):
    """Measured 1.2 mm / 0.32 deg from the published base_T_cam (rotation printed to ~0.06 deg).

    3 mm / 0.5 deg: the unit test's own tolerance is isApprox(0.01); OpenCV's methods on the same
    pairs are 1.2 mm / 0.32 deg from it too, and ours within 0.5 mm / 0.05 deg of OpenCV PARK.
    """
    assert len(moveit["kept"]) == 50 and moveit["dropped"] == []
    d = _vs(moveit["ours"], "published", moveit)
    assert d["dt_mm"] < 3.0 and d["drot_deg"] < 0.5, d
    dt, drot = _between(moveit["ours"]["T"], moveit["opencv"]["park"]["T"])
    assert dt < 0.5 and drot < 0.05, (dt, drot)
    p = _vs(moveit["ours"], "PROVENANCE", moveit)
    assert p["dt_mm"] < 2.0, p
    cv = moveit["cv"]
    assert moveit["metrics"]["loop_trans_rms_mm"] <= cv["held_out_trans_rms_mm"] < 6.0


# ---------------------------------------------------------------- camodocal (42 noisy pairs)


def test_camodocal_flange_T_target_near_opencv_park(camodocal):
    """42 noisy pairs (loop RMS ~2 deg / 6 mm); filter drops one pose with its reason.

    Against OpenCV PARK on the same 41 pairs (Y averaged over the chain as ours): 3 mm / 1 deg,
    the spread of OpenCV's own methods here. Against PROVENANCE's Park figure (all 42 pairs, Y
    formed in a way it does not state): 12 mm, since dropping that one pose moves the answer by
    ~4 mm and PROVENANCE's Y is itself ~6 mm from Park's chain mean. The published camodocal
    result is a sanity bound only (10 deg, 40 mm): its README calls the run "not a perfect one".
    """
    assert len(camodocal["kept"]) >= 38
    assert all(d.get("reason") for d in camodocal["dropped"])
    dt, drot = _between(camodocal["no_refine"]["T"], camodocal["opencv"]["park"]["T"])
    assert dt < 3.0 and drot < 1.0, (dt, drot)
    # the default (refined) is measured 8.5 mm / 0.81 deg from Park: at this set's estimated noise the
    # linear solvers' own error is 7.3 mm / 0.60 deg RMS, the refinement's 2.4 mm (20 simulated sets on
    # these robot poses; docs/solvers.md#on-real-sets)
    dt, drot = _between(camodocal["ours"]["T"], camodocal["opencv"]["park"]["T"])
    assert dt < 15.0 and drot < 1.5, (dt, drot)
    p = _vs(camodocal["ours"], "PROVENANCE", camodocal)
    assert p["dt_mm"] < 12.0, p
    pub = _vs(camodocal["ours"], "published", camodocal)
    assert pub["dt_mm"] < 40.0 and pub["drot_deg"] < 10.0, pub


# ---------------------------------------------------------------- ETH-ASL (two streams)


def test_eth_every_15th_pose_matches_provenance_park(eth_every15):
    """PROVENANCE's subset (every 15th camera pose): measured 1.2 mm from its OpenCV-Park value.

    2 mm: PROVENANCE pairs by nearest stamp (< 11 ms), we interpolate the robot at the camera
    stamp, which moves each pair by up to half a robot interval; 3 mm / 0.3 deg from OpenCV PARK
    on our pairs.
    """
    res = eth_every15
    assert 100 < len(res["kept"]) < 130
    p = _vs(res["ours"], "PROVENANCE", res)
    assert p["dt_mm"] < 2.0, p
    dt, drot = _between(res["no_refine"]["T"], res["opencv"]["park"]["X"])
    assert dt < 3.0 and drot < 0.3, (dt, drot)
    # the default (refined) is measured 1.9 mm / 0.55 deg from Park on these pairs: the streams'
    # neighbouring poses share errors (block refits spread 3-4x the model's sigma), which the linear
    # solvers and the refinement weigh differently (docs/solvers.md#on-real-sets)
    dt, drot = _between(res["ours"]["T"], res["opencv"]["park"]["X"])
    assert dt < 3.0 and drot < 0.7, (dt, drot)


@pytest.mark.slow
def test_eth_flange_T_cam_near_opencv_park(eth):
    """Two streams paired by time, defaults from the data (~390 pairs).

    6 mm from PROVENANCE's Park value: that is one subset's answer (every 15th camera pose) and
    subsets of these streams spread by 1 to 5 mm (tests/cli/test_pairs_real.py); 3 mm / 0.3 deg
    from OpenCV PARK on the same pairs.
    """
    assert len(eth["kept"]) > 100
    assert {d["reason"] for d in eth["dropped"]} <= {"no_robot_pose"}
    p = _vs(eth["ours"], "PROVENANCE", eth)
    assert p["dt_mm"] < 6.0, p
    dt, drot = _between(eth["ours"]["T"], eth["opencv"]["park"]["X"])
    assert dt < 3.0 and drot < 0.3, (dt, drot)
    assert eth["ours"]["loop_trans_rms_mm"] < 6.0


# ---------------------------------------------------------------- Doosan (29 overlaid images)


@pytest.mark.slow
def test_doosan_tool_T_cam_near_the_consistent_solution(doosan):
    """Measured: 0.8 mm / 0.2 deg from PROVENANCE's consistent PARK solution (-17.4, 32.2, -11.2) mm.

    1.5 mm / 0.5 deg: that solution's own leave-one-out moves it by up to 0.54 mm / 0.10 deg and
    our detections keep a different subset of the images (PROVENANCE's 18 of these 29 against
    ours). The rotation is about -90.8 deg about the tool z axis. The published file (ruler
    translation) is not a reference: ours is ~110 mm from it, as PROVENANCE says any consistent
    solution is.
    """
    from handeye_cli.core import se3

    assert len(doosan["kept"]) >= 15
    d = _vs(doosan["ours"], "PROVENANCE", doosan)
    assert d["dt_mm"] < 1.5 and d["drot_deg"] < 0.5, d
    rotvec = np.degrees(se3.rotvec_from_matrix(doosan["ours"]["T"][:3, :3]))
    assert abs(rotvec[2] + 90.8) < 0.5 and np.hypot(rotvec[0], rotvec[1]) < 3.0, rotvec
    assert _vs(doosan["ours"], "published", doosan)["dt_mm"] > 50.0
    dt, drot = _between(doosan["ours"]["T"], doosan["opencv"]["park"]["T"])
    assert dt < 1.5 and drot < 0.3, (dt, drot)


@pytest.mark.slow
def test_doosan_defaults_predict_better_and_agree_with_the_consistent_solution(doosan):
    """The must-hold on Doosan (19 views), judged without ground truth: prediction and agreement.

    Measured: held out, the defaults reproject each frame's corners at 2.06 px RMS against 2.93 px for
    --no-refine; PROVENANCE's consistent solution (OpenCV PARK, itself good to ~0.5 mm / 0.1 deg) is
    at most 2.15 of the defaults' sigmas off on any axis (rotation about x). The reported sigma
    (0.64 mm 3D; the frame jackknife's, 10 folds, up to 3.1x the model's) against evaluate's
    linearised folds, 0.64 mm.
    """
    mh = doosan["must_hold"]
    assert mh["held_out_measure"] == "reproj_rms_px" and mh["predicts_no_worse"], mh
    assert mh["agrees"] and mh["holds"], mh
    sig, jk = doosan["ours"]["sigma_x"], doosan["jackknife"]
    assert 0.5 < jk["trans_sigma_mm"] / sig["trans_norm_mm"] < 2.0, (sig, jk)


@pytest.mark.slow
@pytest.mark.xfail(
    strict=True,
    reason="open (issue 10 item 5), measured 2026-12-18: the defaults are 0.30 deg from PROVENANCE's "
    "consistent solution, --no-refine 0.07 deg; the excess, 0.23 deg, is above the reported 3D rotation "
    "sigma of 0.16 deg (the frame jackknife's, 10 folds). The reference is OpenCV PARK on the same kind "
    "of pose pairs as --no-refine, and the defaults predict held-out frames better (2.06 against 2.93 "
    "px). strict: passes -> remove",
)
def test_doosan_defaults_no_worse_than_no_refine_by_their_sigma(doosan):
    """The must-hold on Doosan in the issue's words, against PROVENANCE's consistent solution."""
    mh = doosan["must_hold"]
    assert mh["trans_excess_mm"] <= mh["trans_sigma_mm"], mh
    assert mh["rot_excess_deg"] <= mh["rot_sigma_deg"], mh


def test_the_report_of_a_set_shows_its_commands_kept_frames_and_opencv(visp):
    """docs/validation.md's section, from the same run: commands, filter's account, every method."""
    import validate_report

    md = "\n".join(validate_report.render_set(visp))
    assert "$ handeye detect ../shared/real-data/visp-eye-in-hand-2022 --board" in md
    assert "kept 8 frames; dropped:" in md and "squares_x: 10" in md
    for method in validate.OPENCV_METHODS:
        assert f"| OpenCV {method.upper()} | (" in md
    assert "* must-hold: holds. Against published eMc" in md and "held-out prediction" in md
    assert "folds' spread of `flange_T_cam` (8 folds)" in md
    table = validate_report.render_table([visp])
    assert table.count("\n") == 2 and "| visp-eye-in-hand-2022 | 8/8 |" in table


def test_a_set_the_cli_cannot_read_is_reported_with_its_command_and_message(tmp_path):
    """A blocked step (here a wrong board spec) goes into the report as the command and its message.

    The wrong spec is a ChArUco board on ViSP's plain chessboard images: the marker detector finds
    nothing in ~10 ms an image, where a wrong chessboard size runs every chessboard finder down to
    the exhaustive one (~3 s CPU an image, measured).
    """
    import validate_report

    real_data.require("visp-eye-in-hand-2022")
    (s,) = [s for s in validate.real_sets(real_data.REAL_DATA) if s.name == "visp-eye-in-hand-2022"]
    wrong_board = {"type": "charuco", "squares_x": 10, "squares_y": 7, "square_mm": 26.2, "marker_mm": 19.0}
    wrong = dataclasses.replace(s, board={**wrong_board, "dictionary": "DICT_5X5_100"})
    res = validate.run_set(wrong, real_data.REAL_DATA, tmp_path, jobs=1)
    b = res["blocked"]
    assert b["command"].startswith("handeye detect ") and b["exit"] in (1, 2) and b["message"]
    assert "ours" not in res
    md = "\n".join(validate_report.render_set(res))
    assert "### Blocked" in md and b["message"] in md
    assert "BLOCKED" in validate_report.render_table([res])
