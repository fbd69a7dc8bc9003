"""Every artefact kind, both encodings: write, read, write again gives the same bytes; pipes work."""

from __future__ import annotations

import subprocess
import sys

import pytest

from handeye_cli.io.artefact import read_artefact, write_artefact
from handeye_cli.model import KINDS
from tests.examples import example_documents

DOCS = example_documents()


@pytest.mark.parametrize("suffix", [".yaml", ".mcap"])
@pytest.mark.parametrize("kind", sorted(KINDS))
def test_write_read_write_is_byte_identical(tmp_path, kind, suffix):
    first, second = tmp_path / f"a{suffix}", tmp_path / "b" / f"a{suffix}"
    second.parent.mkdir()
    write_artefact(first, DOCS[kind])
    doc = read_artefact(first, kind)
    assert doc == DOCS[kind]
    write_artefact(second, doc)
    assert second.read_bytes() == first.read_bytes()


@pytest.mark.parametrize("suffix", [".yaml", ".mcap"])
@pytest.mark.parametrize("kind", ["poseset", "ground_truth", "calibration"])
def test_read_through_a_shell_pipe(tmp_path, kind, suffix):
    path = tmp_path / f"a{suffix}"
    write_artefact(path, DOCS[kind])
    probe = (
        "import sys; from handeye_cli.io.artefact import read_artefact; "
        f"print(read_artefact('-', {kind!r})['schema'])"
    )
    with path.open("rb") as f:
        cat = subprocess.Popen(["cat"], stdin=f, stdout=subprocess.PIPE)
        out = subprocess.run(
            [sys.executable, "-c", probe], stdin=cat.stdout, capture_output=True, check=False
        )
        cat.wait()
    assert out.returncode == 0, out.stderr.decode()
    assert out.stdout.decode().strip() == f"handeye/{kind}/1"
