"""`sample_data/` is what `make sample-data` writes, and stays small.

Byte identity is a same-machine promise: BLAS and SIMD paths differ between CPUs, so the last
digit of a float may differ on another machine. So: two runs on this machine give the same
bytes; the committed files are compared by parsed value (floats to a tight tolerance, strings
and integers exactly) and images by decoded pixels.
"""

from __future__ import annotations

import base64
import io
import json
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml

from tests.cli.conftest import run_cli

SAMPLE = Path(__file__).resolve().parents[2] / "sample_data"
SESSIONS = {"e2h_parallel4": "session.mcap", "eih_arm6_stereo": "session"}
# Floats that went through other BLAS/SIMD paths: last-digit differences (3e-16 seen) and the
# rounding to the printed digits that follows; far below anything a calibration can see.
RTOL, ATOL = 1e-9, 1e-12
IMAGE_SUFFIXES = (".jpg", ".jpeg", ".png")


def _files(root: Path) -> dict[str, bytes]:
    if root.is_file():
        return {root.name: root.read_bytes()}
    return {p.relative_to(root).as_posix(): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


def _simulate(session: str, out_dir: Path) -> dict[str, bytes]:
    args = ["simulate", str(SAMPLE / session / "scenario.yaml"), "-q", "--seed", "0"]
    result = run_cli([*args, "-o", str(out_dir / SESSIONS[session])])
    assert result.exit_code == 0, result.stderr
    return _files(out_dir)


def _pixels(data: bytes) -> np.ndarray:
    img = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED)
    assert img is not None, "not a decodable image"
    return img


def assert_same_pixels(a: bytes, b: bytes, where: str) -> None:
    """Decoded pixels equal: a float rounding on another CPU may flip a pixel by one grey level."""
    pa, pb = _pixels(a), _pixels(b)
    assert pa.shape == pb.shape and pa.dtype == pb.dtype, where
    diff = np.abs(pa.astype(np.int64) - pb.astype(np.int64))
    assert diff.max() <= 2 and np.count_nonzero(diff) <= 1e-4 * diff.size, (
        f"{where}: {np.count_nonzero(diff)} pixels differ, by up to {diff.max()}"
    )


def assert_same_values(a, b, where: str) -> None:
    """Parsed documents equal: floats to RTOL/ATOL, everything else exactly; images by pixels."""
    if isinstance(a, dict):
        assert isinstance(b, dict) and sorted(a) == sorted(b), f"{where}: keys {sorted(a)} vs {sorted(b)}"
        for key in a:
            if key == "data" and isinstance(a[key], str) and a.get("format") in ("jpeg", "png"):
                assert_same_pixels(base64.b64decode(a[key]), base64.b64decode(b[key]), f"{where}.data")
            else:
                assert_same_values(a[key], b[key], f"{where}.{key}")
    elif isinstance(a, list):
        assert isinstance(b, list) and len(a) == len(b), f"{where}: lengths differ"
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            assert_same_values(x, y, f"{where}[{i}]")
    elif isinstance(a, float) or isinstance(b, float):
        assert isinstance(a, int | float) and isinstance(b, int | float), f"{where}: {a!r} vs {b!r}"
        assert np.isclose(a, b, rtol=RTOL, atol=ATOL), f"{where}: {a!r} vs {b!r}"
    else:
        assert a == b, f"{where}: {a!r} vs {b!r}"


def _mcap_messages(data: bytes) -> list[dict]:
    from mcap.reader import make_reader

    reader = make_reader(io.BytesIO(data))
    out = []
    for schema, channel, message in reader.iter_messages(log_time_order=True):
        out.append(
            {
                "topic": channel.topic,
                "schema": schema.name if schema else None,
                "log_time": message.log_time,
                "payload": json.loads(message.data),
            }
        )
    return out


def assert_same_file(name: str, a: bytes, b: bytes) -> None:
    if name.endswith(IMAGE_SUFFIXES):
        assert_same_pixels(a, b, name)
    elif name.endswith(".mcap"):
        assert_same_values(_mcap_messages(a), _mcap_messages(b), name)
    elif name.endswith((".yaml", ".yml")):
        assert_same_values(yaml.safe_load(a), yaml.safe_load(b), name)
    else:
        assert a == b, f"{name} differs"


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
