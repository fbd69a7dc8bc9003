"""`sample_data/` is what `make sample-data` writes, and stays small.

Byte identity is a same-machine promise: BLAS and SIMD paths differ between CPUs, so the last
digit of a float may differ on another machine. So: two runs on this machine give the same
bytes; the committed files are compared by parsed value (floats to a tight tolerance, strings
and integers exactly) and images by decoded pixels.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from tests.cli.conftest import run_cli
from tests.compare import assert_same_file, assert_same_pixels, assert_same_values

SAMPLE = Path(__file__).resolve().parents[2] / "sample_data"
SESSIONS = {"e2h_parallel4": "session.mcap", "eih_arm6_stereo": "session"}


def _files(root: Path) -> dict[str, bytes]:
    if root.is_file():
        return {root.name: root.read_bytes()}
    return {p.relative_to(root).as_posix(): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


def _simulate(session: str, out_dir: Path) -> dict[str, bytes]:
    args = ["simulate", str(SAMPLE / session / "scenario.yaml"), "-q", "--seed", "0"]
    result = run_cli([*args, "-o", str(out_dir / SESSIONS[session])])
    assert result.exit_code == 0, result.stderr
    return _files(out_dir)


@pytest.mark.parametrize("session", sorted(SESSIONS))
def test_sample_data_regenerates_to_the_same_values(tmp_path, session):
    committed = {n: b for n, b in _files(SAMPLE / session).items() if n != "scenario.yaml"}
    regenerated = _simulate(session, tmp_path)
    assert sorted(regenerated) == sorted(committed)
    for name in committed:
        assert_same_file(f"sample_data/{session}/{name}", committed[name], regenerated[name])


@pytest.mark.slow  # re-renders both sessions twice; small re-runs are byte-checked in test_simulate.py
@pytest.mark.parametrize("session", sorted(SESSIONS))
def test_sample_data_is_byte_identical_on_a_rerun_on_this_machine(tmp_path, session):
    first = _simulate(session, tmp_path / "a")
    second = _simulate(session, tmp_path / "b")
    assert sorted(first) == sorted(second)
    changed = [n for n in first if first[n] != second[n]]
    assert not changed, f"{changed} differ between two runs on the same machine"


def test_the_comparison_sees_a_real_change():
    doc = {"a": [1.0, 2.0], "b": "x"}
    assert_same_values(doc, {"a": [1.0, 2.0 + 1e-15], "b": "x"}, "doc")
    with pytest.raises(AssertionError):
        assert_same_values(doc, {"a": [1.0, 2.0 + 1e-6], "b": "x"}, "doc")
    with pytest.raises(AssertionError):
        assert_same_values(doc, {"a": [1.0, 2.0], "b": "y"}, "doc")
    img = np.zeros((40, 40), np.uint8)
    png = cv2.imencode(".png", img)[1].tobytes()
    img[10:20, 10:20] = 50
    with pytest.raises(AssertionError):
        assert_same_pixels(png, cv2.imencode(".png", img)[1].tobytes(), "img")


def test_sample_data_stays_small():
    total = sum(p.stat().st_size for p in SAMPLE.rglob("*") if p.is_file())
    assert total < 20 * 2**20, f"sample_data/ is {total / 2**20:.1f} MB"
