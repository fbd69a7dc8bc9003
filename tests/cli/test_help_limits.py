"""Every sanity limit is named in its command's `--help`, with its default (issue 12, deliver 5)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from handeye_cli.errors import InputError
from handeye_cli.io.artefact import read_artefact
from handeye_cli.io.yaml_codec import dump as dump_yaml
from tests.cli.conftest import run_cli
from tests.scenarios import scenario_doc

SAMPLE = Path(__file__).parent.parent.parent / "sample_data" / "e2h_parallel4"

#: (command, option, what its help must say): the limit and the value that lifts or sets it.
LIMITS = [
    ("solve", "--max-distance-m", ["sanity limit", "0: none", "default: 20.0"]),
    ("grasp", "--max-distance-m", ["sanity limit", "0 turns it off", "default: 20.0"]),
    ("plan", "--candidates", ["1 to 10000", "default: 400"]),
    ("detect", "--jobs", ["0 (all cores) to 1024", "sanity limit"]),
    ("intrinsics", "--jobs", ["0 (all cores) to 1024", "sanity limit"]),
    ("batch", "--jobs", ["1<=x<=1024"]),
    *(
        (cmd, name, ["at most 10000 squares", "sanity limit", "max_squares: N"])
        for cmd, name in (
            ("detect", "--board"),
            ("intrinsics", "--board"),
            ("simulate", "scenario"),
            ("plan", "scenario"),
        )
    ),
    *((cmd, "--seed", ["0 to 2**63-1", "default: 0"]) for cmd in ("simulate", "filter", "evaluate", "plan")),
]


def _option_help(text: str, option: str) -> str:
    """The help paragraph of one option, its lines joined (rich/click wrap them)."""
    lines = text.splitlines()
    start = next(
        i for i, line in enumerate(lines) if re.match(rf"\s+(-\w, )?{re.escape(option)}(\s|$)", line)
    )
    block = [lines[start]]
    for line in lines[start + 1 :]:
        if re.match(r"\s+-", line) or not line.strip():
            break
        block.append(line)
    return " ".join(part.strip() for part in block)


@pytest.mark.parametrize(("command", "option", "words"), LIMITS, ids=[f"{c}{o}" for c, o, _ in LIMITS])
def test_limit_named_in_help(command, option, words):
    res = run_cli([command, "--help"])
    assert res.exit_code == 0, res.stderr
    text = _option_help(res.stdout, option)
    for word in words:
        assert word in text, f"{command} {option}: {word!r} not in {text!r}"


def test_every_command_with_a_limit_is_walked():
    # the commands whose options carry a sanity limit in handeye_cli/cli/_common.py INT_LIMITS
    from handeye_cli.cli._common import INT_LIMITS

    res = run_cli(["--help"])
    assert res.exit_code == 0
    walked = {c for c, _, _ in LIMITS}
    for command in (
        "detect",
        "filter",
        "solve",
        "evaluate",
        "grasp",
        "plan",
        "simulate",
        "intrinsics",
        "batch",
    ):
        assert command in res.stdout
        assert command in walked, f"{command}: no limit checked"
    assert {"seed", "jobs", "candidates"} <= set(INT_LIMITS)


# --- the board-size limit (deliver 5): refused by default, with the file and the key; lifted by the spec

#: A real 10100-square board: 101 x 100 squares of 2 mm (a 20 cm print), one over the default limit.
BIG_BOARD = {"type": "chessboard", "squares_x": 101, "squares_y": 100, "square_mm": 2.0, "margin_mm": 4.0}


def _scenario(tmp_path: Path, **board_extra) -> Path:
    doc = scenario_doc("eye_to_hand", "parallel4", robot={"n_poses": 3})
    doc["board"] = {**BIG_BOARD, **board_extra}
    path = tmp_path / "big_board_scenario.yaml"
    path.write_bytes(dump_yaml(doc))
    return path


def test_board_limit_refuses_by_default_naming_the_file_and_the_key(tmp_path):
    scenario = _scenario(tmp_path)
    out = tmp_path / "ps.yaml"
    res = run_cli(["simulate", str(scenario), "--emit", "poseset", "-o", str(out), "-q"])
    assert res.exit_code == 2, res.stdout + res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1, res.stderr
    assert str(scenario) in lines[0]
    assert "101x100 squares: at most 10000 squares" in lines[0]
    assert "max_squares: 10100" in lines[0]
    assert not out.exists()


def test_board_limit_refuses_a_board_file_too(tmp_path):
    board = tmp_path / "board.yaml"
    board.write_bytes(dump_yaml(BIG_BOARD))
    out = tmp_path / "det.yaml"
    res = run_cli(["detect", str(SAMPLE / "session.mcap"), "-o", str(out), "--board", str(board), "-q"])
    assert res.exit_code == 2, res.stdout + res.stderr
    assert res.stderr.strip() == (
        f"handeye detect: {board}: board (chessboard): 101x100 squares: at most 10000 squares "
        "(a sanity limit; max_squares: 10100 in the board spec allows it)"
    )
    assert not out.exists()


def test_board_limit_is_lifted_by_max_squares_and_kept_in_artefacts(tmp_path):
    from handeye_cli.cli._common import read_board
    from handeye_cli.core.board import MAX_SQUARES, BoardSpec

    board = tmp_path / "board.yaml"
    board.write_bytes(dump_yaml({**BIG_BOARD, "max_squares": 10_100}))
    spec = read_board(board)
    assert (spec.squares_x, spec.squares_y, spec.max_squares) == (101, 100, 10_100)
    assert spec.object_points().shape == (100 * 99, 3)
    assert spec.to_dict()["max_squares"] == 10_100  # written with the board, so later stages read it back
    assert BoardSpec.from_dict(spec.to_dict()) == spec
    default = BoardSpec.from_dict({"type": "chessboard", "squares_x": 9, "squares_y": 7, "square_mm": 25.0})
    assert default.max_squares == MAX_SQUARES == 10_000 and "max_squares" not in default.to_dict()
    for bad in (0, -1, 2.5, True):
        with pytest.raises(InputError, match="max_squares"):
            BoardSpec.from_dict({**BIG_BOARD, "max_squares": bad})


def test_board_limit_key_reaches_the_check_from_a_scenario(tmp_path):
    """A lowered limit refuses the small sample board: the key is read where the scenario's board is."""
    doc = scenario_doc("eye_to_hand", "parallel4", robot={"n_poses": 3})
    doc["board"] = {**doc["board"], "max_squares": 55}
    scenario = tmp_path / "scenario.yaml"
    scenario.write_bytes(dump_yaml(doc))
    res = run_cli(["simulate", str(scenario), "--emit", "poseset", "-o", str(tmp_path / "ps.yaml"), "-q"])
    assert res.exit_code == 2, res.stderr
    assert f"{scenario}: board (chessboard): 8x7 squares: at most 55 squares" in res.stderr
    doc["board"]["max_squares"] = 56
    scenario.write_bytes(dump_yaml(doc))
    res = run_cli(["simulate", str(scenario), "--emit", "poseset", "-o", str(tmp_path / "ps.yaml"), "-q"])
    assert res.exit_code == 0, res.stderr


@pytest.mark.slow
def test_board_limit_lifted_end_to_end(tmp_path):
    """The 10100-square board simulates with max_squares (about 20 s: its 9900 corners written as YAML)."""
    scenario = _scenario(tmp_path, max_squares=10_100)
    out = tmp_path / "ps.yaml"
    res = run_cli(["simulate", str(scenario), "--emit", "poseset", "-o", str(out), "-q"])
    assert res.exit_code == 0, res.stderr
    assert read_artefact(out, "poseset")["board"]["max_squares"] == 10_100
