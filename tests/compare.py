"""Comparing artefacts by value across machines (README: what is byte-identical where).

BLAS and SIMD paths differ between CPUs, so the last digit of a float may differ on another
machine: documents are compared by parsed value (floats to a tolerance, strings and integers
exactly), images by decoded pixels, text by its words with the numbers in it to a tolerance.
"""

from __future__ import annotations

import base64
import io
import json
import re

import cv2
import numpy as np
import yaml

# Floats that went through other BLAS/SIMD paths: last-digit differences (3e-16 seen) and the
# rounding to the printed digits that follows; far below anything a calibration can see.
RTOL, ATOL = 1e-9, 1e-12
IMAGE_SUFFIXES = (".jpg", ".jpeg", ".png")
_NUMBER = re.compile(r"[-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?")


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


def assert_same_values(a, b, where: str, rtol: float = RTOL, atol: float = ATOL) -> None:
    """Parsed documents equal: floats to RTOL/ATOL, everything else exactly; images by pixels."""
    if isinstance(a, dict):
        assert isinstance(b, dict) and sorted(a) == sorted(b), f"{where}: keys {sorted(a)} vs {sorted(b)}"
        for key in a:
            if key == "data" and isinstance(a[key], str) and a.get("format") in ("jpeg", "png"):
                assert_same_pixels(base64.b64decode(a[key]), base64.b64decode(b[key]), f"{where}.data")
            else:
                assert_same_values(a[key], b[key], f"{where}.{key}", rtol, atol)
    elif isinstance(a, list):
        assert isinstance(b, list) and len(a) == len(b), f"{where}: lengths differ"
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            assert_same_values(x, y, f"{where}[{i}]", rtol, atol)
    elif isinstance(a, float) or isinstance(b, float):
        assert isinstance(a, int | float) and isinstance(b, int | float), f"{where}: {a!r} vs {b!r}"
        assert np.isclose(a, b, rtol=rtol, atol=atol), f"{where}: {a!r} vs {b!r}"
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


def assert_same_file(name: str, a: bytes, b: bytes, rtol: float = RTOL, atol: float = ATOL) -> None:
    if name.endswith(IMAGE_SUFFIXES):
        assert_same_pixels(a, b, name)
    elif name.endswith(".mcap"):
        assert_same_values(_mcap_messages(a), _mcap_messages(b), name, rtol, atol)
    elif name.endswith((".yaml", ".yml")):
        assert_same_values(yaml.safe_load(a), yaml.safe_load(b), name, rtol, atol)
    else:
        try:
            text_a, text_b = a.decode(), b.decode()
        except UnicodeDecodeError:
            assert a == b, f"{name} differs"
        else:
            assert_same_text(text_a, text_b, name, rtol, atol)


def assert_same_text(a: str, b: str, where: str, rtol: float = RTOL, atol: float = ATOL) -> None:
    """Text equal outside its numbers, and its numbers to the tolerance (a printed last digit may flip)."""
    words_a, words_b = _NUMBER.split(a), _NUMBER.split(b)
    assert words_a == words_b, f"{where}: the text differs"
    for x, y in zip(_NUMBER.findall(a), _NUMBER.findall(b), strict=True):
        assert np.isclose(float(x), float(y), rtol=rtol, atol=atol), f"{where}: {x} vs {y}"
