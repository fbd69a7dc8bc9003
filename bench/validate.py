"""`make validate`: every real set of ../shared/real-data from its own files, through the CLI.

For each set (bench/validate_sets.py) it runs `handeye detect` (image sets),
`filter`, `solve` (with the defaults, and with `--no-refine` when the defaults
refine) and `evaluate`, as subprocesses of the installed `handeye`, and feeds
the very pose pairs `filter` kept to OpenCV's `calibrateHandEye` (TSAI, PARK,
HORAUD, ANDREFF, DANIILIDIS, through handeye_cli/core/solve/opencv.py). It
writes docs/validation.md (bench/validate_report.py) and prints a short table.
Nothing is converted by hand: the only files written besides the CLI's
artefacts are the board specs, shown in the report.

    python bench/validate.py [--real-data DIR] [--work DIR] [--doc FILE] [--sets a,b]

Without ../shared/real-data it says so and exits 0, writing nothing.
"""

from __future__ import annotations

import argparse
import os
import shlex
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from validate_sets import X_NAME, RealSet, Reference, real_sets, reference_of  # noqa: E402

from handeye_cli.core import se3  # noqa: E402

REAL_DATA = ROOT.parent / "shared" / "real-data"
OPENCV_METHODS = ("tsai", "park", "horaud", "andreff", "daniilidis")


def handeye_exe() -> list[str]:
    """The `handeye` installed next to this Python."""
    exe = Path(sys.executable).with_name("handeye")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "handeye_cli"]


def _shown(path: Path | str) -> str:
    """A path as the report shows it: relative to the repository when it can be."""
    return os.path.relpath(path, ROOT) if os.path.isabs(str(path)) else str(path)


def _relative_text(text: str) -> str:
    """The CLI's messages with the repository's absolute paths made relative, as in the commands."""
    return text.replace(f"{ROOT}/", "").replace(f"{ROOT.parent}/", "../")


class Blocked(Exception):
    """A CLI step failed: the command and its message go into the report."""

    def __init__(self, command: str, code: int, message: str):
        super().__init__(f"{command}: exit {code}: {message}")
        self.command, self.code, self.message = command, code, message


def run_step(args: list[str], log: list[dict]) -> str:
    """Run `handeye ARGS` from the repository root; stderr kept; a failure raises Blocked."""
    args = [str(a) for a in args]
    shown = "handeye " + " ".join(shlex.quote(_shown(a) if "/" in a else a) for a in args)
    t0 = time.perf_counter()
    proc = subprocess.run([*handeye_exe(), *args], cwd=ROOT, capture_output=True, text=True, check=False)
    seconds = time.perf_counter() - t0
    stderr = _relative_text(proc.stderr.strip())
    log.append({"command": shown, "exit": proc.returncode, "stderr": stderr, "seconds": seconds})
    if proc.returncode != 0:
        lines = [ln for ln in stderr.splitlines() if ln.strip()]
        raise Blocked(shown, proc.returncode, lines[-1] if lines else "(no message)")
    return stderr


def _pose(doc: dict, key: str) -> np.ndarray:
    from handeye_cli.model import pose_from_dict

    return pose_from_dict(doc[key], key)


def compare(T: np.ndarray, ref: Reference) -> dict:
    """Translation distance (mm) and, when the reference has one, rotation distance (deg)."""
    out = {"dt_mm": float(1e3 * np.linalg.norm(T[:3, 3] - ref.t_m))}
    out["dt_axes_mm"] = (1e3 * (T[:3, 3] - ref.t_m)).tolist()
    if ref.R is not None:
        out["drot_deg"] = float(np.degrees(se3.rotation_distance(T[:3, :3], ref.R)))
    return out


def describe(T: np.ndarray) -> dict:
    return {
        "t_mm": (1e3 * T[:3, 3]).tolist(),
        "rotvec_deg": np.degrees(se3.rotvec_from_matrix(T[:3, :3])).tolist(),
    }


def opencv_results(
    poses_doc: dict, configuration: str, compared: str, methods: tuple[str, ...] = OPENCV_METHODS
) -> dict[str, dict]:
    """OpenCV's methods on the pose pairs filter kept; Y from X averaged over the chain, as ours."""
    from handeye_cli.core.motions import y_from_x
    from handeye_cli.core.solve import loop_residuals
    from handeye_cli.core.solve.opencv import opencv_hand_eye
    from handeye_cli.errors import HandeyeError
    from handeye_cli.stages.solve import pose_arrays

    a = pose_arrays(poses_doc, "poses.yaml")
    out: dict[str, dict] = {}
    for method in methods:
        try:
            X = opencv_hand_eye(a.base_T_flange, a.cam_T_target, a.configuration, method)
            if not np.all(np.isfinite(X)):
                raise ValueError("OpenCV returned NaN")
            Y = y_from_x(X, a.base_T_flange, a.cam_T_target, a.configuration)
        except (HandeyeError, ValueError) as err:
            out[method] = {"error": str(err)}
            continue
        rot, trans = loop_residuals(X, Y, a.base_T_flange, a.cam_T_target, a.configuration)
        T = X if compared == X_NAME[configuration] else Y
        out[method] = {
            "T": T,
            "X": X,
            "loop_rot_rms_deg": float(np.sqrt(np.mean(rot**2))),
            "loop_trans_rms_mm": float(np.sqrt(np.mean(trans**2))),
        }
    return out


def _sigma(calib: dict, name: str) -> dict | None:
    for entry in (calib.get("uncertainty") or {}).get("transforms") or []:
        if entry.get("name") == name:
            t, r = np.asarray(entry["trans_sigma_mm"]), np.asarray(entry["rot_sigma_deg"])
            return {
                "covariance": entry.get("covariance"),  # 6x6 of [rotvec (rad), t (m)], left perturbation
                "trans_sigma_mm": t.tolist(),
                "rot_sigma_deg": r.tolist(),
                "trans_norm_mm": float(np.linalg.norm(t)),
                "rot_norm_deg": float(np.linalg.norm(r)),
            }
    return None


def _solution(calib: dict, s: RealSet) -> dict:
    T = _pose(calib, s.compared)
    diag = calib.get("diagnostics", {})
    out = {
        "solver": calib["solver"],
        "T": T,
        "X": _pose(calib, X_NAME[s.configuration]),
        "loop_rot_rms_deg": diag.get("loop_rot_rms_deg"),
        "loop_trans_rms_mm": diag.get("loop_trans_rms_mm"),
        "sigma_compared": _sigma(calib, s.compared),
        "sigma_x": _sigma(calib, X_NAME[s.configuration]),
        "uncertainty_method": (calib.get("uncertainty") or {}).get("method"),
        "covariance_from": (diag.get("refinement") or {}).get("covariance_from"),
    }
    return out


def _jackknife(cv: dict) -> dict | None:
    """The folds' spread of X as a 1-sigma: sqrt(K - 1) x RMS fold deviation (delete-d jackknife)."""
    dev = cv.get("fold_deviation")
    folds = [f for f in cv.get("folds", []) if "refused" not in f]
    if not dev or len(folds) < 2:
        return None
    k = len(folds)
    return {
        "folds": k,
        "trans_rms_mm": dev["trans_rms_mm"],
        "rot_rms_deg": dev["rot_rms_deg"],
        "trans_sigma_mm": float(np.sqrt(k - 1) * dev["trans_rms_mm"]),
        "rot_sigma_deg": float(np.sqrt(k - 1) * dev["rot_rms_deg"]),
    }


def held_out(report: dict) -> dict:
    """The cross-validated prediction of the poses left out: reprojection RMS (px, through the chain from the
    robot pose, where the set has corners) and loop residual RMS (mm, deg) over the poses."""
    cv = report.get("cross_validation", {})
    px = [p["held_out_reproj_rms_px"] for p in report.get("per_pose", []) if "held_out_reproj_rms_px" in p]
    return {
        "reproj_rms_px": float(np.sqrt(np.mean(np.square(px)))) if px else None,
        "trans_rms_mm": cv.get("held_out_trans_rms_mm"),
        "rot_rms_deg": cv.get("held_out_rot_rms_deg"),
    }


def run_set(
    s: RealSet,
    real_data: Path,
    work: Path,
    *,
    evaluate: bool = True,
    jobs: int = 2,
    opencv_methods: tuple[str, ...] = OPENCV_METHODS,
) -> dict:
    """Run one set through the CLI; the result holds the log, the numbers, or where it was blocked."""
    folder = real_data / s.name
    work.mkdir(parents=True, exist_ok=True)
    log: list[dict] = []
    res: dict = {"set": s, "folder": folder, "log": log}
    try:
        if s.board is not None:
            board = work / "board.yaml"
            board.write_text(yaml.safe_dump(s.board, sort_keys=False))
            res["board_yaml"] = board.read_text()
            res["board_path"] = _shown(board)
            det = work / "detections.yaml"
            args = ["detect", folder, "--board", board, "--configuration", s.configuration]
            run_step([*args, "-o", det, "-j", str(jobs)], log)
            from handeye_cli.io import yaml_codec

            res["detections"] = yaml_codec.load(det.read_bytes(), str(det))
            source: list = [det]
        else:
            source = [folder / f for f in s.filter_input]
            source += [folder / a[1:] if a.startswith("@") else a for a in s.pair_flags]
        poses = work / "poses.yaml"
        res["filter_log"] = run_step(["filter", *source, "-o", poses], log)
        from handeye_cli.io.artefact import read_artefact

        poses_doc = read_artefact(poses, "poseset")
        res["kept"] = [f["index"] for f in poses_doc["frames"]]
        res["dropped"] = poses_doc.get("dropped", [])
        calib_path = work / "calib.yaml"
        res["solve_log"] = run_step(["solve", poses, "-o", calib_path], log)
        calib = read_artefact(calib_path, "calibration")
        res["ours"] = _solution(calib, s)
        if "refine" in calib["solver"]:
            nr = work / "calib_no_refine.yaml"
            run_step(["solve", poses, "--no-refine", "-o", nr], log)
            res["no_refine"] = _solution(read_artefact(nr, "calibration"), s)
        res["opencv"] = opencv_results(poses_doc, s.configuration, s.compared, opencv_methods)
        if evaluate:
            report = work / "report.yaml"
            args = ["evaluate", calib_path, poses, "-o", report, "--cv", s.cv, "--refit", s.refit]
            run_step([*args, "--no-plots", "--no-markdown", "--no-poses-curve"], log)
            rep = read_artefact(report, "report")
            res["metrics"] = rep["metrics"]
            res["cv"] = rep.get("cross_validation", {})
            res["jackknife"] = _jackknife(res["cv"])
            res["ours"]["held_out"] = held_out(rep)
            if "no_refine" in res:  # the same folds for --no-refine: which predicts left-out poses better
                report_nr = work / "report_no_refine.yaml"
                args = ["evaluate", work / "calib_no_refine.yaml", poses, "-o", report_nr, "--cv", s.cv]
                run_step([*args, "--refit", s.refit, "--no-plots", "--no-markdown", "--no-poses-curve"], log)
                res["no_refine"]["held_out"] = held_out(read_artefact(report_nr, "report"))
    except Blocked as err:
        res["blocked"] = {"command": err.command, "exit": err.code, "message": err.message}
    _scores(res)
    return res


def _scores(res: dict) -> None:
    """Distances to the references, and the must-hold check (defaults against --no-refine)."""
    s: RealSet = res["set"]
    refs = ([s.published] if s.published else []) + list(s.sanity)
    for key in ("ours", "no_refine"):
        if key in res:
            res[key]["vs"] = [compare(res[key]["T"], r) for r in refs]
    for entry in res.get("opencv", {}).values():
        if "T" in entry:
            entry["vs"] = [compare(entry["T"], r) for r in refs]
    ref = reference_of(s)
    if ref is None or "no_refine" not in res or not res["ours"].get("sigma_compared"):
        return
    d, n = compare(res["ours"]["T"], ref), compare(res["no_refine"]["T"], ref)
    sig = res["ours"]["sigma_compared"]
    check = {
        "reference": ref.label,
        "trans_excess_mm": d["dt_mm"] - n["dt_mm"],
        "trans_sigma_mm": sig["trans_norm_mm"],
    }
    if "drot_deg" in d:  # a reference with a rotation (ETH's PROVENANCE gives a translation only)
        check["rot_excess_deg"] = d["drot_deg"] - n["drot_deg"]
        check["rot_sigma_deg"] = sig["rot_norm_deg"]
    # the words: no farther from the reference than --no-refine by more than the reported sigma
    check["within_sigma"] = bool(
        check["trans_excess_mm"] <= check["trans_sigma_mm"]
        and check.get("rot_excess_deg", 0.0) <= check.get("rot_sigma_deg", 0.0)
    )
    # without ground truth, "worse" is judged by (a) prediction: each pose left out, predicted by the rest ...
    ho, ho_nr = res["ours"].get("held_out") or {}, res["no_refine"].get("held_out") or {}
    key = "reproj_rms_px" if ho.get("reproj_rms_px") and ho_nr.get("reproj_rms_px") else "trans_rms_mm"
    if ho.get(key) is not None and ho_nr.get(key) is not None:
        check["held_out_measure"] = key
        check["held_out"], check["held_out_no_refine"] = ho[key], ho_nr[key]
        check["predicts_no_worse"] = bool(ho[key] <= ho_nr[key])
    # ... and (b) agreement with the reference in the defaults' own (honest) sigmas, per axis. A reference
    # that neither answer agrees with at that sigma (camodocal's, MoveIt's rounded one) cannot tell them apart
    check.update(_agreement(res["ours"]["T"], ref, sig))
    nr_z = _agreement(res["no_refine"]["T"], ref, sig)["z_max"]
    check["no_refine_z_max"] = nr_z
    check["reference_informative"] = bool(check["agrees"] or nr_z <= AGREE_Z)
    check["holds"] = bool(
        check.get("predicts_no_worse", True)
        and (check["within_sigma"] or check["agrees"] or not check["reference_informative"])
    )
    res["must_hold"] = check


#: A reference agrees with a solution when no axis of their difference exceeds this many of its sigmas.
AGREE_Z = 3.0


def _agreement(T: np.ndarray, ref: Reference, sig: dict) -> dict:
    """The reference as a left perturbation of ``T`` in the reported sigmas: the largest |z| over the axes
    (rotation where the reference has one, translation) and, with a full reference, the Mahalanobis square."""
    dt = ref.t_m - T[:3, 3]
    z = list(dt / (1e-3 * np.asarray(sig["trans_sigma_mm"])))
    out: dict = {"trans_z_max": float(np.max(np.abs(z)))}
    if ref.R is not None:
        dr = se3.rotvec_from_matrix(ref.R @ T[:3, :3].T)
        z += list(dr / np.radians(np.asarray(sig["rot_sigma_deg"])))
        if sig.get("covariance") is not None:
            e = np.concatenate([dr, dt])
            out["mahalanobis2"] = float(e @ np.linalg.solve(np.asarray(sig["covariance"]), e))
    out["z_max"] = float(np.max(np.abs(z)))
    out["agrees"] = bool(out["z_max"] <= AGREE_Z)
    return out


def _code_version() -> str:
    """The commit, and whether the work tree differs from it."""
    git = ["git", "-C", str(ROOT)]
    head = subprocess.run([*git, "rev-parse", "--short", "HEAD"], capture_output=True, text=True, check=False)
    if head.returncode != 0:
        return "an unknown commit (not a git checkout)"
    dirty = subprocess.run(
        [*git, "status", "--porcelain", "--untracked-files=no"], capture_output=True, text=True
    )
    return f"commit {head.stdout.strip()}" + (" with uncommitted changes" if dirty.stdout.strip() else "")


def main(argv: list[str] | None = None) -> int:
    from validate_report import render_markdown, render_table

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--real-data", type=Path, default=Path(os.environ.get("HANDEYE_REAL_DATA", REAL_DATA)))
    ap.add_argument("--work", type=Path, default=ROOT / "out" / "validate")
    ap.add_argument("--doc", type=Path, help="report to write [default: docs/validation.md, all sets only]")
    ap.add_argument("--sets", default="", help="comma-separated folder names [default: all]")
    ap.add_argument("-j", "--jobs", type=int, default=2, help="detect's worker processes")
    opts = ap.parse_args(argv)
    chosen = [x for x in opts.sets.split(",") if x]
    doc = opts.doc or ROOT / "docs" / "validation.md"
    if not opts.real_data.is_dir():
        print(
            f"validate: no real data at {opts.real_data} (../shared is only in the team's checkout); nothing written"
        )
        return 0
    sets = [s for s in real_sets(opts.real_data) if not chosen or s.name in chosen]
    missing = [s.name for s in sets if not (opts.real_data / s.name).is_dir()]
    results, t0 = [], time.perf_counter()
    for s in sets:
        if s.name in missing:
            print(f"validate: {s.name}: not found in {opts.real_data}, skipped", file=sys.stderr)
            continue
        print(f"validate: {s.name} ...", file=sys.stderr, flush=True)
        results.append(run_set(s, opts.real_data, opts.work / s.name, jobs=opts.jobs))
    total = time.perf_counter() - t0
    print(render_table(results))
    print(f"\n{len(results)} sets in {total:.0f} s; report: {_shown(doc)}")
    if opts.doc is not None or not chosen:
        run = f"This run: {len(results)} sets in {total:.0f} s (wall time), code at {_code_version()}."
        doc.write_text(render_markdown(results, missing, run))
    else:
        print("(--sets given without --doc: docs/validation.md not rewritten)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
