"""`sample_data/` is what `make sample-data` writes, byte for byte, and stays small."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.cli.conftest import run_cli

SAMPLE = Path(__file__).resolve().parents[2] / "sample_data"
SESSIONS = {"e2h_parallel4": "session.mcap", "eih_arm6_stereo": "session"}


def _files(root: Path) -> dict[str, bytes]:
    if root.is_file():
        return {root.name: root.read_bytes()}
    return {p.relative_to(root).as_posix(): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


@pytest.mark.parametrize("session", sorted(SESSIONS))
def test_sample_data_regenerates_bit_for_bit(tmp_path, session):
    output = SESSIONS[session]
    args = [
        "simulate",
        str(SAMPLE / session / "scenario.yaml"),
        "-q",
        "--seed",
        "0",
        "-o",
        str(tmp_path / output),
    ]
    result = run_cli(args)
    assert result.exit_code == 0, result.stderr
    committed = {n: b for n, b in _files(SAMPLE / session).items() if n != "scenario.yaml"}
    regenerated = _files(tmp_path)
    assert sorted(regenerated) == sorted(committed)
    changed = [n for n in committed if committed[n] != regenerated[n]]
    assert not changed, (
        f"{changed} differ from sample_data/{session}: run `make sample-data` and review the diff"
    )


def test_sample_data_stays_small():
    total = sum(p.stat().st_size for p in SAMPLE.rglob("*") if p.is_file())
    assert total < 20 * 2**20, f"sample_data/ is {total / 2**20:.1f} MB"
