"""Every sanity limit is named in its command's `--help`, with its default (issue 12, deliver 5)."""

from __future__ import annotations

import re

import pytest

from tests.cli.conftest import run_cli

#: (command, option, what its help must say): the limit and the value that lifts or sets it.
LIMITS = [
    ("solve", "--max-distance-m", ["sanity limit", "0: none", "default: 20.0"]),
    ("grasp", "--max-distance-m", ["sanity limit", "0 turns it off", "default: 20.0"]),
    ("plan", "--candidates", ["1 to 10000", "default: 400"]),
    ("detect", "--jobs", ["0 (all cores) to 1024", "sanity limit"]),
    ("intrinsics", "--jobs", ["0 (all cores) to 1024", "sanity limit"]),
    ("batch", "--jobs", ["1<=x<=1024"]),
    ("detect", "--board", ["at most 10000 squares", "sanity limit"]),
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
