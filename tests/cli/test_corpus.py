"""The bad-input corpus (tests/corpus/, issue 12): every stage, exit 2 with one line, no file touched.

Each case runs one command on a fresh copy of a workspace of valid artefacts
and bad inputs and checks its exit code, a fragment of its message, that no
traceback is printed, and that every file that existed before (inputs and
earlier outputs) is byte-identical afterwards, with no new file on a refusal.
Ordinary cases run in-process; the resource bombs run in one subprocess under
memory and CPU limits with an alarm per case, so a hang or a blow-up fails.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from handeye_cli.cli.app import app
from handeye_cli.core import se3
from handeye_cli.io.artefact import write_artefact
from handeye_cli.io.yaml_codec import dump as dump_yaml
from handeye_cli.model import pose_from_dict, pose_to_dict
from tests.examples import example_documents

CORPUS = Path(__file__).parent.parent / "corpus"
ROOT = Path(__file__).parent.parent.parent


def _table(
    poseset: dict,
    invert_robot: bool,
    invert_camera: bool,
    robot_scale: float = 1.0,
    camera_scale: float = 1.0,
) -> dict:
    pairs = []
    for f in poseset["frames"]:
        P = pose_from_dict(f["base_T_flange"], "base_T_flange")
        P[:3, 3] *= robot_scale
        C = pose_from_dict(f["observations"][0]["cam_T_target"], "cam_T_target")
        C[:3, 3] *= camera_scale
        pairs.append(
            {
                "base_T_flange": pose_to_dict(se3.invert_T(P) if invert_robot else P),
                "cam_T_target": pose_to_dict(se3.invert_T(C) if invert_camera else C),
            }
        )
    return {"configuration": poseset["configuration"], "dof": poseset["dof"], "pairs": pairs}


@pytest.fixture(scope="module")
def workspace(tmp_path_factory) -> Path:
    """Valid artefacts of every kind, the committed corpus, and the generated bad inputs."""
    root = tmp_path_factory.mktemp("corpus")
    docs = example_documents()
    for kind, name in [
        ("scenario", "scenario.yaml"),
        ("poseset", "ps.yaml"),
        ("detections", "det.yaml"),
        ("calibration", "calib.yaml"),
        ("objects", "objects.yaml"),
        ("ground_truth", "gt.yaml"),
    ]:
        write_artefact(root / name, docs[kind])
    for path in CORPUS.iterdir():
        if path.suffix in (".yaml", ".mcap"):
            shutil.copy(path, root / path.name)
    (root / "rec.mcap").write_bytes((CORPUS / "garbage.mcap").read_bytes())
    (root / "out.yaml").write_bytes(b"an earlier output, to be kept\n")
    (root / "link.yaml").symlink_to("ps.yaml")
    (root / "deep.yaml").write_bytes(
        b"schema: handeye/poseset/1\nx: " + b"[" * 50_000 + b"]" * 50_000 + b"\n"
    )
    (root / "deep_block.yaml").write_bytes(
        b"schema: handeye/poseset/1\n" + b"".join(b"  " * k + b"- \n" for k in range(3000))
    )
    big = docs["poseset"]
    big = {**big, "frames": [{**big["frames"][0], "stamp_ns": 10**400}, *big["frames"][1:]]}
    (root / "big_stamp.yaml").write_bytes(dump_yaml(big))
    (root / "robot_inverted.yaml").write_bytes(dump_yaml(_table(docs["poseset"], True, False)))
    huge_board = {
        **docs["scenario"],
        "board": {**docs["scenario"]["board"], "squares_x": 10**6, "squares_y": 999_999},
    }
    (root / "huge_board.yaml").write_bytes(dump_yaml(huge_board))
    (root / "robot_mm.yaml").write_bytes(dump_yaml(_table(docs["poseset"], False, False, 1000.0)))
    (root / "camera_inverted.yaml").write_bytes(dump_yaml(_table(docs["poseset"], False, True)))
    (root / "both_mm.yaml").write_bytes(dump_yaml(_table(docs["poseset"], False, False, 1000.0, 1000.0)))
    # our folder recordings: one that lists no image, one whose manifest board is refused by its own checks
    (root / "no_images").mkdir()
    write_artefact(root / "no_images" / "recording.yaml", {**docs["recording"], "frames": []})
    (root / "square_board").mkdir()
    board = {**docs["recording"]["board"], "squares_y": docs["recording"]["board"]["squares_x"]}
    write_artefact(
        root / "square_board" / "recording.yaml", {**docs["recording"], "frames": [], "board": board}
    )
    return root


def _snapshot(root: Path) -> dict[str, bytes]:
    return {p.relative_to(root).as_posix(): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


# (id, command line with {d} for the workspace, exit code, fragment of stderr)
CASES = [
    # --- simulate
    ("simulate-missing", "simulate {d}/nope.yaml -o {d}/s.mcap", 2, "nope.yaml"),
    (
        "simulate-o-is-input",
        "simulate {d}/scenario.yaml --emit poseset -o {d}/scenario.yaml",
        2,
        "is the input",
    ),
    (
        "simulate-gt-is-o",
        "simulate {d}/scenario.yaml --emit poseset -o {d}/a.yaml --ground-truth {d}/a.yaml",
        2,
        "its own file",
    ),
    (
        "simulate-gt-missing-dir",
        "simulate {d}/scenario.yaml --emit poseset -o {d}/out.yaml --ground-truth {d}/nodir/gt.yaml",
        2,
        "does not exist",
    ),
    (
        "simulate-seed-negative",
        "simulate {d}/scenario.yaml --emit poseset -o {d}/a.yaml --seed -1",
        2,
        "--seed",
    ),
    (
        "simulate-top-list",
        "simulate {d}/top_level_list.yaml --emit poseset -o {d}/a.yaml",
        2,
        "top_level_list",
    ),
    ("simulate-not-utf8", "simulate {d}/not_utf8.yaml --emit poseset -o {d}/a.yaml", 2, "not_utf8.yaml"),
    ("simulate-wrong-kind", "simulate {d}/calib.yaml --emit poseset -o {d}/a.yaml", 2, "calib.yaml"),
    ("simulate-recursive", "simulate {d}/recursive_alias.yaml --emit poseset -o {d}/a.yaml", 2, "recursive"),
    # --- detect
    ("detect-o-is-input", "detect {d}/rec.mcap -o {d}/rec.mcap", 2, "is the input"),
    ("detect-o-via-dot", "detect {d}/rec.mcap -o {d}/./rec.mcap", 2, "is the input"),
    ("detect-jobs-huge", f"detect {{d}}/rec.mcap -o {{d}}/a.yaml -j {10**30}", 2, "--jobs"),
    ("detect-max-dt-nan", "detect {d}/rec.mcap -o {d}/a.yaml --max-dt-ms nan", 2, "--max-dt-ms"),
    ("detect-missing", "detect {d}/nope.mcap -o {d}/a.yaml", 2, "nope.mcap: no such file"),
    ("detect-stdin", "detect - -o {d}/a.yaml", 2, "cannot be read from stdin"),
    (
        "detect-board-million-squares",
        "detect {s}/session.mcap -o {d}/a.yaml --board {d}/board_million_squares.yaml",
        2,
        "board_million_squares.yaml: board (chessboard): 1000000x1000000 squares: at most 10000",
    ),
    (
        "detect-board-unknown-key",
        "detect {s}/session.mcap -o {d}/a.yaml --board {d}/board_unknown_key.yaml",
        2,
        "board_unknown_key.yaml: board: unknown key 'square_size'",
    ),
    (
        "detect-static-tf-bad",
        "detect {s}/session.mcap -o {d}/a.yaml --static-tf {d}/static_tf_bad.yaml",
        2,
        "static_tf_bad.yaml[0]",
    ),
    (
        "detect-static-tf-not-links",
        "detect {s}/session.mcap -o {d}/a.yaml --static-tf {d}/top_level_list.yaml",
        2,
        "top_level_list.yaml",
    ),
    ("detect-garbage", "detect {d}/garbage.mcap -o {d}/a.yaml", 2, "garbage.mcap"),
    ("detect-no-images", "detect {d}/no_images -o {d}/a.yaml", 2, "no_images: the recording holds no images"),
    (
        "detect-manifest-board-refused",
        "detect {d}/square_board -o {d}/a.yaml",
        2,
        "square_board: board (chessboard): 8x8 squares is square",
    ),
    # --- intrinsics
    (
        "intrinsics-no-images",
        "intrinsics {d}/no_images -o {d}/c.yaml",
        2,
        "no_images: the recording holds no images",
    ),
    (
        "intrinsics-manifest-board-refused",
        "intrinsics {d}/square_board -o {d}/c.yaml",
        2,
        "square_board: board (chessboard): 8x8 squares is square",
    ),
    # --- filter
    ("filter-o-is-input", "filter {d}/det.yaml -o {d}/det.yaml", 2, "is the input"),
    ("filter-o-symlink", "filter {d}/ps.yaml -o {d}/link.yaml", 2, "is the input"),
    ("filter-angle-negative", "filter {d}/det.yaml -o {d}/a.yaml --angle-tol-deg -1", 2, "--angle-tol-deg"),
    ("filter-pitch-nan", "filter {d}/det.yaml -o {d}/a.yaml --pitch-tol-mm nan", 2, "--pitch-tol-mm"),
    ("filter-empty", "filter {d}/empty.yaml -o {d}/a.yaml", 2, "empty.yaml"),
    ("filter-duplicate-key", "filter {d}/duplicate_key.yaml -o {d}/a.yaml", 2, "duplicate key"),
    # --- solve
    ("solve-o-is-input", "solve {d}/ps.yaml -o {d}/ps.yaml", 2, "is the input"),
    ("solve-o-dot-form", "solve {d}/ps.yaml -o {d}/../{n}/ps.yaml", 2, "is the input"),
    ("solve-sigma-nan", "solve {d}/ps.yaml -o {d}/a.yaml --robot-sigma-mm nan", 2, "--robot-sigma-mm"),
    ("solve-sigma-inf", "solve {d}/ps.yaml -o {d}/a.yaml --robot-sigma-deg inf", 2, "--robot-sigma-deg"),
    ("solve-big-int", "solve {d}/big_int.yaml -o {d}/a.yaml", 2, "too large"),
    ("solve-big-stamp", "solve {d}/big_stamp.yaml -o {d}/a.yaml", 2, "too large"),
    ("solve-recursive", "solve {d}/recursive_alias.yaml -o {d}/a.yaml", 2, "recursive"),
    ("solve-deep-flow", "solve {d}/deep.yaml -o {d}/a.yaml", 2, "deep.yaml"),
    ("solve-deep-block", "solve {d}/deep_block.yaml -o {d}/a.yaml", 2, "deep_block.yaml"),
    ("solve-garbage-mcap", "solve {d}/garbage.mcap -o {d}/a.yaml", 2, "garbage.mcap"),
    ("solve-robot-inverted", "solve {d}/robot_inverted.yaml -o {d}/a.yaml", 2, "--robot-poses flange_T_base"),
    (
        "solve-camera-inverted",
        "solve {d}/camera_inverted.yaml -o {d}/a.yaml",
        2,
        "--camera-poses-are target_T_cam",
    ),
    # mm read as m (the unit forced; unforced, the reader infers mm and says so): the convention check stops
    (
        "solve-robot-mm-as-m",
        "solve {d}/robot_mm.yaml -o {d}/a.yaml --length-unit m --target-height-mm 45",
        2,
        "pass --length-unit mm",
    ),
    (
        "solve-all-mm-as-m",
        "solve {d}/both_mm.yaml -o {d}/a.yaml --length-unit m --camera-length-unit m --target-height-mm 45",
        2,
        "pass --length-unit mm",
    ),
    (
        "solve-camera-kilometres-away",
        "solve {d}/robot_mm.yaml -o {d}/a.yaml --length-unit m --no-convention-check --target-height-mm 45",
        2,
        "beyond --max-distance-m 20",
    ),
    # --- evaluate
    ("evaluate-o-is-input", "evaluate {d}/calib.yaml {d}/ps.yaml -o {d}/calib.yaml", 2, "is the input"),
    (
        "evaluate-markdown-is-input",
        "evaluate {d}/calib.yaml {d}/ps.yaml -o {d}/a.yaml --markdown {d}/ps.yaml",
        2,
        "is the input",
    ),
    ("evaluate-missing", "evaluate {d}/nope.yaml {d}/ps.yaml -o {d}/a.yaml", 2, "nope.yaml"),
    (
        "evaluate-seed-huge",
        f"evaluate {{d}}/calib.yaml {{d}}/ps.yaml -o {{d}}/a.yaml --seed {2**64}",
        2,
        "--seed",
    ),
    # --- grasp
    ("grasp-o-is-input", "grasp {d}/calib.yaml {d}/objects.yaml -o {d}/objects.yaml", 2, "is the input"),
    (
        "grasp-approach-nan",
        "grasp {d}/calib.yaml {d}/objects.yaml -o {d}/a.yaml --approach-mm nan",
        2,
        "--approach-mm",
    ),
    ("grasp-wrong-kind", "grasp {d}/ps.yaml {d}/objects.yaml -o {d}/a.yaml", 2, "ps.yaml"),
    # --- plan
    (
        "plan-candidates-huge",
        "plan {d}/scenario.yaml -o {d}/a.yaml --candidates 1000000000",
        2,
        "--candidates",
    ),
    ("plan-csv-is-input", "plan {d}/scenario.yaml -o {d}/a.yaml --csv {d}/scenario.yaml", 2, "is the input"),
    ("plan-o-is-input", "plan {d}/scenario.yaml -o {d}/scenario.yaml", 2, "is the input"),
    ("plan-margin-negative", "plan {d}/scenario.yaml -o {d}/a.yaml --margin-px -3", 2, "--margin-px"),
]

# Resource bombs: run in a subprocess under limits (see _run_bombs).
BOMBS = [
    ("simulate-alias-bomb", "simulate {d}/alias_bomb_scenario.yaml --emit poseset -o {d}/a.yaml", 2, "alias"),
    (
        "detect-board-bomb",
        "detect {s}/session.mcap -o {d}/a.yaml --board {d}/alias_bomb_config.yaml",
        2,
        "alias",
    ),
    ("filter-alias-bomb", "filter {d}/alias_bomb_detections.yaml -o {d}/a.yaml", 2, "alias"),
    ("solve-alias-bomb", "solve {d}/alias_bomb_poseset.yaml -o {d}/a.yaml", 2, "alias"),
    ("solve-config-bomb", "solve {d}/ps.yaml -o {d}/a.yaml --config {d}/alias_bomb_config.yaml", 2, "alias"),
    ("evaluate-alias-bomb", "evaluate {d}/alias_bomb_calibration.yaml {d}/ps.yaml -o {d}/a.yaml", 2, "alias"),
    ("grasp-alias-bomb", "grasp {d}/calib.yaml {d}/alias_bomb_objects.yaml -o {d}/a.yaml", 2, "alias"),
    ("plan-alias-bomb", "plan {d}/alias_bomb_scenario.yaml -o {d}/a.yaml", 2, "alias"),
    (
        "simulate-huge-board",
        "simulate {d}/huge_board.yaml --emit poseset -o {d}/a.yaml",
        2,
        "huge_board.yaml: board (chessboard): 1000000x999999 squares: at most 10000",
    ),
    (
        "plan-huge-board",
        "plan {d}/huge_board.yaml -o {d}/a.yaml",
        2,
        "huge_board.yaml: board (chessboard): 1000000x999999 squares: at most 10000",
    ),
]

#: Limits of each bomb case: wall seconds (alarm) and address space of the whole run.
BOMB_SECONDS = 20
BOMB_MEMORY_BYTES = 3 << 30


SAMPLE = ROOT / "sample_data" / "e2h_parallel4"


def _argv(template: str, d: Path) -> list[str]:
    return template.format(d=d, n=d.name, s=SAMPLE).split()


@pytest.fixture
def copy(workspace, tmp_path) -> Path:
    target = tmp_path / "ws"
    shutil.copytree(workspace, target, symlinks=True)
    return target


def _check_untouched(before: dict[str, bytes], root: Path) -> None:
    after = _snapshot(root)
    changed = [name for name, data in before.items() if after.get(name) != data]
    assert not changed, f"changed or removed: {changed}"
    assert set(after) == set(before), f"new files: {sorted(set(after) - set(before))}"


@pytest.mark.parametrize(("case", "template", "code", "fragment"), CASES, ids=[c[0] for c in CASES])
def test_corpus_case(copy, case, template, code, fragment):
    before = _snapshot(copy)
    result = CliRunner().invoke(app, _argv(template, copy))
    message = result.stderr + result.stdout
    assert result.exception is None or isinstance(result.exception, SystemExit), (
        f"{case}: raised {result.exception!r}"
    )
    assert "Traceback" not in message
    assert result.exit_code == code, message
    assert fragment in message, message
    assert len(result.stderr.strip().splitlines()) >= 1
    _check_untouched(before, copy)


_DRIVER = r"""
import json, resource, signal, sys
from typer.testing import CliRunner
from handeye_cli.cli.app import app
seconds, memory, cases = json.loads(sys.argv[1])
resource.setrlimit(resource.RLIMIT_AS, (memory, memory))
class Timeout(Exception):
    pass
def alarm(*_):
    raise Timeout()
signal.signal(signal.SIGALRM, alarm)
out = []
for argv in cases:
    signal.alarm(seconds)
    try:
        r = CliRunner().invoke(app, argv)
        exc = None if r.exception is None or isinstance(r.exception, SystemExit) else repr(r.exception)
        out.append({"code": r.exit_code, "message": r.stderr + r.stdout, "exception": exc})
    except Timeout:
        out.append({"code": None, "message": "timeout", "exception": "timeout"})
    finally:
        signal.alarm(0)
print(json.dumps(out))
"""


@pytest.fixture(scope="module")
def bomb_results(workspace, tmp_path_factory) -> dict[str, tuple[dict, dict, dict]]:
    """Every bomb case in one subprocess (one start-up), each on its own copy of the workspace."""
    copies, argvs, befores = {}, [], {}
    for case, template, _, _ in BOMBS:
        target = tmp_path_factory.mktemp(case)
        shutil.rmtree(target)
        shutil.copytree(workspace, target, symlinks=True)
        copies[case], befores[case] = target, _snapshot(target)
        argvs.append(_argv(template, target))
    env = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "PYTHONPATH": str(ROOT)}
    proc = subprocess.run(
        [sys.executable, "-c", _DRIVER, json.dumps([BOMB_SECONDS, BOMB_MEMORY_BYTES, argvs])],
        capture_output=True,
        text=True,
        timeout=BOMB_SECONDS * len(BOMBS) + 60,
        env=env,
        cwd=ROOT,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    results = json.loads(proc.stdout.strip().splitlines()[-1])
    return {case: (res, befores[case], copies[case]) for (case, *_), res in zip(BOMBS, results, strict=True)}


@pytest.mark.parametrize(("case", "template", "code", "fragment"), BOMBS, ids=[c[0] for c in BOMBS])
def test_corpus_bomb(bomb_results, case, template, code, fragment):
    result, before, root = bomb_results[case]
    assert result["exception"] is None, f"{case}: {result['exception']}"
    assert "Traceback" not in result["message"]
    assert result["code"] == code, result["message"]
    assert fragment in result["message"]
    _check_untouched(before, root)


def test_simulate_rerun_into_its_own_folder_keeps_working(tmp_path):
    """Its own ground truth and objects inside the folder are not foreign files (issue 12)."""
    from tests.scenarios import scenario_doc

    scenario = tmp_path / "scenario.yaml"
    doc = scenario_doc("eye_to_hand", "parallel4", robot={"n_poses": 3}, objects={"count": 1, "z_m": -0.85})
    scenario.write_bytes(dump_yaml(doc))
    out = tmp_path / "rec"
    first = CliRunner().invoke(app, ["simulate", str(scenario), "-o", str(out), "-q"])
    assert first.exit_code == 0, first.stderr
    assert {"ground_truth.yaml", "objects.yaml", "recording.yaml"} <= {p.name for p in out.iterdir()}
    truth_0 = (out / "ground_truth.yaml").read_bytes()
    again = CliRunner().invoke(app, ["simulate", str(scenario), "-o", str(out), "-q", "--seed", "1"])
    assert again.exit_code == 0, again.stderr
    assert (out / "ground_truth.yaml").read_bytes() != truth_0  # replaced by the new run's
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temp left behind


def test_outputs_are_all_or_nothing_when_a_later_write_fails(tmp_path, monkeypatch):
    """A failing second output leaves the first output's earlier content (issue 12)."""
    from handeye_cli.io import artefact
    from tests.scenarios import scenario_doc

    scenario = tmp_path / "scenario.yaml"
    scenario.write_bytes(dump_yaml(scenario_doc("eye_to_hand", "parallel4", robot={"n_poses": 3})))
    out, gt = tmp_path / "a.yaml", tmp_path / "gt.yaml"
    out.write_bytes(b"earlier\n")
    real = artefact.Batch.write_bytes
    calls = []

    def failing(self, path, data):
        calls.append(path)
        if len(calls) == 2:
            raise artefact.InputError(f"{path}: cannot write (disk full)")
        real(self, path, data)

    monkeypatch.setattr(artefact.Batch, "write_bytes", failing)
    result = CliRunner().invoke(
        app, ["simulate", str(scenario), "--emit", "poseset", "-o", str(out), "--ground-truth", str(gt)]
    )
    assert result.exit_code == 2, result.stderr
    assert "disk full" in result.stderr
    assert out.read_bytes() == b"earlier\n"
    assert not gt.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.yaml", "scenario.yaml"]


def test_example_poseset_moves_enough_for_the_convention_cases():
    """The corpus needs the example poseset to hold motion (else the convention cases prove nothing)."""
    poseset = example_documents()["poseset"]
    P = np.array([pose_from_dict(f["base_T_flange"], "p") for f in poseset["frames"]])
    assert len(P) >= 6 and np.ptp(P[:, :3, 3], axis=0).max() > 0.05


def _far_calibration(calib: dict, factor: float) -> dict:
    """The calibration with its camera translation scaled (millimetres read as metres)."""
    import copy as copy_mod

    out = copy_mod.deepcopy(calib)
    key = "base_T_cam" if out["configuration"] == "eye_to_hand" else "flange_T_cam"
    out[key]["translation_m"] = [v * factor for v in out[key]["translation_m"]]
    for row, v in zip(out[key].get("matrix", [])[:3], out[key]["translation_m"], strict=False):
        row[3] = v
    return out


def test_grasp_flags_targets_beyond_the_sanity_distance(tmp_path):
    """A target hundreds of metres away is flagged without a workspace, and --max-distance-m 0 lifts it."""
    docs = example_documents()
    objects = tmp_path / "objects.yaml"
    write_artefact(objects, docs["objects"])
    for name, factor in (("near", 1.0), ("far", 1000.0)):
        write_artefact(tmp_path / f"{name}.yaml", _far_calibration(docs["calibration"], factor))

    def statuses(name: str, *extra: str) -> list[dict]:
        out = tmp_path / f"t_{name}{len(extra)}.yaml"
        result = CliRunner().invoke(
            app, ["grasp", str(tmp_path / f"{name}.yaml"), str(objects), "-o", str(out), "-q", *extra]
        )
        assert result.exit_code == 0, result.stderr
        from handeye_cli.io.artefact import read_artefact

        return read_artefact(out, "grasp_targets")["targets"]

    near, far = statuses("near"), statuses("far")
    assert all("max-distance" not in t.get("reason", "") for t in near)
    assert far and all(t["status"] == "flagged" and "--max-distance-m 20" in t["reason"] for t in far)
    assert min(np.linalg.norm([t["x_m"], t["y_m"], t["z_m"]]) for t in far) > 20
    lifted = statuses("far", "--max-distance-m", "0")
    assert all("max-distance" not in t.get("reason", "") for t in lifted)


def test_grasp_default_distance_is_the_stage_constant():
    import inspect

    from handeye_cli.cli.grasp import grasp
    from handeye_cli.stages.grasp import MAX_DISTANCE_M

    assert inspect.signature(grasp).parameters["max_distance_m"].default == MAX_DISTANCE_M
